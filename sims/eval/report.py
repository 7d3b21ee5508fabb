"""Aggregation of evaluation records into ``report.json`` and ``report.md`` (issue 11 items 3–4).

Per method and noise level, over the scenes that ran without error: collision rate over the *avoidable*
scenes by the pymunk referee with its Wilson 95 % interval (unavoidable scenes counted apart, never as
successes), the exact minimum distance (5th percentile, median, minimum), conservatism of the
collision-free avoidable runs (median tracking RMS [m], progress along the line as a fraction of the
nominal run's, time stopped [s]), the QP fallback rate (steps where the hard QP did not deliver, pooled,
and the fraction of runs with one), runs with an activation that starts at h < 0, and the controller time
per step [µs] pooled over all steps (median and p99 from the runs' histograms, :data:`sims.eval.run.
STEP_BINS`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError
from sims.eval.noise import LEVELS
from sims.eval.run import STEP_BINS
from sims.suite.summary import rate, rate_text

_CENTRES = np.sqrt(STEP_BINS[:-1] * STEP_BINS[1:]) * 1e6  # geometric bin centres [µs]


def _q(x: list[float], q: float) -> float | None:
    return float(np.percentile(x, q)) if x else None


def pooled_percentile(hists: Sequence[Sequence[int]], q: float) -> float | None:
    """The q-th percentile [µs] of the pooled step times (bin centre; bins are 6 % wide)."""
    if not hists:
        return None
    c = np.sum(np.asarray(hists, dtype=np.int64), axis=0)
    if c.sum() == 0:
        return None
    k = int(np.searchsorted(np.cumsum(c), q / 100.0 * c.sum()))
    return float(_CENTRES[min(k, c.size - 1)])


def aggregate(recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The statistics of one (method, level) (module docstring)."""
    ok = [r for r in recs if r.get("error") is None]
    av = [r for r in ok if r["avoidable"]]
    un = [r for r in ok if not r["avoidable"]]
    coll = rate(sum(r["collided"] for r in av), len(av))
    free = [r for r in av if not r["collided"]]
    dmin = [r["min_distance"] for r in av]
    steps = sum(r["steps"] for r in av)
    fb = sum(r["fallback_steps"] for r in av)
    hists = [r["step_hist"] for r in ok]
    return {
        "scenes": len(recs), "errors": len(recs) - len(ok), "avoidable": len(av), "unavoidable": len(un),
        "collision_rate": coll["rate"], "collisions": coll["k"], "collision_ci95": coll["ci95"],
        "collision_unavoidable": sum(r["collided"] for r in un),
        "min_distance_p5": _q(dmin, 5), "min_distance_median": _q(dmin, 50),
        "min_distance_min": min(dmin) if dmin else None,
        "tracking_rms": _q([r["tracking_rms"] for r in free], 50),
        "progress_ratio": _q([r["progress_ratio"] for r in free if r["progress_ratio"] is not None], 50),
        "time_stopped_s": _q([r["time_stopped_s"] for r in free], 50),
        "qp_fallback_rate": fb / steps if steps else None,
        "qp_fallback_runs": rate(sum(r["fallback_steps"] > 0 for r in av), len(av))["rate"],
        "negative_activation_runs": sum(r["negative_activations"] > 0 for r in av),
        "step_us_median": pooled_percentile(hists, 50), "step_us_p99": pooled_percentile(hists, 99),
        "error_messages": sorted({str(r["error"]) for r in recs if r.get("error") is not None})[:5],
    }


