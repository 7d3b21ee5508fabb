"""``python -m sims.mobile [--no-cbf] [--scenario FILE] [--out DIR] [--gif] [--duration S]``

Runs Simulation 1 (paper section VI-A) and writes into DIR (default ``out/mobile/cbf`` or
``out/mobile/nocbf``): ``fig3_scene.png`` (scene at t = 0 and three later instants), ``fig4_barrier.png``
(h and d_min per obstacle over time), with the CBF ``cbf_condition.png`` (realized versus predicted
ḣ + γh per obstacle at every imposed step; :mod:`sims.cbf_condition_plot`), ``metrics.json`` and, with
``--gif``, ``scene.gif``.
Exit status 0 on a completed run, whatever the outcome; the outcome is in ``metrics.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sims.config import ScenarioError
from sims.mobile.scenario import DEFAULT_SCENARIO, load_scenario


def main(argv: list[str] | None = None) -> int:
    desc = "Simulation 1 of the paper (section VI-A), pymunk as collision referee."
    p = argparse.ArgumentParser(prog="python -m sims.mobile", description=desc)
    p.add_argument("--no-cbf", action="store_true", help="apply the nominal controller only")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario JSON file")
    p.add_argument("--out", type=Path, default=None, help="output folder")
    p.add_argument("--gif", action="store_true", help="also write an animated GIF")
    p.add_argument("--duration", type=float, default=None, help="override the scenario duration [s]")
    args = p.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, duration=args.duration)
    except ScenarioError as e:
        p.error(f"--scenario {args.scenario}: {e}")  # exits with status 2

    # Imported here so that --help works without the compiled library or matplotlib.
    from sims.mobile.metrics import compute_metrics
    from sims.mobile.plots import animation_gif, figure_barrier, figure_scene
    from sims.mobile.progress import ProgressBar
    from sims.mobile.simulate import simulate

    use_cbf = not args.no_cbf
    out = args.out or Path("out/mobile") / ("cbf" if use_cbf else "nocbf")
    out.mkdir(parents=True, exist_ok=True)
    res = simulate(sc, use_cbf=use_cbf, progress=ProgressBar("simulating"))
    metrics = compute_metrics(sc, res, scenario_path=str(args.scenario))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    written = [out / "metrics.json", figure_scene(sc, res, out / "fig3_scene.png"),
               figure_barrier(sc, res, out / "fig4_barrier.png")]
    if use_cbf:
        from sims.cbf_condition_plot import figure_cbf_condition

        written.append(figure_cbf_condition(
            res.h, res.active, res.lf, res.lg, res.u, res.status, out / "cbf_condition.png", dt=sc.dt,
            gamma=sc.qp.gamma, labels=[o.name for o in sc.obstacles], title="Simulation 1"))
    if args.gif:
        written.append(animation_gif(sc, res, out / "scene.gif"))
    t = metrics["timing_us"]["total"]
    label = "CBF" if use_cbf else "no CBF"
    print(f"{label}: collided={metrics['collided']} collisions={metrics['collisions']} "
          f"min_distance={ {k: round(v, 3) for k, v in metrics['min_distance'].items()} } "
          f"min_h={ {k: (None if v is None else round(v, 4)) for k, v in metrics['min_h'].items()} } "
          f"qp_failures={metrics['qp_failures']} step p50={t.get('p50', 0):.1f} us "
          f"wall={metrics['wall_time_s']:.2f} s")
    for w in written:
        print(f"wrote {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
