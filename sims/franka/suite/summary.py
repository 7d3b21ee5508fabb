"""Summary of Simulation 2 suite records: rates over avoidable scenes with Wilson 95 % intervals.

Per variant (scenes that raised are counted apart; scenes the hold witness does not certify,
:mod:`sims.franka.suite.avoid`, are reported apart and never counted as a success or a failure):

* ``collision``: some body touches some obstacle (the body referee, every URDF collision body and the
  block); ``collision_block``: the block alone (the paper's body set), by the same referee against every
  obstacle; ``by_kind`` per scene kind;
* ``bodies``: per body, the runs in which it touches and its minimum distance over the runs (min, p5,
  median) [m];
* ``h``: runs with an activation starting at h < 0, runs with h < −1e-6 while imposed, the median and the
  minimum of the runs' lowest imposed h; ``cbf_condition``: imposed pair-steps and those where the realized
  ḣ + γh fell below the tolerance of :mod:`sims.cbf_condition`;
* ``relaxed_runs`` (the hard QP infeasible at some step), ``final_error_median`` [m] and
  ``step_p50_median_us`` (the runs' median controller step [µs]);
* the keys of issue 11's ``report.json`` schema: ``collision_rate``, ``unavoidable`` (= not certified),
  ``min_distance_p5`` [m], ``tracking_rms`` (median over runs, [m]), ``qp_fallback_rate`` (relaxed or brake
  steps over all steps) and ``step_us_median`` (median over runs of the runs' median step [µs]).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sims.franka.referee import BLOCK
from sims.franka.suite.scenes import KINDS
from sims.suite.summary import rate, rate_text

H_IMPOSED_TOL = 1e-6  # issue 15: h ≥ −1e-6 whenever imposed
DT = 1e-3  # [s] Simulation 2's control step (scenario.json), for the per-step QP fallback rate


def _stats(x: list[float]) -> dict[str, float | None]:
    if not x:
        return {"min": None, "p5": None, "median": None}
    a = np.asarray(x, dtype=float)
    return {"min": float(a.min()), "p5": float(np.percentile(a, 5)), "median": float(np.median(a))}


def _median(x: list[float]) -> float | None:
    return float(np.median(x)) if x else None


def summarize_variant(recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Summary of one variant's records (module docstring)."""
    ok = [r for r in recs if "error" not in r]
    av = [r for r in ok if r["avoidable"]]
    un = [r for r in ok if not r["avoidable"]]
    bodies = sorted({b for r in av for b in r["body_min_distance"]})
    min_h = [r["min_h_imposed"] for r in av if r["min_h_imposed"] is not None]
    use_cbf = bool(av and av[0]["use_cbf"])
    coll = rate(sum(r["collided"] for r in av), len(av))
    steps = sum(round(r["duration"] / DT) for r in av)
    return {
        # the keys of issue 11's report.json schema first
        "collision_rate": coll["rate"], "unavoidable": len(un),
        "min_distance_p5": _stats([r["min_distance"] for r in av])["p5"],
        "tracking_rms": _median([r["tracking_rms"] for r in av]),
        "qp_fallback_rate": sum(r["qp_failures"] for r in av) / steps if use_cbf and steps else None,
        "step_us_median": _median([r["step_p50_us"] for r in av if r["step_p50_us"] is not None]),
        "scenes": len(recs), "errors": len(recs) - len(ok), "avoidable": len(av), "not_certified": len(un),
        "collision": coll,
        "collision_block": rate(sum(BLOCK in r["bodies_in_contact"] for r in av), len(av)),
        "collision_not_certified": rate(sum(r["collided"] for r in un), len(un)),
        "by_kind": {k: rate(sum(r["collided"] for r in av if r["kind"] == k),
                            sum(1 for r in av if r["kind"] == k)) for k in KINDS},
        "min_distance": _stats([r["min_distance"] for r in av]),
        "bodies": {b: {"runs_in_contact": sum(b in r["bodies_in_contact"] for r in av),
                       **_stats([r["body_min_distance"][b] for r in av if b in r["body_min_distance"]])}
                   for b in bodies},
        "h": None if not use_cbf else {
            "negative_activation_runs": sum(r["negative_activations"] > 0 for r in av),
            "negative_imposed_runs": sum(m < -H_IMPOSED_TOL for m in min_h),
            "min_h_imposed_median": _median(min_h), "min_h_imposed_min": min(min_h) if min_h else None,
        },
        "cbf_condition": None if not use_cbf else {
            "imposed_steps": sum(r["cbf_imposed_steps"] for r in av),
            "violations": sum(r["cbf_violations"] for r in av),
            "runs_with_violations": sum(r["cbf_violations"] > 0 for r in av)},
        "relaxed_runs": sum(r["relaxed_steps"] > 0 for r in av) if use_cbf else None,
        "final_error_median": _median([r["final_tracking_error"] for r in av]),
        "step_p50_median_us": _median([r["step_p50_us"] for r in av if r["step_p50_us"] is not None]),
        "errors_seen": sorted({r["error"] for r in recs if "error" in r})[:5],
    }


