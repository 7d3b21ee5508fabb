"""The α* solver's worst case (issue 12): cold solves of ≥ 10⁴ random polygon pairs at κ from 5 to 3000, in C
(the harness, ``bench/c/bench_min_scaling.c``) and from Python (``MinScalingSolver.polygons``).

Pairs: the issue's distribution — 3–8 vertices per shape (independently), radii 0.1–3 m, B offset by up to
5 m per axis from A — with κ log-uniform in [5, 3000] per pair; separated and overlapping as they fall
(labelled by the separating-axis test of the polygons). Each pair also gets the moved copy of
:mod:`bench.pairs` (1 % of its radius, 0.01 rad), for the harness's warm and predicted warm solves.

Reported per method: the distribution of all timed calls (p50, p99, max), the same over each pair's fastest
round (max of that: the slowest *input*, free of one-off preemptions of a shared machine), Newton iterations
(p50, p99, max), and how many solves left the plain Newton path (warm start abandoned for the cold start,
segment restart, dual fallback, boundary λ, not converged). Targets (issue 12): C cold p99 ≤ 15 µs and
max ≤ 50 µs.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.c_harness import compile_harness, run_harness, write_cases
from bench.pairs import MOVE_ANGLE, MOVE_FRACTION, PairCase, polygons_overlap, random_convex_polygon
from runtime.native.contract import current

_FLAGS = {k.lower(): current().flags[k] for k in ("SEGMENT_RESTART", "DUAL_FALLBACK", "BOUNDARY",
                                                   "COLD_RESTART")}
TARGETS_US = {"c_cold_p99": 15.0, "c_cold_max": 50.0}


@dataclass(frozen=True)
class WorstSettings:
    """Counts of the worst-case benchmark."""

    n_pairs: int = 10000
    kappa_min: float = 5.0
    kappa_max: float = 3000.0
    max_iter: int = 50
    tol: float = 1e-11
    c_rounds: int = 5
    c_warmup: int = 1
    py_rounds: int = 2
    seed: int = 2027


QUICK_WORST = WorstSettings(n_pairs=60, c_rounds=2, c_warmup=1, py_rounds=1)


def _move(rng: np.random.Generator, v: np.ndarray, size: float) -> np.ndarray:
    th, phi = rng.uniform(0, 2 * np.pi), MOVE_ANGLE * rng.choice((-1.0, 1.0))
    c, s = np.cos(phi), np.sin(phi)
    centre = v.mean(axis=0)
    return (v - centre) @ np.array([[c, s], [-s, c]]) + centre + MOVE_FRACTION * size * np.array(
        [np.cos(th), np.sin(th)])


def make_worst_cases(st: WorstSettings) -> list[PairCase]:
    """The issue's random pairs with their own κ (deterministic in ``st.seed``)."""
    rng = np.random.default_rng(st.seed)
    out = []
    for i in range(st.n_pairs):
        na, nb = (int(n) for n in rng.integers(3, 9, size=2))
        ra, rb = (float(r) for r in rng.uniform(0.1, 3.0, size=2))
        a = random_convex_polygon(rng, na, ra)
        b = random_convex_polygon(rng, nb, rb) + rng.uniform(-5.0, 5.0, size=2)
        kappa = float(10 ** rng.uniform(np.log10(st.kappa_min), np.log10(st.kappa_max)))
        kind = "overlapping" if polygons_overlap(a, b) else "separated"
        out.append(PairCase(i, max(na, nb), kind, a, b, _move(rng, a, ra), _move(rng, b, rb), kappa))
    return out


def _dist(samples_ns: np.ndarray) -> dict[str, Any]:
    """p50/p99/max of all samples (rows: pairs, columns: rounds) and of each pair's fastest round [µs]."""
    us = samples_ns.astype(float) * 1e-3
    best = us.min(axis=1)
    p50, p99 = np.percentile(us, [50, 99])
    b50, b99 = np.percentile(best, [50, 99])
    return {"p50_us": float(p50), "p99_us": float(p99), "max_us": float(us.max()),
            "per_pair_min": {"p50_us": float(b50), "p99_us": float(b99), "max_us": float(best.max())},
            "n": int(us.size), "n_pairs": int(us.shape[0])}


def _counts(results: list[dict[str, Any]]) -> dict[str, Any]:
    its = np.array([r["iterations"] for r in results], dtype=float)
    flags = [int(r["flags"]) for r in results]
    out: dict[str, Any] = {"iterations": {"p50": float(np.percentile(its, 50)),
                                          "p99": float(np.percentile(its, 99)), "max": float(its.max())}}
    out["fallbacks"] = {name: sum(1 for f in flags if f & bit) for name, bit in _FLAGS.items()}
    out["not_converged"] = sum(1 for r in results if not r["converged"])
    return out


def run_c(cases: list[PairCase], st: WorstSettings, work_dir: Path) -> dict[str, Any]:
    """The C harness on every pair: cold, warm and predicted warm solves with gradients."""
    from runtime.native.library import load_library

    exe, _cmd = compile_harness(work_dir)
    path = work_dir / "worst_cases.txt"
    write_cases(path, cases, None, rounds=st.c_rounds, warmup=st.c_warmup, kappa=20.0, max_iter=st.max_iter,
                tol=st.tol, n_max=load_library().n_max, kkt_batch=1)
    raw = run_harness(exe, path, timeout_s=3600.0)["cases"]
    out: dict[str, Any] = {}
    for mode in ("cold", "warm", "pred"):
        res = [{**r[mode], "converged": r[mode]["status"] == 0} for r in raw]
        out[mode] = {"time": _dist(np.array([r[f"t_{mode}_ns"] for r in raw])), **_counts(res)}
    return out


