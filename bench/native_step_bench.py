"""Simulation 1's controller step, Python path vs one-call C path, side by side in one process (issue 12
item 3).

The paper's scenario (``sims/mobile/paper.json``, the DP-CBF-QP alone) is run closed-loop with each
controller of :func:`sims.mobile.simulate.make_controller`:

* ``python`` — ``CbfQpController`` with OSQP, the shipped path (Python barriers, Lie derivatives, rows and
  fallback chain; OSQP for the QP);
* ``python_exact`` — the same Python path with the exact dense QP (``qp_solver="exact"``): the reference the
  C path is tested against to 1e-9;
* ``c`` — ``NativeCbfStep2D``: the whole step (every barrier, Lie derivatives, rows, chain, exact QP) in one
  C call.

The paths are run alternately, ``rounds`` times each, and their per-step controller times pooled (the
``total_time`` of the step records: the whole ``step`` call, input marshalling and the record included;
plant, pymunk and logging excluded). For the C path the time spent inside the C call (timed in C) is
reported too. Parity: max |Δu| between the C and the exact Python runs (the same closed loop when every step
agrees) and their status counts.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import numpy as np

STEP_TARGET_US = 10.0
P99_OVER_MEDIAN_TARGET = 3.0
PATHS = {"python": "osqp", "python_exact": "exact", "c": "native"}


def _summary(samples_s: list[float]) -> dict[str, Any]:
    x = 1e6 * np.asarray(samples_s, dtype=float)
    p50, p99 = np.percentile(x, [50, 99])
    return {"median_us": float(p50), "p99_us": float(p99), "max_us": float(x.max()),
            "mean_us": float(x.mean()), "p99_over_median": float(p99 / p50), "n": int(x.size)}


class _CTimer:
    """A controller factory for ``simulate`` that keeps the C path's in-call times."""

    def __init__(self, sc: Any) -> None:
        self.sc = sc
        self.c_times: list[float] = []
        self.qp_optimal: list[float] = []  # C time of rows + chain + exact QP on steps with status optimal

    def __call__(self, barriers: list[Any]) -> Any:
        from sims.mobile.simulate import make_controller

        self.ctrl = make_controller(self.sc, barriers, "native")
        return self

    @property
    def stats(self) -> dict[str, int]:
        return self.ctrl.stats  # type: ignore[no-any-return]

    def step(self, *args: Any, **kwargs: Any) -> Any:
        rec = self.ctrl.step(*args, **kwargs)
        self.c_times.append(self.ctrl.c_time)
        if rec.status == "optimal":
            self.qp_optimal.append(self.ctrl.c_time - rec.barrier_time)
        return rec


