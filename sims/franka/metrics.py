"""Metrics of one Simulation 2 run, written to ``metrics.json``.

Definitions (units in the key names or below):

Per-obstacle values are keyed by the obstacle's name (``cube``), as in Simulation 1 (``sims.summary``);
per-pair values by ``body/obstacle``.

* ``collided``: ANY body touches an obstacle (the body referee below: some body's distance ≤ 0 at some
  sample); ``collided_block`` is the block's own judgement (coal signed distance block–first obstacle from
  Pinocchio's forward kinematics); ``collisions`` counts the block's contact episodes, ``contact_steps``,
  ``first_contact_time`` [s] and ``max_penetration`` [m] detail them; ``min_distance``: min of the block's
  distance [m].
* ``bodies``: the body referee (:mod:`sims.franka.referee`: coal signed distance from every URDF collision
  body, hand and fingers included, and from the block to the cube, at every sample), per body:
  ``min_distance`` [m] and its time ``t_min_distance`` [s], ``contact_steps`` (samples with distance ≤ 0),
  ``first_contact_time`` / ``last_contact_time`` [s] (None without contact), ``max_penetration`` [m].
  ``bodies_in_contact`` lists the bodies with contact; ``collided_any_body`` is true if that list is not
  empty; ``min_distance_any_body`` [m] and ``closest_body`` name the closest approach of any body.
* ``min_h``: per obstacle, min of h = α* − α0 (eq. 36) over every pair's imposed steps (``null`` if
  never); ``pairs``: per pair, ``min_h`` (imposed steps), ``active_steps``, ``latched_steps``,
  ``activations`` and ``h_at_activation_min`` (the lowest h at which one of its activations started).
  Activations that begin with h < 0 are listed in ``negative_activations`` (with the pair) with the time
  until h ≥ 0 again; ``min_h_after_recovery`` is the min over imposed steps excluding those recoveries
  (from activation until h first reaches −H_TOL) — it can read ≥ 0 where an activation never recovered,
  so ``negative_h_active_steps`` counts every imposed step with h < −H_TOL.
* ``cbf_condition``: realized (h_{k+1} − h_k)/dt + γ h_k beside the QP's L_f h + L_g h F* + γ h over the
  imposed steps (:mod:`sims.cbf_condition`); h is the barrier itself, without the ``h_margin`` tightening
  ε the QP row uses, so the QP's own guarantee reads predicted ≥ γ ε.
* ``tracking_rms``: RMS distance of the block centre from the arc reference x_d(t) over all samples [m]
  (``max_tracking_error``, ``final_tracking_error`` likewise).
* ``qp_failures``: steps where the hard CBF-QP did not deliver (``relaxed`` or ``brake`` status).
* ``timing_us``: percentiles of the per-step controller time [µs]: ``barrier`` (DP-CBF evaluation, incl.
  the analytic gradient also where only the latch of ``runtime.barriers.trigger`` imposes the constraint),
  ``qp`` (QP logic incl. OSQP), ``model`` (generated Franka terms), ``total`` (whole controller step);
  plant, referees and logging excluded; ``referee_time_s``: the body referee's time over the run [s].
* ``max_torque_ratio``: max over steps of the commanded |τ*_i| / effort limit_i (URDF); ``saturated_steps``:
  steps where the plant clipped τ* to the limits (there the CBF row did not hold exactly).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.control import STATUS_BRAKE, STATUS_RELAXED
from sims.cbf_condition import cbf_condition
from sims.franka.referee import BodyDistances
from sims.franka.scenario import Scenario
from sims.franka.simulate import SimResult
from sims.run_metrics import H_TOL, activations, percentiles_us


def recovery_mask(h: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Active steps from an activation with h < −H_TOL until h first reaches −H_TOL."""
    mask = np.zeros_like(active)
    starts = np.flatnonzero(active & ~np.r_[False, active[:-1]])
    for s in starts:
        k = s
        while k < active.size and active[k] and h[k] < -H_TOL:
            mask[k] = True
            k += 1
    return mask


