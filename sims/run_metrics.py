"""Metric helpers shared by the scenario scripts: timing percentiles and h ≥ 0 bookkeeping (eq. 36)."""

from __future__ import annotations

from typing import Any

import numpy as np

H_TOL = 1e-6  # h ≥ −H_TOL counts as satisfied (float round-off of α − α0)


def percentiles_us(x_s: np.ndarray) -> dict[str, float]:
    """p50/p90/p99/max/mean [µs] of per-step times given in seconds ({} when empty)."""
    us = 1e6 * np.asarray(x_s)
    if us.size == 0:
        return {}
    p = np.percentile(us, [50, 90, 99])
    return {"p50": float(p[0]), "p90": float(p[1]), "p99": float(p[2]), "max": float(us.max()),
            "mean": float(us.mean())}


def activations(t: np.ndarray, h: np.ndarray, active: np.ndarray) -> list[dict[str, Any]]:
    """Activation intervals of one constraint that start with h < −H_TOL, and how h recovers.

    Each entry: ``t_start``, ``h_start``, ``min_h``, ``t_end`` [s] and ``recovered_after_s`` (time until h
    first reaches −H_TOL, or None if it does not within the interval).
    """
    out: list[dict[str, Any]] = []
    starts = np.flatnonzero(active & ~np.r_[False, active[:-1]])
    for s in starts:
        if h[s] >= -H_TOL:
            continue
        e = s
        while e + 1 < active.size and active[e + 1]:
            e += 1
        seg = h[s:e + 1]
        ok = np.flatnonzero(seg >= -H_TOL)
        out.append({
            "t_start": float(t[s]), "h_start": float(h[s]), "min_h": float(seg.min()),
            "t_end": float(t[e]),
            "recovered_after_s": float(t[s + ok[0]] - t[s]) if ok.size else None,
        })
    return out
