"""Per-step time of the full controller (DP-CBF evaluations + CBF-QP) in the mobile-robot scenario.

Runs :func:`sims.mobile.simulate.simulate` on the paper's scenario (``paper.json``) with the CBF, for
``duration`` seconds of simulated time, and reports the scenario metrics' own per-step timing percentiles
(:func:`sims.mobile.metrics.compute_metrics`: controller only, plant and pymunk excluded) and the run's wall
time (everything: set-up, controller, plant, pymunk, logging).
"""

from __future__ import annotations

from typing import Any

STEP_TARGET_US = 50.0
WALL_TARGET_S = 10.0
WALL_TARGET_DURATION_S = 60.0


def bench_controller(duration: float = WALL_TARGET_DURATION_S) -> dict[str, Any]:
    """Run the paper's scenario once (:func:`sims.mobile.bench.bench_controller`) and add the targets; the
    shipped settings (latch + certified backup, ``sims/mobile/scenario.json``) run too, under ``shipped``
    (same scene and duration: the gatekeeper's cost beside the CBF-QP's)."""
    from sims.mobile.bench import bench_controller as run
    from sims.mobile.scenario import DEFAULT_SCENARIO

    res = run(duration=duration)
    shipped = run(duration=duration, scenario=DEFAULT_SCENARIO)
    p50 = res["timing_us"]["total"].get("p50")
    wall = res["wall_time_s"]
    return {
        **res,
        "shipped": {k: shipped[k] for k in ("timing_us", "wall_time_s", "collided", "guard")},
        "targets": [
            {"name": "controller step, median", "value": p50, "limit": STEP_TARGET_US, "comparison": "<=",
             "unit": "us", "met": None if p50 is None else p50 <= STEP_TARGET_US},
            {"name": f"{WALL_TARGET_DURATION_S:g} s scenario, wall time", "value": wall,
             "limit": WALL_TARGET_S, "comparison": "<=", "unit": "s",
             "met": wall <= WALL_TARGET_S if duration == WALL_TARGET_DURATION_S else None},
        ],
    }