def body_metrics(t: np.ndarray, bodies: BodyDistances) -> dict[str, Any]:
    """Per-body minimum distance and contact of the body referee (module docstring), JSON-ready."""
    per: dict[str, Any] = {}
    for name in bodies.bodies:
        d = bodies.of(name)
        hit = np.flatnonzero(d <= 0.0)
        per[name] = {
            "min_distance": float(d.min()), "t_min_distance": float(t[int(d.argmin())]),
            "contact_steps": int(hit.size),
            "first_contact_time": float(t[hit[0]]) if hit.size else None,
            "last_contact_time": float(t[hit[-1]]) if hit.size else None,
            "max_penetration": float(max(0.0, -d.min())),
        }
    closest = min(per, key=lambda b: per[b]["min_distance"])
    touching = [b for b in bodies.bodies if per[b]["contact_steps"] > 0]
    return {"bodies": per, "bodies_in_contact": touching, "collided_any_body": bool(touching),
            "min_distance_any_body": per[closest]["min_distance"], "closest_body": closest}


def pair_metrics(r: SimResult) -> dict[str, Any]:
    """Per pair: min h while imposed, imposed / latched steps, activations, lowest h at an activation."""
    out: dict[str, Any] = {}
    for p, name in enumerate(r.pairs):
        act, h = r.active[:, p], r.h[:, p]
        starts = act & ~np.r_[False, act[:-1]]
        out[name] = {"min_h": float(h[act].min()) if act.any() else None, "active_steps": int(act.sum()),
                     "latched_steps": int(r.latched[:, p].sum()), "activations": int(starts.sum()),
                     "h_at_activation_min": float(h[starts].min()) if starts.any() else None}
    return out


def compute_metrics(sc: Scenario, r: SimResult, scenario_path: str = "") -> dict[str, Any]:
    """All metrics of a run (module docstring) as a JSON-ready dict."""
    n = len(r.status)
    err = np.linalg.norm(r.block_pos - r.x_ref, axis=1)
    contact = r.distance <= 0.0
    act = r.active
    rec = np.column_stack([recovery_mask(r.h[:, p], act[:, p]) for p in range(act.shape[1])])
    negative = [{"pair": name, **a} for p, name in enumerate(r.pairs)
                for a in activations(r.t[:n], r.h[:, p], act[:, p])]
    names = [o.name for o in sc.obstacle_list]
    min_h = {o: [float(r.h[act[:, p], p].min()) for p, pn in enumerate(r.pairs)
                 if pn.endswith(f"/{o}") and act[:, p].any()] for o in names}
    statuses = {s: r.status.count(s) for s in sorted(set(r.status))}
    fails = statuses.get(STATUS_RELAXED, 0) + statuses.get(STATUS_BRAKE, 0)
    ratio = np.abs(r.tau) / r.effort_limit
    body = body_metrics(r.t, r.bodies)
    return {
        "scenario": scenario_path,
        "use_cbf": r.use_cbf,
        "dt": sc.dt,
        "duration": sc.duration,
        "steps": n,
        "collided": body["collided_any_body"],
        "collided_block": bool(contact.any()),
        "collided_any_body": body["collided_any_body"],
        "collisions": int(np.count_nonzero(contact & ~np.r_[False, contact[:-1]])),
        "contact_steps": int(contact.sum()),
        "first_contact_time": float(r.t[int(np.argmax(contact))]) if contact.any() else None,
        "max_penetration": float(max(0.0, -r.distance.min())),
        "min_distance": {names[0]: float(r.distance.min())},
        "t_min_distance": float(r.t[int(r.distance.argmin())]),
        "bodies_in_contact": body["bodies_in_contact"],
        "min_distance_any_body": body["min_distance_any_body"],
        "closest_body": body["closest_body"],
        "bodies": body["bodies"],
        "min_h": {o: (min(v) if v else None) for o, v in min_h.items()},
        "min_h_after_recovery": float(r.h[act & ~rec].min()) if (act & ~rec).any() else None,
        "pairs": pair_metrics(r),
        "active_steps": int(act.any(axis=1).sum()),
        "latched_steps": int(r.latched.any(axis=1).sum()),
        "activations": int(np.count_nonzero(act & ~np.vstack([np.zeros((1, act.shape[1]), bool), act[:-1]]))),
        "negative_h_active_steps": int((act & (r.h < -H_TOL)).sum()),
        "negative_activations": negative,
        "fading_steps": int(r.fading.sum()),
        "tracking_rms": float(np.sqrt(np.mean(err * err))),
        "max_tracking_error": float(err.max()),
        "final_tracking_error": float(err[-1]),
        "qp_failures": int(fails),
        "statuses": statuses,
        "guard": {g: r.guard.count(g) for g in sorted(set(r.guard))},
        "max_violation": float(r.violation.max(initial=0.0)),
        # r.wrench is the QP's F*; where the backup braked instead, it was not applied
        "cbf_condition": cbf_condition(r.h, r.active, r.lf, r.lg, r.wrench, r.status, dt=sc.dt,
                                       gamma=sc.qp.gamma, use_cbf=r.use_cbf,
                                       overridden=r.overridden),
        "osqp_iterations": {"total": int(r.iterations.sum()), "max": int(r.iterations.max(initial=0))},
        "max_torque_ratio": float(ratio.max()),
        "saturated_steps": int(r.saturated.sum()),
        "max_wrench_correction": float(np.abs(r.wrench - r.wrench_ref).max()),
        "timing_us": {"barrier": percentiles_us(r.barrier_time), "qp": percentiles_us(r.qp_time),
                      "model": percentiles_us(r.model_time), "total": percentiles_us(r.total_time)},
        "referee_time_s": r.referee_time,
        "wall_time_s": r.wall_time,
    }


