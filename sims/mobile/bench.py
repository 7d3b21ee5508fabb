"""Per-step controller time of Simulation 1: ``bench_controller()`` and ``python -m sims.mobile.bench``.

One closed-loop run of the paper's scenario (``paper.json``: the DP-CBF-QP alone, no gatekeeper) with the
CBF (:func:`sims.mobile.simulate.simulate`); the per-step
controller times (barrier evaluations, QP logic with OSQP, and their total; plant, pymunk and logging
excluded) are the ones ``metrics.json`` reports (:func:`sims.mobile.metrics.compute_metrics`), the wall time
covers the whole run (set-up, controller, plant, pymunk, logging).

``python -m sims.mobile.bench [--duration S] [--scenario FILE] [--json]`` prints one line (or the JSON).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from sims.mobile.scenario import PAPER_SCENARIO

DEFAULT_DURATION_S = 60.0


def bench_controller(
    duration: float = DEFAULT_DURATION_S, scenario: Path | str = PAPER_SCENARIO
) -> dict[str, Any]:
    """Run the scenario once for ``duration`` seconds of simulated time and return its timing.

    Returns
    -------
    dict
        ``duration_s``, ``steps``, ``wall_time_s`` (whole run [s]), ``timing_us`` (percentiles p50/p90/p99,
        max and mean per step [µs] of ``barrier``, ``qp`` and ``total``), and the outcome (``collided``,
        ``qp_failures``, ``statuses``, ``min_distance`` [m], ``min_h``) so that a fast but wrong run shows.
    """
    from sims.mobile.metrics import compute_metrics
    from sims.mobile.scenario import load_scenario
    from sims.mobile.simulate import simulate

    sc = load_scenario(scenario, duration=duration)
    t0 = time.perf_counter()
    res = simulate(sc, use_cbf=True)
    wall = time.perf_counter() - t0
    m = compute_metrics(sc, res, scenario_path=str(scenario))
    keys = ("steps", "timing_us", "collided", "qp_failures", "statuses", "guard", "min_distance", "min_h")
    return {"duration_s": duration, "wall_time_s": wall, **{k: m[k] for k in keys}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sims.mobile.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=DEFAULT_DURATION_S, help="simulated time [s]")
    p.add_argument("--scenario", type=Path, default=PAPER_SCENARIO, help="scenario JSON file")
    p.add_argument("--json", action="store_true", help="print the whole result as JSON")
    args = p.parse_args(argv)
    r = bench_controller(args.duration, args.scenario)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    t = r["timing_us"]
    print(f"{r['steps']} steps, wall {r['wall_time_s']:.2f} s; per step [us] "
          + "  ".join(f"{k} p50={t[k]['p50']:.1f} p90={t[k]['p90']:.1f}" for k in ("barrier", "qp", "total")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