def build_report(recs: Sequence[dict[str, Any]], methods: Sequence[str], levels: Sequence[str],
                 seeds: Sequence[int], meta: dict[str, Any],
                 franka: dict[str, Any] | None = None) -> dict[str, Any]:
    """report.json: ``{"suites": {"mobile": {...}, "franka": {...}}, "run": meta}``; a method's top-level
    statistics are those of noise level ``"0"``, and ``noise`` holds every level it ran at. ``franka``:
    the Simulation 2 suite (:func:`franka_suite`), or None (reported as not run)."""
    out: dict[str, Any] = {}
    for m in methods:
        per = {n: aggregate([r for r in recs if r["method"] == m and r["noise"] == n]) for n in levels}
        per = {n: s for n, s in per.items() if s["scenes"]}
        base = per.get("0") or next(iter(per.values()), aggregate([]))
        out[m] = {**base, "noise": per}
    mobile = {"seeds": len(seeds), "first_seed": min(seeds) if seeds else None, "levels": list(levels),
              "level_definitions": {n: {"sigma": sg, "bias": b} for n, (sg, b) in LEVELS.items()
                                    if n in levels},
              "methods": out}
    if franka is None:
        franka = {"status": "not_run",
                  "reason": "no --franka-suite folder given (python -m sims.franka.suite)"}
    return {"suites": {"mobile": mobile, "franka": franka}, "run": meta}


def franka_suite(folder: Path) -> dict[str, Any]:
    """The ``franka`` suite of report.json from a finished ``python -m sims.franka.suite`` folder (its
    ``summary.json`` and ``meta.json``): ``{"status": "run", "seeds": N, "methods": {NAME: summary}}``,
    each summary with the schema's keys (:mod:`sims.franka.suite.summary`). A noisy variant
    ``NAME@LEVEL`` (``--noise``) is not a method of its own: its summary is ``methods[NAME]["noise"][LEVEL]``
    (every method's ``noise`` also holds ``"0"``, its own summary, as in the mobile suite).

    Raises
    ------
    InvalidParameterError
        The folder has no readable summary.json / meta.json.
    """
    try:
        summary = json.loads((folder / "summary.json").read_text())
        meta = json.loads((folder / "meta.json").read_text())
    except (OSError, ValueError) as e:
        raise InvalidParameterError(f"{folder} is not a finished Franka suite folder: {e}",
                                    folder=str(folder)) from None
    variants: dict[str, Any] = summary["variants"]
    methods = {k: {**v, "noise": {"0": v}} for k, v in variants.items() if "@" not in k}
    for k, v in variants.items():
        base, _, level = k.partition("@")
        if level:
            if base not in methods:
                raise InvalidParameterError(f"{folder}: noisy variant {k} without its noise-free {base}",
                                            folder=str(folder))
            methods[base]["noise"][level] = v
    seeds = max((m["scenes"] for m in methods.values()), default=0)
    return {"status": "run", "seeds": seeds, "source": str(folder), "run": meta, "methods": methods}


def _pct(s: dict[str, Any]) -> str:
    if not s["avoidable"]:
        return "–"
    lo, hi = s["collision_ci95"]
    return (f"{s['collisions']}/{s['avoidable']} = {100 * s['collision_rate']:.1f} % "
            f"[{100 * lo:.0f}, {100 * hi:.0f}]")


def _f(x: float | None, spec: str = ".3g") -> str:
    return "–" if x is None else format(x, spec)


