"""Summary of suite records: collision rates with Wilson 95 % intervals, as a dict and as Markdown.

Rates are over *avoidable* scenes (:mod:`sims.suite.escape`); unavoidable scenes and scenes that raised
are counted apart. Per variant: overall, by number of obstacles, by encounter type (per obstacle: did
the robot touch that obstacle; and per scene by the type of the obstacle met first), activations that
start with h < 0, QP relaxed / brake use, the realized CBF condition (:mod:`sims.suite.record`),
conservatism of the collision-free runs, and the heuristic causes of the first contact.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError
from sims.suite.scenes import KINDS

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (fractions in [0, 1]); (0, 1) for n = 0."""
    if n < 0 or k < 0 or k > n:
        raise InvalidParameterError("need 0 <= k <= n", k=k, n=n)
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, mid - half)  # exact ends: the formula leaves round-off there
    hi = 1.0 if k == n else min(1.0, mid + half)
    return lo, hi


def rate(k: int, n: int) -> dict[str, Any]:
    """{k, n, rate, ci95} (rate None for n = 0)."""
    lo, hi = wilson(k, n)
    return {"k": k, "n": n, "rate": k / n if n else None, "ci95": [lo, hi]}


def _median(x: list[float]) -> float | None:
    return float(np.median(x)) if x else None


def _overridden(r: dict[str, Any]) -> int:
    """Steps where the gatekeeper applied something other than the QP's input (0 without it)."""
    g = r.get("guard", {})
    return int(g.get("backup", 0) + g.get("plan", 0) + g.get("uncertified", 0))


