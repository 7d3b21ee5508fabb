"""The methods compared by the evaluation (issue 11 item 1), as suite variants (:class:`sims.suite.runner.
Variant`: scenario keys merged into each scene) with a noise level (:mod:`sims.eval.noise`).

=================  ======================================================================================
name               controller
=================  ======================================================================================
paper              DP-CBF with the paper's trigger (eq. 36), CBF-QP alone (``sims/mobile/paper.json``)
latched            DP-CBF with the latched trigger (``runtime.barriers.trigger``), CBF-QP alone
latched_gk         the shipped settings (``sims/mobile/scenario.json``): latched DP-CBF + certified backup
paper_gk           the paper's trigger + certified backup
latched_gk_robust  latched_gk whose backup averages the perceived velocities over 1 s and trusts its
                   prediction only within 5 % of the obstacle's speed times the time ahead
distance_hocbf     distance of bounding circles as a second-order HOCBF (Xiao & Belta), γ1 = 1 /s
distance_hocbf3    the same with 3 circles covering each obstacle
c3bf               collision-cone CBF on bounding circles (Thontepu et al. 2023)
min_scaling_hocbf  α̃ − α0 of the full rectangles' minimum scaling factor (problem 8, no projection, κ = 20,
                   α0 = 1.02) as a second-order HOCBF with the heading rate as an extended state, γ1 = 1 /s
nocbf              the clipped nominal controller (every scene is built to collide with it)
=================  ======================================================================================

All CBF methods share the scene's QP (γ, weights, box, slack) and the braking fallback; the baselines run
without the backup (they are compared with the paper's CBF-QP, and ``*_gk`` shows what the backup adds).
A run is named ``METHOD@LEVEL`` (e.g. ``c3bf@0.1``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from runtime.errors import InvalidParameterError
from sims.eval.noise import LEVELS
from sims.suite.runner import Variant, shipped_variants

_OFF = {"mode": "off"}
BASELINES: dict[str, dict[str, Any]] = {
    "distance_hocbf": {"barrier": {"kind": "distance_hocbf", "gamma1": 1.0, "circles": 1}, "backup": _OFF},
    "distance_hocbf3": {"barrier": {"kind": "distance_hocbf", "gamma1": 1.0, "circles": 3}, "backup": _OFF},
    "c3bf": {"barrier": {"kind": "c3bf"}, "backup": _OFF},
    "min_scaling_hocbf": {"barrier": {"kind": "min_scaling_hocbf", "gamma1": 1.0, "kappa": 20.0,
                                      "alpha0": 1.02}, "backup": _OFF},
}
ROBUST_BACKUP = {"mode": "gatekeeper", "velocity_window": 1.0, "velocity_uncertainty": 0.05}
DEFAULT_METHODS = ("paper", "latched", "latched_gk", "distance_hocbf", "c3bf", "min_scaling_hocbf", "nocbf")
QUICK_METHODS = ("paper", "latched", "latched_gk", "distance_hocbf", "c3bf", "nocbf")
SHIPPED = "latched_gk"


@dataclass(frozen=True)
class Run(Variant):
    """One method at one noise level; ``name`` is ``METHOD@LEVEL``."""

    method: str = ""
    noise: str = "0"


def known_methods() -> dict[str, Variant]:
    """Method name → its variant (module table)."""
    out = dict(shipped_variants())
    out.update({k: Variant(k, v) for k, v in BASELINES.items()})
    out["latched_gk_robust"] = Variant("latched_gk_robust",
                                       {**out["latched_gk"].overrides, "backup": ROBUST_BACKUP})
    return out


def runs(methods: list[str] | tuple[str, ...], levels: list[str] | tuple[str, ...],
         duration: float | None = None) -> list[Run]:
    """The runs of every method at every level (``nocbf`` at level 0 only: it has no barrier to perturb);
    ``duration`` [s] overrides the scenes' length.

    Raises
    ------
    InvalidParameterError
        An unknown method or level.
    """
    known = known_methods()
    bad = [m for m in methods if m not in known] + [n for n in levels if n not in LEVELS]
    if bad:
        raise InvalidParameterError(f"unknown methods or noise levels {bad} (methods: {sorted(known)}, "
                                    f"levels: {list(LEVELS)})", bad=bad)
    out = []
    for m in methods:
        v = known[m]
        ov = dict(v.overrides) | ({"duration": duration} if duration is not None else {})
        for n in levels:
            if v.use_cbf or n == "0":
                out.append(Run(f"{m}@{n}", ov, v.use_cbf, method=m, noise=n))
    return out