def run_record(sc: Scenario, m: dict[str, Any]) -> dict[str, Any]:
    """The flat record of one run (sweeps and the random suite) from its metrics ``m``.

    Keys: ``delta`` (the α0 offset used), ``h_margin``, ``hull_tol`` and ``duration`` [s] (as run),
    ``use_cbf``, ``collided`` (any body, the body referee), ``collided_block``, ``bodies_in_contact``,
    ``closest_body`` and ``min_distance`` [m] (of any body), ``min_distance_block`` [m],
    ``body_min_distance`` (per body [m]), ``min_h_imposed`` (null if never imposed),
    ``negative_activations`` (activations starting with h < 0), ``negative_h_active_steps`` (imposed
    pair-steps with h < 0), ``cbf_imposed_steps``, ``cbf_violations`` and ``cbf_min_realized`` [1/s]
    (realized ḣ + γh, :mod:`sims.cbf_condition`), ``relaxed_steps`` (hard QP infeasible), ``qp_failures``,
    ``saturated_steps``, ``final_tracking_error`` and ``tracking_rms`` [m], ``step_p50_us`` and
    ``step_p99_us`` (controller step [µs], the backup included), ``wall_time_s``, ``guard`` (steps per backup
    status of :mod:`sims.franka.gatekeeper`; ``{"off": n}`` without it).
    """
    cond = m["cbf_condition"]
    min_h = [v for v in m["min_h"].values() if v is not None]
    return {
        "delta": sc.alpha0.delta, "h_margin": sc.cbf.h_margin, "hull_tol": sc.cbf.hull_tol,
        "duration": sc.duration, "use_cbf": m["use_cbf"],
        "collided": m["collided"], "collided_block": m["collided_block"],
        "bodies_in_contact": m["bodies_in_contact"], "closest_body": m["closest_body"],
        "min_distance": m["min_distance_any_body"],
        "min_distance_block": m["bodies"]["block"]["min_distance"],
        "body_min_distance": {b: v["min_distance"] for b, v in m["bodies"].items()},
        "min_h_imposed": min(min_h) if min_h else None,
        "negative_activations": len(m["negative_activations"]),
        "negative_h_active_steps": m["negative_h_active_steps"],
        "cbf_imposed_steps": cond["imposed_steps"], "cbf_violations": cond["violations"],
        "cbf_min_realized": cond["min_realized"],
        "relaxed_steps": m["statuses"].get("relaxed", 0), "qp_failures": m["qp_failures"],
        "saturated_steps": m["saturated_steps"],
        "final_tracking_error": m["final_tracking_error"], "tracking_rms": m["tracking_rms"],
        "step_p50_us": m["timing_us"]["total"].get("p50"), "step_p99_us": m["timing_us"]["total"].get("p99"),
        "wall_time_s": m["wall_time_s"], "guard": m["guard"],
    }
