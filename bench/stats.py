"""Summary statistics of per-call timings (microseconds) and small helpers shared by the benchmarks."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def summarize_us(samples_us: Iterable[float]) -> dict[str, Any]:
    """Median, p99, mean, min and count of per-call times given in µs (empty input → count 0 only)."""
    x = np.asarray(list(samples_us), dtype=float)
    if x.size == 0:
        return {"n": 0}
    p50, p99 = np.percentile(x, [50, 99])
    return {"median_us": float(p50), "p99_us": float(p99), "mean_us": float(x.mean()),
            "min_us": float(x.min()), "n": int(x.size)}


def summarize_ns(samples_ns: Iterable[float]) -> dict[str, Any]:
    """:func:`summarize_us` for samples in nanoseconds."""
    return summarize_us(1e-3 * np.asarray(list(samples_ns), dtype=float))


def int_stats(values: Sequence[float]) -> dict[str, Any]:
    """Mean, p99 and max of a count such as Newton iterations."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return {"n": 0}
    return {"mean": float(x.mean()), "p99": float(np.percentile(x, 99)), "max": float(x.max()),
            "n": int(x.size)}


def ratio(num: dict[str, Any] | None, den: dict[str, Any] | None, key: str = "median_us") -> float | None:
    """num[key] / den[key], or None when either is missing or the denominator is not positive."""
    if not num or not den or key not in num or key not in den:
        return None
    a, b = float(num[key]), float(den[key])
    return a / b if b > 0 and math.isfinite(a) else None


def max_abs(values: Iterable[float]) -> float | None:
    """Largest |v| over finite values, None if there are none (NaN/inf are skipped)."""
    finite = [abs(v) for v in values if v is not None and math.isfinite(v)]
    return max(finite) if finite else None