def common_seeds(records: Sequence[dict[str, Any]], variants: Sequence[str]) -> set[int]:
    """The seeds that every one of ``variants`` has a record of (errors included)."""
    sets = [{r["seed"] for r in records if r["variant"] == v} for v in variants]
    return set.intersection(*sets) if sets else set()


def summarize(records: Sequence[dict[str, Any]], variants: Sequence[str]) -> dict[str, Any]:
    """{variant: summary} for the given variant names (in that order)."""
    return {v: summarize_variant([r for r in records if r["variant"] == v]) for v in variants}


def _cm(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:+.2f}"


def _num(x: float | None, spec: str, scale: float = 1.0) -> str:
    return "–" if x is None else format(x * scale if scale != 1.0 else x, spec)


def markdown(summary: dict[str, Any], meta: dict[str, Any] | None = None) -> str:
    """The summary as Markdown tables."""
    lines = ["# Simulation 2 random-scene suite", ""]
    if meta:
        lines += [f"Seeds {meta.get('seeds')}, variants {meta.get('variants')}, subset {meta.get('subset')}, "
                  f"{meta.get('workers')} Dask workers, wall {meta.get('wall_time_s', 0):.0f} s.", ""]
    lines += ["Rates over scenes the hold witness certifies avoidable; body referee distances in cm.", "",
              "| variant | scenes | avoidable | any body touches | block touches | not certified: touches | "
              "closest (min / p5 / median) | neg. activation runs | h < −1e-6 imposed runs | relaxed runs | "
              "final error median [cm] | step p50 median [µs] |",
              "|" + "---|" * 12]
    for v, s in summary.items():
        h = s["h"] or {}
        lines.append(
            f"| {v} | {s['scenes']} | {s['avoidable']} | {rate_text(s['collision'])} | "
            f"{rate_text(s['collision_block'])} | "
            f"{rate_text(s['collision_not_certified'])} | {_cm(s['min_distance']['min'])} / "
            f"{_cm(s['min_distance']['p5'])} / {_cm(s['min_distance']['median'])} | "
            f"{h.get('negative_activation_runs', '–')} | {h.get('negative_imposed_runs', '–')} | "
            f"{_num(s['relaxed_runs'], 'd')} | {_num(s['final_error_median'], '.1f', 100)} | "
            f"{_num(s['step_p50_median_us'], '.0f')} |")
    lines += ["", "By scene kind (any body touches, avoidable scenes):", "",
              "| variant | " + " | ".join(KINDS) + " |", "|" + "---|" * (len(KINDS) + 1)]
    lines += [f"| {v} | " + " | ".join(rate_text(s["by_kind"][k]) for k in KINDS) + " |"
              for v, s in summary.items()]
    bodies = sorted({b for s in summary.values() for b in s["bodies"]})
    lines += ["", "Per body: runs in contact, and min / p5 / median of the runs' minimum distance [cm]:", "",
              "| body | " + " | ".join(summary) + " |", "|" + "---|" * (len(summary) + 1)]
    for b in bodies:
        cells = []
        for s in summary.values():
            e = s["bodies"].get(b)
            cells.append("–" if e is None else
                         f"{e['runs_in_contact']}: {_cm(e['min'])} / {_cm(e['p5'])} / {_cm(e['median'])}")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_summary(records: Sequence[dict[str, Any]], variants: Sequence[str], out: Path,
                  meta: dict[str, Any] | None = None) -> list[Path]:
    """Write ``summary.json``, ``summary.md`` and ``min_distance.png`` (:mod:`sims.franka.suite.figure`)
    into ``out``; returns the paths."""
    from sims.franka.suite.figure import write_figure

    s = summarize(records, variants)
    common = common_seeds(records, variants)
    paired = summarize([r for r in records if r["seed"] in common], variants)
    js, md = out / "summary.json", out / "summary.md"
    doc = {"meta": meta or {}, "variants": s, "common_seeds": {"seeds": sorted(common), "variants": paired}}
    js.write_text(json.dumps(doc, indent=1) + "\n")
    text = markdown(s, meta)
    if any(p["scenes"] != v["scenes"] for p, v in zip(paired.values(), s.values(), strict=True)):
        text += (f"\nOn the {len(common)} seeds every variant ran (a paired comparison; any body touches, "
                 "avoidable scenes):\n\n| variant | collision | not certified: collision |\n|---|---|---|\n")
        text += "".join(f"| {v} | {rate_text(p['collision'])} | {rate_text(p['collision_not_certified'])} |\n"
                        for v, p in paired.items())
    md.write_text(text + "\n![closest approach per variant](min_distance.png)\n")
    return [js, md, write_figure(records, variants, out)]