def bench_native_step(duration: float = 60.0, rounds: int = 2) -> dict[str, Any]:
    """Run the three paths (module docstring) on the paper's scenario for ``duration`` s each, ``rounds``
    times alternately; returns per-path timing, statuses and fallback counts, parity and the targets."""
    from sims.mobile.scenario import PAPER_SCENARIO, load_scenario
    from sims.mobile.simulate import simulate

    base = load_scenario(PAPER_SCENARIO, duration=duration)
    times: dict[str, list[float]] = {p: [] for p in PATHS}
    stats: dict[str, dict[str, int]] = {}
    walls: dict[str, list[float]] = {p: [] for p in PATHS}
    c_in: list[float] = []
    c_qp: list[float] = []
    last: dict[str, Any] = {}
    load_before = os.getloadavg()[0]
    for _ in range(rounds):
        for path, solver in PATHS.items():
            sc = dataclasses.replace(base, qp=dataclasses.replace(base.qp, solver=solver))
            timer = _CTimer(sc) if path == "c" else None
            res = simulate(sc, controller=timer)
            times[path] += res.total_time.tolist()
            walls[path].append(res.wall_time)
            stats[path] = res.controller_stats  # per run; identical across rounds (deterministic)
            last[path] = res
            if timer is not None:
                c_in += timer.c_times
                c_qp += timer.qp_optimal
    out: dict[str, Any] = {"duration_s": duration, "rounds": rounds, "steps_per_run": base.steps,
                           "loadavg_before": round(load_before, 2),
                           "loadavg_after": round(os.getloadavg()[0], 2)}
    for path in PATHS:
        out[path] = {**_summary(times[path]), "statuses": stats[path], "wall_time_s": min(walls[path])}
    out["c"]["inside_c_call"] = _summary(c_in)
    if c_qp:
        out["c"]["inside_c_qp_optimal_steps"] = _summary(c_qp)
    c, ex = last["c"], last["python_exact"]
    out["parity"] = {"max_abs_du_c_vs_python_exact": float(np.max(np.abs(c.u - ex.u))),
                     "same_statuses": c.status == ex.status,
                     "max_abs_du_c_vs_python_osqp": float(np.max(np.abs(c.u - last["python"].u)))}
    out["ratios"] = {"python_over_c_median": out["python"]["median_us"] / out["c"]["median_us"],
                     "python_over_c_p99": out["python"]["p99_us"] / out["c"]["p99_us"]}
    med, r = out["c"]["median_us"], out["c"]["p99_over_median"]
    out["targets"] = [
        {"name": "Simulation 1 controller step, one-call C path, median", "value": med,
         "limit": STEP_TARGET_US, "comparison": "<=", "unit": "us", "met": med <= STEP_TARGET_US},
        {"name": "one-call C path, p99 / median", "value": r, "limit": P99_OVER_MEDIAN_TARGET,
         "comparison": "<=", "unit": "x", "met": r <= P99_OVER_MEDIAN_TARGET},
    ]
    return out


def render_native_step(res: dict[str, Any]) -> list[str]:
    """The side-by-side table of :func:`bench_native_step` as Markdown lines."""
    if "error" in res:
        return ["## Controller step: Python path vs one-call C path", "", f"error: {res['error']}", ""]
    labels = {"python": "Python path (OSQP, shipped)", "python_exact": "Python path, exact QP (reference)",
              "c": "one-call C path (`NativeCbfStep2D`)"}
    rows = []
    for path, label in labels.items():
        b = res[path]
        st = b["statuses"]
        counts = ", ".join(f"{k} {v}" for k, v in st.items() if v and k != "hard_failures")
        rows.append(f"| {label} | {b['median_us']:.3g} | {b['p99_us']:.3g} | {b['max_us']:.4g} | "
                    f"{b['p99_over_median']:.2f} | {counts}; hard failures {st.get('hard_failures', 0)} | "
                    f"{b['wall_time_s']:.2f} |")
    ins = res["c"]["inside_c_call"]
    rows.append(f"| inside the C call (timed in C) | {ins['median_us']:.3g} | {ins['p99_us']:.3g} | "
                f"{ins['max_us']:.4g} | {ins['p99_over_median']:.2f} | – | – |")
    qp = res["c"].get("inside_c_qp_optimal_steps")
    if qp:
        rows.append(f"| inside the C call: rows, chain and exact QP, optimal steps | {qp['median_us']:.3g} | "
                    f"{qp['p99_us']:.3g} | {qp['max_us']:.4g} | {qp['p99_over_median']:.2f} | – | – |")
    par, rat = res["parity"], res["ratios"]
    return [f"## Controller step: Python path vs one-call C path (paper.json, {res['duration_s']:g} s, "
            f"{res['rounds']} alternating runs each, {res['steps_per_run']} steps per run)", "",
            "| path | median µs | p99 µs | max µs | p99/median | statuses | wall s (best run) |",
            "|---|---|---|---|---|---|---|", *rows, "",
            f"Python (OSQP) / C: {rat['python_over_c_median']:.2f}× at the median, "
            f"{rat['python_over_c_p99']:.2f}× at p99. Closed-loop parity, C vs exact Python: max |Δu| "
            f"{par['max_abs_du_c_vs_python_exact']:.1e}, statuses identical: {par['same_statuses']}; "
            f"C vs OSQP: max |Δu| {par['max_abs_du_c_vs_python_osqp']:.1e} (OSQP's tolerance). Load average "
            f"{res['loadavg_before']} → {res['loadavg_after']}.", ""]
