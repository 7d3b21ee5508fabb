"""Simulation 1's controller step, Python path vs one-call C path, side by side in one process (issue 12
item 3).

Two scenes are run closed-loop with each controller of :func:`sims.mobile.simulate.make_controller`:
``paper`` (``sims/mobile/paper.json``: the DP-CBF-QP alone, eq. 36's trigger) and ``shipped``
(``sims/mobile/scenario.json``: the latched trigger, evaluated in C on the C paths, and the certified backup
after the controller: NumPy on the Python paths, ``backup.solver = "native"``, one C call, on the C paths).
The paths:

* ``python`` — ``CbfQpController`` with OSQP, the shipped path (Python barriers, Lie derivatives, rows and
  fallback chain; OSQP for the QP);
* ``python_exact`` — the same Python path with the exact dense QP (``qp_solver="exact"``): the reference the
  C path is tested against to 1e-9;
* ``c`` — ``NativeCbfStep2D.step``: the whole step (every barrier and latch, Lie derivatives, rows, chain,
  exact QP) in one C call, with its ``StepRecord``;
* ``c_input`` — ``NativeCbfStep2D.step_input``: the same C call returning u only (the record is built after
  the timed call, for the simulation's logs).

The paths are run alternately, ``rounds`` times each; a path's per-step time is the controller call timed
around it (input marshalling and the record included where the call builds one; plant, pymunk, logging and
the backup excluded). On the C path the time inside the C call (timed in C) is reported too, and on the
shipped scene the backup's own time per step and the whole step (controller and backup) of every path.
Parity: max |Δu| between the C and the exact Python runs (the same closed loop when every step agrees),
their status counts and, with the backup, its status at every step.
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Any

import numpy as np

STEP_TARGET_US = 10.0
P99_OVER_MEDIAN_TARGET = 3.0
PATHS = {"python": "osqp", "python_exact": "exact", "c": "native", "c_input": "native"}
SCENES = ("paper", "shipped")


def _summary(samples_s: list[float]) -> dict[str, Any]:
    x = 1e6 * np.asarray(samples_s, dtype=float)
    p50, p99 = np.percentile(x, [50, 99])
    return {"median_us": float(p50), "p99_us": float(p99), "max_us": float(x.max()),
            "mean_us": float(x.mean()), "p99_over_median": float(p99 / p50), "n": int(x.size)}


class _Timer:
    """A controller factory for ``simulate`` that times each controller call and keeps the C path's
    in-call times."""

    def __init__(self, sc: Any, path: str) -> None:
        self.sc, self.path = sc, path
        self.times: list[float] = []  # seconds per controller call
        self.rec_total: list[float] = []  # the record's total_time (what simulate adds the backup to)
        self.c_times: list[float] = []
        self.qp_optimal: list[float] = []  # C time of rows + chain + exact QP on steps with status optimal

    def __call__(self, barriers: list[Any]) -> Any:
        from sims.mobile.simulate import make_controller

        self.ctrl = make_controller(self.sc, barriers, PATHS[self.path])
        return self

    @property
    def stats(self) -> dict[str, int]:
        return self.ctrl.stats  # type: ignore[no-any-return]

    def step(self, *args: Any, **kwargs: Any) -> Any:
        if self.path == "c_input":
            t0 = time.perf_counter()
            self.ctrl.step_input(*args, **kwargs)
            self.times.append(time.perf_counter() - t0)
            rec = self.ctrl.last_record()
        else:
            t0 = time.perf_counter()
            rec = self.ctrl.step(*args, **kwargs)
            self.times.append(time.perf_counter() - t0)
        self.rec_total.append(rec.total_time)
        if self.path.startswith("c"):
            self.c_times.append(self.ctrl.c_time)
            if rec.status == "optimal":
                self.qp_optimal.append(self.ctrl.c_time - rec.barrier_time)
        return rec


def _scene(name: str, duration: float) -> Any:
    from sims.mobile.scenario import DEFAULT_SCENARIO, PAPER_SCENARIO, load_scenario

    return load_scenario(PAPER_SCENARIO if name == "paper" else DEFAULT_SCENARIO, duration=duration)


def bench_scene(name: str, duration: float, rounds: int) -> dict[str, Any]:
    """The four paths (module docstring) on one scene for ``duration`` s each, ``rounds`` times
    alternately: per-path timing, statuses, parity and ratios."""
    from sims.mobile.simulate import simulate

    base = _scene(name, duration)
    times: dict[str, list[float]] = {p: [] for p in PATHS}
    stats: dict[str, dict[str, int]] = {}
    walls: dict[str, list[float]] = {p: [] for p in PATHS}
    c_in: list[float] = []
    c_qp: list[float] = []
    backup: dict[str, list[float]] = {"numpy": [], "native": []}
    whole: dict[str, list[float]] = {p: [] for p in PATHS}
    last: dict[str, Any] = {}
    gated = base.backup.mode != "off"
    for _ in range(rounds):
        for path, solver in PATHS.items():
            solver_b = "native" if path.startswith("c") else "numpy"
            sc = dataclasses.replace(base, qp=dataclasses.replace(base.qp, solver=solver),
                                     backup=dataclasses.replace(base.backup, solver=solver_b))
            timer = _Timer(sc, path)
            res = simulate(sc, controller=timer)
            times[path] += timer.times
            walls[path].append(res.wall_time)
            stats[path] = res.controller_stats  # per run; identical across rounds (deterministic)
            last[path] = res
            if gated:
                whole[path] += res.total_time.tolist()
                if path in ("python", "c"):
                    backup[solver_b] += (res.total_time - np.asarray(timer.rec_total)).tolist()
            if path == "c":
                c_in += timer.c_times
                c_qp += timer.qp_optimal
    out: dict[str, Any] = {"scenario": "paper.json" if name == "paper" else "scenario.json",
                           "trigger": base.trigger.mode, "backup": base.backup.mode,
                           "steps_per_run": base.steps}
    for path in PATHS:
        out[path] = {**_summary(times[path]), "statuses": stats[path], "wall_time_s": min(walls[path])}
    out["c"]["inside_c_call"] = _summary(c_in)
    if c_qp:
        out["c"]["inside_c_qp_optimal_steps"] = _summary(c_qp)
    c, ci, ex = last["c"], last["c_input"], last["python_exact"]
    out["parity"] = {"max_abs_du_c_vs_python_exact": float(np.max(np.abs(c.u - ex.u))),
                     "max_abs_du_c_input_vs_c": float(np.max(np.abs(ci.u - c.u))),
                     "same_statuses": c.status == ex.status == ci.status,
                     "max_abs_du_c_vs_python_osqp": float(np.max(np.abs(c.u - last["python"].u)))}
    if gated:
        out["backup_per_step"] = {b: _summary(x) for b, x in backup.items()}
        for path in PATHS:
            out[path]["with_backup"] = _summary(whole[path])
        out["parity"]["same_guard_c_vs_python_exact"] = last["c"].guard == last["python_exact"].guard
    out["ratios"] = {"python_over_c_median": out["python"]["median_us"] / out["c"]["median_us"],
                     "python_over_c_p99": out["python"]["p99_us"] / out["c"]["p99_us"],
                     "python_over_c_input_median": out["python"]["median_us"] / out["c_input"]["median_us"]}
    if gated:
        out["ratios"]["python_over_c_with_backup_median"] = (out["python"]["with_backup"]["median_us"]
                                                             / out["c"]["with_backup"]["median_us"])
    return out


def bench_native_step(duration: float = 60.0, rounds: int = 2) -> dict[str, Any]:
    """:func:`bench_scene` on the paper's scene (top-level keys) and the shipped one (``shipped``), with
    the targets of issue 12 item 3 stated for both C entry points."""
    load_before = os.getloadavg()[0]
    out = bench_scene("paper", duration, rounds)
    out["shipped"] = bench_scene("shipped", duration, rounds)
    out.update(duration_s=duration, rounds=rounds, loadavg_before=round(load_before, 2),
               loadavg_after=round(os.getloadavg()[0], 2))
    targets = []
    for scene, blk in (("paper", out), ("shipped", out["shipped"])):
        for path, label in (("c", "step, with its record"), ("c_input", "step_input, u only")):
            med, r = blk[path]["median_us"], blk[path]["p99_over_median"]
            targets += [
                {"name": f"Simulation 1 controller step ({scene}), one-call C path, {label}, median",
                 "value": med, "limit": STEP_TARGET_US, "comparison": "<=", "unit": "us",
                 "met": med <= STEP_TARGET_US},
                {"name": f"one-call C path ({scene}), {label}, p99 / median", "value": r,
                 "limit": P99_OVER_MEDIAN_TARGET, "comparison": "<=", "unit": "x",
                 "met": r <= P99_OVER_MEDIAN_TARGET},
            ]
    out["targets"] = targets
    return out


_LABELS = {"python": "Python path (OSQP, shipped)", "python_exact": "Python path, exact QP (reference)",
           "c": "one-call C path, `NativeCbfStep2D.step` (with its record)",
           "c_input": "one-call C path, `NativeCbfStep2D.step_input` (u only)"}


def _render_scene(title: str, res: dict[str, Any]) -> list[str]:
    rows = []
    for path, label in _LABELS.items():
        b = res[path]
        st = b["statuses"]
        counts = ", ".join(f"{k} {v}" for k, v in st.items() if v and k != "hard_failures")
        rows.append(f"| {label} | {b['median_us']:.3g} | {b['p99_us']:.3g} | {b['max_us']:.4g} | "
                    f"{b['p99_over_median']:.2f} | {counts}; hard failures {st.get('hard_failures', 0)} | "
                    f"{b['wall_time_s']:.2f} |")
    bk = res.get("backup_per_step") or {}
    extra = [("inside the C call (timed in C)", res["c"]["inside_c_call"]),
             ("inside the C call: rows, chain and exact QP, optimal steps",
              res["c"].get("inside_c_qp_optimal_steps")),
             ("certified backup after the controller, NumPy (Python paths), per step", bk.get("numpy")),
             ("certified backup after the controller, one C call (C paths), per step", bk.get("native"))]
    extra += [(f"whole step with the backup: {_LABELS[p]}", res[p].get("with_backup")) for p in PATHS]
    for label, blk in extra:
        if blk:
            rows.append(f"| {label} | {blk['median_us']:.3g} | {blk['p99_us']:.3g} | {blk['max_us']:.4g} | "
                        f"{blk['p99_over_median']:.2f} | – | – |")
    par, rat = res["parity"], res["ratios"]
    return [f"### {title} (trigger {res['trigger']}, backup {res['backup']}; {res['steps_per_run']} steps "
            "per run)", "",
            "| path | median µs | p99 µs | max µs | p99/median | statuses | wall s (best run) |",
            "|---|---|---|---|---|---|---|", *rows, "",
            f"Python (OSQP) / C: {rat['python_over_c_median']:.2f}× at the median "
            f"({rat['python_over_c_input_median']:.2f}× against `step_input`), "
            f"{rat['python_over_c_p99']:.2f}× at p99. Closed-loop parity, C vs exact Python: max |Δu| "
            f"{par['max_abs_du_c_vs_python_exact']:.1e}, `step_input` vs `step` "
            f"{par['max_abs_du_c_input_vs_c']:.1e}, statuses identical: {par['same_statuses']}; C vs OSQP: "
            f"max |Δu| {par['max_abs_du_c_vs_python_osqp']:.1e} (OSQP's tolerance)."
            + _backup_line(par, rat),
            ""]


def _backup_line(par: dict[str, Any], rat: dict[str, Any]) -> str:
    if "python_over_c_with_backup_median" not in rat:
        return ""
    return (f" With the backup: the whole step {rat['python_over_c_with_backup_median']:.1f}× faster on the "
            f"C paths at the median; backup statuses identical at every step: "
            f"{par['same_guard_c_vs_python_exact']}.")


def render_native_step(res: dict[str, Any]) -> list[str]:
    """The side-by-side tables of :func:`bench_native_step` as Markdown lines."""
    if "error" in res:
        return ["## Controller step: Python path vs one-call C path", "", f"error: {res['error']}", ""]
    return [f"## Controller step: Python path vs one-call C path ({res['duration_s']:g} s per run, "
            f"{res['rounds']} alternating runs of each path; load average {res['loadavg_before']} → "
            f"{res['loadavg_after']})", "",
            *_render_scene("paper.json: the DP-CBF-QP alone", res),
            *_render_scene("scenario.json: the shipped settings", res["shipped"])]