def summarize_variant(recs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Summary of one variant's records (module docstring)."""
    ok = [r for r in recs if r.get("error") is None]
    av = [r for r in ok if r["avoidable"]]
    un = [r for r in ok if not r["avoidable"]]
    coll = [r for r in av if r["collided"]]
    by_n = {n: rate(sum(r["collided"] for r in av if r["n_obstacles"] == n),
                    sum(1 for r in av if r["n_obstacles"] == n)) for n in (1, 2, 3)}
    obs = [o for r in av for o in r["obstacles"]]
    by_kind = {k: rate(sum(o["collided"] for o in obs if o["kind"] == k),
                       sum(1 for o in obs if o["kind"] == k)) for k in KINDS}
    by_first = {k: rate(sum(r["collided"] for r in av if r["first_kind"] == k),
                        sum(1 for r in av if r["first_kind"] == k)) for k in KINDS}
    by_motion = {m: rate(sum(o["collided"] for o in obs if o["motion"] == m),
                         sum(1 for o in obs if o["motion"] == m)) for m in ("constant", "arc")}
    neg = [r for r in av if r["negative_activations"] > 0]
    qpf = [r for r in av if r["relaxed_steps"] + r["brake_steps"] > 0]
    cc = [r["cbf_condition"] for r in av]
    mins = [c["min_realized"] for c in cc if c["min_realized"] is not None]
    free = [r for r in av if not r["collided"]]
    return {
        "scenes": len(recs), "errors": len(recs) - len(ok), "avoidable": len(av), "unavoidable": len(un),
        "collision": rate(len(coll), len(av)),
        "collision_unavoidable": rate(sum(r["collided"] for r in un), len(un)),
        "per_obstacle": rate(sum(o["collided"] for o in obs), len(obs)),
        "by_obstacles": by_n, "by_kind": by_kind, "by_first_kind": by_first, "by_motion": by_motion,
        "negative_activation_runs": len(neg),
        "negative_activation_collided": sum(r["collided"] for r in neg),
        "qp_failing_runs": len(qpf), "brake_runs": sum(1 for r in av if r["brake_steps"] > 0),
        "guard_runs": sum(1 for r in av if _overridden(r) > 0),
        "guard_steps": {g: sum(r.get("guard", {}).get(g, 0) for r in av)
                        for g in ("qp", "backup", "plan", "uncertified")},
        "cbf_condition": {
            "imposed_steps": sum(c["imposed_steps"] for c in cc),
            "violations": sum(c["violations"] for c in cc),
            "violations_qp_satisfied": sum(c["violations_qp_satisfied"] for c in cc),
            "violations_qp_failing": sum(c["violations_qp_failing"] for c in cc),
            "runs_with_violations": sum(1 for c in cc if c["violations"] > 0),
            "model_shortfalls": sum(c["model_shortfalls"] for c in cc),
            "min_realized": min(mins) if mins else None,
        },
        "collision_free": {"tracking_rms_median": _median([r["tracking_rms"] for r in free]),
                           "progress_ratio_median": _median([r["progress_ratio"] for r in free
                                                             if r["progress_ratio"] is not None]),
                           "time_stopped_median": _median([r["time_stopped_s"] for r in free])},
        "causes": dict(Counter(r["cause"] for r in coll).most_common()),
        "avoided_by": dict(Counter(r["family"] for r in av).most_common()),
    }


def summarize(records: Sequence[dict[str, Any]], variants: Sequence[str]) -> dict[str, Any]:
    """{variant: summary} for the given variant names (in that order)."""
    return {v: summarize_variant([r for r in records if r["variant"] == v]) for v in variants}


def rate_text(r: dict[str, Any]) -> str:
    """A :func:`rate` as ``k/n = x % [lo, hi]`` (percent, one decimal), ``–`` for n = 0."""
    if not r["n"]:
        return "–"
    lo, hi = r["ci95"]
    return f"{r['k']}/{r['n']} = {100 * r['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"


def _fmt(x: float | None, spec: str = ".3g") -> str:
    return "–" if x is None else format(x, spec)


def markdown(summary: dict[str, Any], title: str = "Simulation 1 random-scene suite") -> str:
    """The summary as Markdown: one column per variant."""
    names = list(summary)
    rows: list[tuple[str, list[str]]] = [
        ("scenes (errors)", [f"{s['scenes']} ({s['errors']})" for s in summary.values()]),
        ("unavoidable (not counted)", [str(s["unavoidable"]) for s in summary.values()]),
        ("**collision, avoidable scenes**", [f"**{rate_text(s['collision'])}**" for s in summary.values()]),
        ("collision, unavoidable scenes", [rate_text(s["collision_unavoidable"]) for s in summary.values()]),
        ("per obstacle", [rate_text(s["per_obstacle"]) for s in summary.values()]),
    ]
    rows += [(f"{n} obstacle{'s' if n > 1 else ''}",
              [rate_text(s["by_obstacles"][n]) for s in summary.values()]) for n in (1, 2, 3)]
    rows += [(f"obstacle type {k}", [rate_text(s["by_kind"][k]) for s in summary.values()]) for k in KINDS]
    rows += [(f"scene, first met {k}", [rate_text(s["by_first_kind"][k]) for s in summary.values()])
             for k in KINDS]
    rows += [(f"obstacle motion {m}", [rate_text(s["by_motion"][m]) for s in summary.values()])
             for m in ("constant", "arc")]
    rows += [
        ("runs with an activation at h < 0 (collided)",
         [f"{s['negative_activation_runs']} ({s['negative_activation_collided']})"
          for s in summary.values()]),
        ("runs with relaxed/brake steps (brake)",
         [f"{s['qp_failing_runs']} ({s['brake_runs']})" for s in summary.values()]),
        ("runs where the gatekeeper overrode the QP",
         [str(s["guard_runs"]) for s in summary.values()]),
        ("gatekeeper steps backup / plan / uncertified",
         [f"{g['backup']} / {g['plan']} / {g['uncertified']}"
          for g in (s["guard_steps"] for s in summary.values())]),
        ("imposed steps", [str(s["cbf_condition"]["imposed_steps"]) for s in summary.values()]),
        ("realized-condition violations (QP satisfied / failing)",
         [f"{c['violations']} ({c['violations_qp_satisfied']} / {c['violations_qp_failing']})"
          for c in (s["cbf_condition"] for s in summary.values())]),
        ("runs with violations", [str(s["cbf_condition"]["runs_with_violations"]) for s in summary.values()]),
        ("min realized ḣ + γh [1/s]", [_fmt(s["cbf_condition"]["min_realized"]) for s in summary.values()]),
        ("steps realized < predicted − 0.05 /s",
         [str(s["cbf_condition"]["model_shortfalls"]) for s in summary.values()]),
        ("median tracking RMS, collision-free [m]",
         [_fmt(s["collision_free"]["tracking_rms_median"]) for s in summary.values()]),
        ("median progress / nominal, collision-free",
         [_fmt(s["collision_free"]["progress_ratio_median"]) for s in summary.values()]),
        ("median time stopped, collision-free [s]",
         [_fmt(s["collision_free"]["time_stopped_median"]) for s in summary.values()]),
    ]
    lines = [f"# {title}", "", "| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    lines += [f"| {label} | " + " | ".join(vals) + " |" for label, vals in rows]
    lines += ["", "Cause of the earliest contact (heuristic, `sims/suite/record.py`):", ""]
    for n, s in summary.items():
        causes = ", ".join(f"{k} {v}" for k, v in s["causes"].items()) or "none"
        lines.append(f"- {n}: {causes}")
    fams = next(iter(summary.values()))["avoided_by"] if summary else {}
    lines += ["", "Avoidability witness families: " + (", ".join(f"{k} {v}" for k, v in fams.items())
                                                        or "none"), ""]
    return "\n".join(lines)
