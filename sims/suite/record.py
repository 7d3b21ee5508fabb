"""Per-run record of the suite: what :func:`sims.mobile.metrics.compute_metrics` reports, plus the realized
versus predicted CBF condition, conservatism and a heuristic cause of the first contact.

The CBF condition (issue 9 item 4: realized ḣ + γh beside the QP's prediction at every imposed step) is
:func:`sims.cbf_condition.cbf_condition`, as in ``metrics.json`` (``compute_metrics`` reports it).

Cause of the earliest contact (heuristic, per obstacle j, on the steps before its first contact c): let
k* be the last step before c with h ≥ −H_TOL (h falls below zero for good after it).

* ``h_never_nonnegative``: no such step;
* ``lost_while_qp_failing`` / ``lost_while_qp_satisfied``: the constraint was imposed at k* and the QP
  status there was failing / satisfied (h lost although imposed);
* ``released_by_trigger``: not imposed at k*, but imposed within :data:`RELEASE_WINDOW` before it, or
  imposed earlier and never again before c (eq. 36 or the latch let go while h ≥ 0);
* ``armed_below_zero``: otherwise, imposed again only after k*, i.e. with h < 0, and never recovered;
* ``never_imposed``: not imposed at any step before c;
* ``contact_with_h_nonnegative``: h ≥ 0 at the last step before contact;
* ``nominal_controller``: a run without the CBF.

Units: metres, seconds; h dimensionless.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.control import STATUS_BRAKE, STATUS_RELAXED
from sims.mobile.metrics import compute_metrics
from sims.mobile.scenario import Scenario
from sims.mobile.simulate import SimResult
from sims.run_metrics import H_TOL
from sims.suite.scenes import Scene

STOP_SPEED = 0.05  # |v| below this counts as stopped [m/s]
RELEASE_WINDOW = 1.0  # a release this long before h is lost counts as its cause [s]
_FAILING = (STATUS_RELAXED, STATUS_BRAKE)


def contact_cause(r: SimResult, j: int) -> str | None:
    """Heuristic cause of obstacle j's first contact (module docstring), None without contact."""
    hits = np.flatnonzero(r.contact[:, j])
    if hits.size == 0:
        return None
    if not r.use_cbf:
        return "nominal_controller"
    c = min(int(hits[0]), len(r.status))  # contact at sample c: steps 0 … c−1 led there
    if c == 0:
        return "h_never_nonnegative"
    h, act = r.h[:c, j], r.active[:c, j]
    ok = np.flatnonzero(h >= -H_TOL)
    if ok.size == 0:
        return "h_never_nonnegative"
    k = int(ok[-1])
    if k == c - 1:
        return "contact_with_h_nonnegative"
    if act[k]:
        return "lost_while_qp_failing" if r.status[k] in _FAILING else "lost_while_qp_satisfied"
    before = np.flatnonzero(act[:k])
    if before.size and r.t[k] - r.t[int(before[-1])] <= RELEASE_WINDOW:
        return "released_by_trigger"
    if act[k:].any():
        return "armed_below_zero"
    return "released_by_trigger" if before.size else "never_imposed"


def conservatism(sc: Scenario, r: SimResult, nominal: np.ndarray) -> dict[str, float | None]:
    """Progress along the line at the end [m], as a fraction of the nominal run's at the same time, and
    the time spent with |v| < :data:`STOP_SPEED` [s]."""
    psi = np.radians(sc.task.heading_deg)
    d = np.array((np.cos(psi), np.sin(psi)))
    prog = float((r.state[-1, :2] - sc.task.origin) @ d)
    last = min(r.state.shape[0], nominal.shape[0]) - 1  # a variant may shorten the run
    prog_nom = float((nominal[last, :2] - sc.task.origin) @ d)
    return {"progress_m": prog, "progress_ratio": prog / prog_nom if prog_nom > 0 else None,
            "time_stopped_s": float(sc.dt * np.count_nonzero(np.abs(r.state[:, 3]) < STOP_SPEED))}


def run_record(scene: Scene, variant: str, sc: Scenario, r: SimResult, nominal: np.ndarray,
               avoid: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready record of one run of ``scene`` under ``variant``."""
    m = compute_metrics(sc, r, scenario_path=f"seed {scene.seed}")
    per = m["obstacles"]
    obstacles = []
    for j, e in enumerate(scene.encounters):
        p = per[e.name]
        obstacles.append({
            "name": e.name, "kind": e.kind, "motion": e.motion, "phi_deg": e.phi_deg, "t_meet": e.t_meet,
            "speed": e.speed, "omega": e.omega, "length": e.length, "width": e.width,
            "collided": p["contact_episodes"] > 0, "first_contact_time": p["first_contact_time"],
            "min_distance": p["min_distance"], "min_h": p["min_h"], "activations": p["activations"],
            "negative_activations": len(p["negative_activations"]), "cause": contact_cause(r, j),
        })
    contacts = [o for o in obstacles if o["first_contact_time"] is not None]
    first = min(contacts, key=lambda o: o["first_contact_time"]) if contacts else None
    statuses = m["statuses"]
    return {
        "seed": scene.seed, "variant": variant, "use_cbf": r.use_cbf, "n_obstacles": len(obstacles),
        "first_kind": scene.first_kind, **avoid,
        "collided": m["collided"], "collisions": m["collisions"],
        "first_contact_time": first["first_contact_time"] if first else None,
        "first_contact_obstacle": first["name"] if first else None,
        "cause": first["cause"] if first else None,
        "min_distance": min(o["min_distance"] for o in obstacles),
        "negative_activations": sum(o["negative_activations"] for o in obstacles),
        "statuses": statuses, "relaxed_steps": statuses.get(STATUS_RELAXED, 0),
        "brake_steps": statuses.get(STATUS_BRAKE, 0), "guard": m["guard"],
        "tracking_rms": m["tracking_rms"], **conservatism(sc, r, nominal),
        "cbf_condition": m["cbf_condition"], "max_cbf_violation": m["max_cbf_violation"],
        "wall_time_s": m["wall_time_s"], "obstacles": obstacles, "error": None,
    }
