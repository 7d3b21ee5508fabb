"""Metrics of one Simulation 1 run, written to ``metrics.json``.

Definitions (units in the key names or below):

* ``collided`` / ``collisions``: from pymunk only (the referee): any contact episode / number of episodes
  (``begin`` callbacks), also per obstacle with the first contact time [s] and the number of steps in contact.
* ``min_h``: per obstacle, min of h = α − α0 (eq. 36) over the steps where its constraint is active (the
  trigger of eq. 36); ``null`` if never active. Not redefined: activations that begin with h < 0 are listed
  under ``negative_activations`` with the time until h ≥ 0 again.
* ``min_distance``: per obstacle, min exact polygon distance d_min [m] over all samples.
* ``tracking_rms``: RMS of the cross-track error from the reference line over all samples [m].
* ``qp_failures``: steps where the hard CBF-QP did not deliver (``relaxed`` or ``brake`` status);
  ``max_cbf_violation``: largest (−Γ(h) − L_f h − L_g h u)⁺ of an active row at the applied input [1/s].
* ``cbf_condition``: realized (h_{k+1} − h_k)/dt + γ h_k beside the QP's L_f h + L_g h u + γ h over the
  imposed steps of all obstacles (:mod:`sims.cbf_condition`: counts of imposed steps, violations and model
  shortfalls, minima [1/s]).
* ``guard``: steps per gatekeeper status (:mod:`sims.mobile.gatekeeper`: ``qp`` the QP's input was
  certified, ``backup`` / ``plan`` a backup input was applied instead, ``uncertified`` no certified plan;
  ``off`` without the gatekeeper). ``timing_us`` includes the gatekeeper.
* ``timing_us``: percentiles of the per-step controller time [µs]: barrier evaluations, QP logic (OSQP
  included), and their total; plant, pymunk and logging excluded.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.control import STATUS_BRAKE, STATUS_RELAXED
from sims.cbf_condition import cbf_condition
from sims.mobile.scenario import Scenario
from sims.mobile.simulate import SimResult
from sims.run_metrics import H_TOL, activations, percentiles_us


def compute_metrics(sc: Scenario, r: SimResult, scenario_path: str = "") -> dict[str, Any]:
    """All metrics of a run (module docstring) as a JSON-ready dict."""
    names = [o.name for o in sc.obstacles]
    n = len(r.status)
    tt = r.t[:n]
    e = np.array([sc.task.tracker.cross_track_error(s) for s in r.state])
    per: dict[str, Any] = {}
    for j, name in enumerate(names):
        act = r.active[:, j]
        neg = act & (r.h[:, j] < -H_TOL)
        per[name] = {
            "min_h": float(r.h[act, j].min()) if act.any() else None,
            "min_distance": float(r.d_min[:, j].min()),
            "t_min_distance": float(r.t[int(r.d_min[:, j].argmin())]),
            "active_steps": int(act.sum()),
            "activations": int(np.count_nonzero(act & ~np.r_[False, act[:-1]])),
            "negative_h_active_steps": int(neg.sum()),
            "negative_activations": activations(tt, r.h[:, j], act),
            "contact_episodes": int(r.contact_episodes[j]),
            "contact_steps": int(r.contact[:, j].sum()),
            "first_contact_time": (float(r.t[int(np.argmax(r.contact[:, j]))])
                                   if r.contact[:, j].any() else None),
        }
    statuses = {s: r.status.count(s) for s in sorted(set(r.status))}
    fails = statuses.get(STATUS_RELAXED, 0) + statuses.get(STATUS_BRAKE, 0)
    return {
        "scenario": scenario_path,
        "use_cbf": r.use_cbf,
        "dt": sc.dt,
        "duration": sc.duration,
        "steps": n,
        "collided": bool(sum(r.contact_episodes) > 0),
        "collisions": int(sum(r.contact_episodes)),
        "min_h": {k: v["min_h"] for k, v in per.items()},
        "min_distance": {k: v["min_distance"] for k, v in per.items()},
        "tracking_rms": float(np.sqrt(np.mean(e * e))),
        "max_cross_track_error": float(np.abs(e).max()),
        "final_cross_track_error": float(e[-1]),
        "qp_failures": int(fails),
        "max_cbf_violation": float(r.violation.max(initial=0.0)),  # of eq. 41 at the applied u [1/s]
        "cbf_condition": cbf_condition(r.h, r.active, r.lf, r.lg, r.u, r.status, dt=sc.dt,
                                       gamma=sc.qp.gamma, use_cbf=r.use_cbf),
        "statuses": statuses,
        "guard": {g: r.guard.count(g) for g in sorted(set(r.guard))},
        "osqp_iterations": {"total": int(r.iterations.sum()), "max": int(r.iterations.max(initial=0))},
        "timing_us": {"barrier": percentiles_us(r.barrier_time), "qp": percentiles_us(r.qp_time),
                      "total": percentiles_us(r.total_time)},
        "wall_time_s": r.wall_time,
        "obstacles": per,
    }
