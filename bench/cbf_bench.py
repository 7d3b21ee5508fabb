"""Per-call time of the 2D and 3D directional projection CBFs (``evaluate`` from Python).

Both run along a fixed approach trajectory (so the constraint is active and, in 3D, warm starts are used),
repeated ``rounds`` times; one ``perf_counter_ns`` pair around each ``evaluate``. Where the records carry
``timings`` their medians are reported with their share of the median call.

* 2D (:class:`runtime.barriers.cbf2d.DirectionalProjectionCbf2D`): the paper's 3 m × 2 m robot and blue
  obstacle of
  Simulation 1 at their scenario velocities, 10 ms steps. Its ``timings["c"]`` [s] is the one C call
  (the dp2d driver); the share outside it is the Python work around the generated code.
* 3D (:class:`runtime.barriers.cbf3d.DirectionalProjectionCbf3D`): the paper's grasped block and
  cube (section VI-B),
  2 ms steps, both rotating. Its ``timings`` [s] are ``c`` (input copies + C pipeline call), ``distance``
  (coal d_min, α0, α̇0) and ``total``; 1 − c/total is a lower bound of the Python share (``c`` includes
  copies).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from bench.stats import int_stats, summarize_ns, summarize_us


def bench_cbf2d(steps: int = 1000, rounds: int = 5) -> dict[str, Any]:
    """2D CBF per-call times: ``evaluate`` from Python and the one C call inside it (``dp2d``)."""
    from runtime.barriers.barrier import Alpha0Schedule
    from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
    from runtime.geometry.polygon2d import rectangle

    box = rectangle(3.0, 2.0)
    cbf = DirectionalProjectionCbf2D(box, box, Alpha0Schedule(tau=0.3, delta=0.05), 0.05, record_timings=True)
    dt, h = 0.01, math.radians(45.0)
    va = np.array([math.cos(h), math.sin(h)])
    vb = np.array([0.5, -0.2])
    pb0 = np.array([0.75, 5.65])
    total, c_call, active = [], [], 0
    pc = time.perf_counter_ns
    for _ in range(rounds):
        for k in range(steps):
            t = k * dt
            pa, pb = t * va, pb0 + t * vb
            t0 = pc()
            ev = cbf.evaluate(pa, h, va, pb, 0.0, vb, heading_rate_a=0.0, heading_rate_b=0.0)
            total.append(pc() - t0)
            c_call.append(1e6 * ev.timings.get("c", math.nan))
            active += bool(ev.active)
    s_total, s_c = summarize_ns(total), summarize_us(c_call)
    med = s_total["median_us"]
    return {
        "evaluate": s_total, "c_pipeline": s_c,
        "python_around_generated_share": 1.0 - s_c["median_us"] / med,
        "active_fraction": active / len(total), "steps": steps, "rounds": rounds,
    }


def _rot(w: np.ndarray, t: float) -> np.ndarray:
    from runtime.geometry.rotation import exp_so3

    return exp_so3(w * t)


def bench_cbf3d(steps: int = 300, rounds: int = 5) -> dict[str, Any]:
    """3D CBF per-call times (see the module docstring)."""
    from runtime import lse_offset
    from runtime.barriers.barrier import Alpha0Schedule
    from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
    from runtime.geometry.polytope import ConvexPolytope

    kappa = 20.0
    block, cube = ConvexPolytope.box(0.16, 0.08, 0.06), ConvexPolytope.box(0.12, 0.12, 0.12)
    # δ = ln(6)/κ (eq. 22): box projections are at most hexagons.
    cbf = DirectionalProjectionCbf3D(block, cube, kappa, Alpha0Schedule(tau=5.0, delta=lse_offset(6, kappa)),
                                     record_timings=True)
    dt = 0.002
    va, vb = np.array([0.1, 0.0, 0.0]), np.array([-0.3, 0.0, 0.0])
    wa, wb = np.array([0.0, 0.0, 0.5]), np.array([0.3, 0.2, 0.0])
    pb0 = np.array([0.45, 0.06, 0.04])
    states = [(k * dt * va, _rot(wa, k * dt), pb0 + k * dt * vb, _rot(wb, k * dt)) for k in range(steps)]
    total, c, gjk, rec_total, iters, active = [], [], [], [], [], 0
    pc = time.perf_counter_ns
    for _ in range(rounds):
        cbf.reset_warm_start()
        for pa, ra, pb, rb in states:
            t0 = pc()
            ev = cbf.evaluate(pa, ra, va, pb, rb, vb, wa, wb)
            total.append(pc() - t0)
            c.append(1e6 * ev.timings.get("c", math.nan))
            gjk.append(1e6 * ev.timings.get("distance", math.nan))
            rec_total.append(1e6 * ev.timings.get("total", math.nan))
            iters.append(cbf.last_iterations)
            active += bool(ev.active)
    s_total = summarize_ns(total)
    s_c, s_gjk, s_rec = summarize_us(c), summarize_us(gjk), summarize_us(rec_total)
    med = s_rec["median_us"]
    return {
        "evaluate": s_total, "timings": {"c_us": s_c, "gjk_us": s_gjk, "total_us": s_rec},
        "shares_of_median_record_total": {"c": s_c["median_us"] / med, "gjk": s_gjk["median_us"] / med,
                                          "rest": 1.0 - (s_c["median_us"] + s_gjk["median_us"]) / med},
        "python_around_generated_share_lower_bound": 1.0 - s_c["median_us"] / med,
        "iterations": int_stats(iters), "active_fraction": active / len(total), "steps": steps,
        "rounds": rounds,
    }
