"""Per-step time of the full controller (DP-CBF evaluations + CBF-QP) in the mobile-robot scenario.

Runs :func:`sims.mobile.simulate.simulate` on the shipped scenario with the CBF, for ``duration`` seconds
of simulated time, and reports the scenario metrics' own per-step timing percentiles
(:func:`sims.mobile.metrics.compute_metrics`: controller only, plant and pymunk excluded) and the run's wall
time (everything: set-up, controller, plant, pymunk, logging).
"""

from __future__ import annotations

import time
from typing import Any

STEP_TARGET_US = 50.0
WALL_TARGET_S = 10.0
WALL_TARGET_DURATION_S = 60.0


def bench_controller(duration: float = WALL_TARGET_DURATION_S) -> dict[str, Any]:
    """Run the scenario once and return timing percentiles, wall time and the targets."""
    from sims.mobile.metrics import compute_metrics
    from sims.mobile.scenario import DEFAULT_SCENARIO, load_scenario
    from sims.mobile.simulate import simulate

    sc = load_scenario(DEFAULT_SCENARIO, duration=duration)
    t0 = time.perf_counter()
    res = simulate(sc, use_cbf=True)
    wall = time.perf_counter() - t0
    m = compute_metrics(sc, res, scenario_path=str(DEFAULT_SCENARIO))
    p50 = m["timing_us"]["total"].get("p50")
    return {
        "duration_s": duration, "steps": m["steps"], "wall_time_s": wall, "sim_wall_time_s": m["wall_time_s"],
        "timing_us": m["timing_us"], "collided": m["collided"], "qp_failures": m["qp_failures"],
        "statuses": m["statuses"],
        "targets": [
            {"name": "controller step, median", "value": p50, "limit": STEP_TARGET_US, "comparison": "<=",
             "unit": "us", "met": None if p50 is None else p50 <= STEP_TARGET_US},
            {"name": f"{WALL_TARGET_DURATION_S:g} s scenario, wall time", "value": wall,
             "limit": WALL_TARGET_S, "comparison": "<=", "unit": "s",
             "met": wall <= WALL_TARGET_S if duration == WALL_TARGET_DURATION_S else None},
        ],
    }
