"""``python -m sims.franka [--no-cbf] [--scenario FILE] [--out DIR] [--duration S] [--gif]``

Runs Simulation 2 (paper section VI-B) and writes into DIR (default ``out/franka/cbf`` or
``out/franka/nocbf``): ``fig5_scene.png`` (arm, block and cube at t = 0 and 1.2 s, top view of the block
path and of the reference arc), ``fig6_barrier.png`` (h and d_min over time), ``bodies_distance.png``
(every body's signed distance over time, body referee), with the CBF ``cbf_condition.png`` (realized
versus predicted ḣ + γh at every imposed step; :mod:`sims.cbf_condition_plot`), ``metrics.json`` and, with
``--gif``, ``arm.gif`` (3D animation of the arm, the block and the obstacles; :mod:`sims.franka.animation`).
The summary line gives the body referee's verdict (``collided``: every URDF collision body, hand and
fingers included, and the block) and the block's alone (``collided_block``).
Exit status 0 on a completed run, whatever the outcome; the outcome is in ``metrics.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from sims.config import ScenarioError
from sims.franka.scenario import DEFAULT_SCENARIO, load_scenario


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sims.franka", description=__doc__.split("\n\n")[0])
    p.add_argument("--no-cbf", action="store_true", help="apply the nominal controller only")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario JSON file")
    p.add_argument("--out", type=Path, default=None, help="output folder")
    p.add_argument("--duration", type=float, default=None, help="override the scenario duration [s]")
    p.add_argument("--gif", action="store_true", help="also write a 3D animation of the arm (arm.gif)")
    args = p.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, duration=args.duration)
    except ScenarioError as e:
        p.error(f"--scenario {args.scenario}: {e}")  # exits with status 2

    # Imported here so that --help works without the compiled library or matplotlib.
    from sims.franka.metrics import compute_metrics
    from sims.franka.plots import figure_barrier, figure_bodies, figure_scene
    from sims.franka.simulate import simulate

    use_cbf = not args.no_cbf
    out = args.out or Path("out/franka") / ("cbf" if use_cbf else "nocbf")
    out.mkdir(parents=True, exist_ok=True)
    res = simulate(sc, use_cbf=use_cbf)
    metrics = compute_metrics(sc, res, scenario_path=str(args.scenario))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    written = [out / "metrics.json", figure_scene(sc, res, out / "fig5_scene.png"),
               figure_barrier(sc, res, out / "fig6_barrier.png"),
               figure_bodies(res, out / "bodies_distance.png")]
    if use_cbf:
        from sims.cbf_condition_plot import figure_cbf_condition

        written.append(figure_cbf_condition(
            res.h, res.active, res.lf, res.lg, res.wrench, res.status, out / "cbf_condition.png", dt=sc.dt,
            gamma=sc.qp.gamma, labels=list(res.pairs), title="Simulation 2",
            overridden=res.overridden))
    if args.gif:
        from sims.franka.animation import animation_gif

        t0, c0 = time.perf_counter(), time.process_time()
        written.append(animation_gif(sc, res, out / "arm.gif"))
        print(f"animation rendered in {time.perf_counter() - t0:.1f} s wall, "
              f"{time.process_time() - c0:.1f} s CPU")
    t = metrics["timing_us"]["total"]
    min_h = metrics["min_h"]["cube"]
    touching = ",".join(metrics["bodies_in_contact"]) or "none"
    print(f"{'CBF' if use_cbf else 'no CBF'}: collided={metrics['collided']} "
          f"(any body; in contact: {touching}) "
          f"collided_block={metrics['collided_block']} "
          f"min_distance={metrics['min_distance']['cube']:.4f} m (block) "
          f"{metrics['min_distance_any_body']:.4f} m ({metrics['closest_body']}) "
          f"min_h={'n/a' if min_h is None else f'{min_h:.4f}'} tracking_rms={metrics['tracking_rms']:.4f} m "
          f"qp_failures={metrics['qp_failures']} step p50={t.get('p50', 0):.0f} us "
          f"wall={metrics['wall_time_s']:.2f} s")
    for w in written:
        print(f"wrote {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