def run_python(cases: list[PairCase], st: WorstSettings) -> dict[str, Any]:
    """``MinScalingSolver.polygons`` cold with gradients, ``py_rounds`` calls per pair, in rounds."""
    from runtime.solver.min_scaling import MinScalingSolver

    solver = MinScalingSolver(max_iter=st.max_iter, tol=st.tol)
    pc = time.perf_counter_ns
    t = np.zeros((len(cases), st.py_rounds), dtype=np.int64)
    res = []
    for rnd in range(st.py_rounds):
        for i, c in enumerate(cases):
            t0 = pc()
            r = solver.polygons(c.va, c.vb, c.kappa if c.kappa is not None else 20.0)
            t[i, rnd] = pc() - t0
            if rnd == 0:
                res.append({"iterations": r.iterations, "flags": r.flags, "converged": r.converged})
    return {"cold": {"time": _dist(t), **_counts(res)}}


def _target(name: str, value: float | None, limit: float) -> dict[str, Any]:
    return {"name": name, "value": value, "limit": limit, "comparison": "<=", "unit": "us",
            "met": None if value is None else value <= limit}


def bench_worst(st: WorstSettings, work_dir: Path) -> dict[str, Any]:
    """Both methods on the same pairs, with the issue's targets evaluated (never asserted)."""
    work_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cases = make_worst_cases(st)
    c = run_c(cases, st, work_dir)
    py = run_python(cases, st)
    cold = c["cold"]["time"]
    targets = [_target("cold, C, p99 over all calls", cold["p99_us"], TARGETS_US["c_cold_p99"]),
               _target("cold, C, max over pairs of each pair's fastest round", cold["per_pair_min"]["max_us"],
                       TARGETS_US["c_cold_max"]),
               _target("cold, C, max over all calls (incl. preemptions)", cold["max_us"],
                       TARGETS_US["c_cold_max"])]
    kappas = [cs.kappa for cs in cases if cs.kappa is not None]
    return {"settings": asdict(st), "pairs": {k: sum(cs.kind == k for cs in cases)
                                              for k in ("separated", "overlapping")},
            "kappa_range": [min(kappas), max(kappas)], "c": c, "runtime_py": py, "targets": targets,
            "wall_time_s": time.perf_counter() - t0}


def _fmt(v: float) -> str:
    return f"{v:.3g}" if v < 1000 else f"{v:,.0f}"


def render_worst(w: dict[str, Any]) -> list[str]:
    """Markdown lines of the worst-case section (for :func:`bench.report.render`)."""
    if "error" in w:
        return ["## α* worst case", "", f"error: {w['error']}", ""]
    st = w["settings"]
    out = ["## α* worst case: cold solves of random pairs, κ 5–3000", "",
           f"{st['n_pairs']} pairs ({w['pairs']['separated']} separated, {w['pairs']['overlapping']} "
           f"overlapping), 3–8 vertices, radii 0.1–3 m, offsets ≤ 5 m, κ {w['kappa_range'][0]:.3g}–"
           f"{w['kappa_range'][1]:.4g}; gradients on. Times in µs: all calls, and (in brackets) each pair's "
           "fastest round. Fallbacks (counts): warm start abandoned for the cold start / segment restart / "
           "dual / boundary λ / not converged.", "",
           "| method | start | p50 | p99 | max | iter p50 / p99 / max | fallbacks |",
           "|---|---|---|---|---|---|---|"]
    for label, blk in (("C harness", w["c"]), ("Python", w["runtime_py"])):
        for mode in ("cold", "warm", "pred"):
            if mode not in blk:
                continue
            t, it, fb = blk[mode]["time"], blk[mode]["iterations"], blk[mode]["fallbacks"]
            b = t["per_pair_min"]
            out.append(f"| {label} | {mode} | {_fmt(t['p50_us'])} ({_fmt(b['p50_us'])}) | "
                       f"{_fmt(t['p99_us'])} ({_fmt(b['p99_us'])}) | "
                       f"{_fmt(t['max_us'])} ({_fmt(b['max_us'])}) | "
                       f"{it['p50']:.0f} / {it['p99']:.0f} / {it['max']:.0f} | {fb['cold_restart']} / "
                       f"{fb['segment_restart']} / "
                       f"{fb['dual_fallback']} / {fb['boundary']} / {blk[mode]['not_converged']} |")
    out += ["", "warm: from the base pair's (z, λ); pred: from its first-order prediction "
            "(`MinScaling.predicted_warm_start`, eq. 12), moves of 1 % / 0.01 rad.", ""]
    out += ["| target | measured | limit | status |", "|---|---|---|---|"]
    for t in w["targets"]:
        met = {True: "met", False: "**not met**", None: "not evaluated"}[t["met"]]
        out.append(f"| {t['name']} | {_fmt(t['value'])} us | <= {t['limit']:g} us | {met} |")
    return [*out, ""]