def markdown(report: dict[str, Any], figures: Sequence[str] = ()) -> str:
    """report.md: the tables of the mobile suite, then the figures."""
    mob = report["suites"]["mobile"]
    ms, levels, run = mob["methods"], mob["levels"], report["run"]
    lines = ["# Evaluation: the directional projection CBF against baselines (Simulation 1)", "",
             f"{mob['seeds']} random scenes (`sims.suite.scenes`, seeds {mob['first_seed']}–"
             f"{mob['first_seed'] + mob['seeds'] - 1}), duration {run.get('duration') or 'of the scenes'}; "
             f"code {run['code_hash']}; {run['computed']} runs computed, {run['cached']} from the cache; "
             f"wall time {run['wall_time_s']:.0f} s on {run['workers']} workers.", "",
             "Collision rates are over the avoidable scenes (pymunk referee; Wilson 95 % intervals); "
             "conservatism over the collision-free avoidable runs; controller time per step pooled over "
             "all steps.", "",
             "## Without noise", "",
             "| method | collision | unavoidable | min dist p5 / median [m] | tracking RMS [m] | progress "
             "| stopped [s] | QP fallback steps (runs) | activations at h<0 (runs) | step µs median / p99 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for m, s in ms.items():
        fb = "–" if s["qp_fallback_rate"] is None else \
            f"{100 * s['qp_fallback_rate']:.2f} % ({100 * (s['qp_fallback_runs'] or 0):.0f} %)"
        lines.append(f"| {m} | {_pct(s)} | {s['unavoidable']} | {_f(s['min_distance_p5'])} / "
                     f"{_f(s['min_distance_median'])} | {_f(s['tracking_rms'])} | "
                     f"{_f(s['progress_ratio'])} | "
                     f"{_f(s['time_stopped_s'])} | {fb} | {s['negative_activation_runs']} | "
                     f"{_f(s['step_us_median'], '.0f')} / {_f(s['step_us_p99'], '.0f')} |")
    lines += ["", "## Collision rate by velocity noise", "",
              "Noise on the obstacle velocity the controller perceives (`sims/eval/noise.py`): σ = 5, 10, "
              "20 % of the relative speed, and a bias that underestimates the closing speed by 20 %. The "
              "barriers and the backup of the `*_gk` methods see the same perceived velocity.", "",
              "| method | " + " | ".join(levels) + " |", "|---" * (len(levels) + 1) + "|"]
    for m, s in ms.items():
        lines.append(f"| {m} | " + " | ".join(_pct(s["noise"][n]) if n in s["noise"] else "–"
                                             for n in levels) + " |")
    lines += ["", "## Minimum distance p5 [m] by velocity noise", "",
              "| method | " + " | ".join(levels) + " |", "|---" * (len(levels) + 1) + "|"]
    for m, s in ms.items():
        lines.append(f"| {m} | " + " | ".join(_f(s["noise"][n]["min_distance_p5"]) if n in s["noise"]
                                             else "–" for n in levels) + " |")
    errs = {m: s["errors"] for m, s in ms.items() if s["errors"]}
    lines += ["", f"Runs that raised: {errs or 'none'}.", ""]
    lines += [f"![{f}]({f})" for f in figures]
    fr = report["suites"]["franka"]
    if fr["status"] != "run":
        lines += ["", f"Franka suite: {fr['status']} ({fr.get('reason', '')}).", ""]
        return "\n".join(lines)
    lines += ["", "## Simulation 2 (Franka, every body refereed)", "",
              f"{fr['seeds']} random scenes (`sims.franka.suite`, seeds {fr['run'].get('seeds')}; "
              f"some methods on a subset: {fr['run'].get('subset') or 'none'}); no velocity noise. "
              "Collision: any body touches any obstacle, over the scenes the hold witness certifies "
              "avoidable.", "",
              "| method | collision | not certified | min dist p5 [m] | tracking RMS [m] | QP fallback steps "
              "| step µs median |", "|---|---|---|---|---|---|---|"]
    for m, s in fr["methods"].items():
        pct = rate_text(s["collision"])
        fb = "–" if s["qp_fallback_rate"] is None else f"{100 * s['qp_fallback_rate']:.2f} %"
        lines.append(f"| {m} | {pct} | {s['unavoidable']} | {_f(s['min_distance_p5'])} | "
                     f"{_f(s['tracking_rms'])} | {fb} | {_f(s['step_us_median'], '.0f')} |")
    noisy = {m: s["noise"] for m, s in fr["methods"].items() if len(s["noise"]) > 1}
    if noisy:
        fl = list(dict.fromkeys(n for per in noisy.values() for n in per))
        lines += ["", "Velocity noise on what each body–obstacle pair's barrier sees (the same levels); "
                  "collision over the avoidable scenes each ran on:", "",
                  "| method | " + " | ".join(fl) + " |", "|---" * (len(fl) + 1) + "|"]
        for m, per in noisy.items():
            lines.append(f"| {m} | " + " | ".join(rate_text(per[n]["collision"]) if n in per else "–"
                                                 for n in fl) + " |")
    return "\n".join(lines) + "\n"
