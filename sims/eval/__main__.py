"""``python -m sims.eval [--quick] [--seeds N] [--first-seed S] [--methods a,b] [--noise 0,0.1]
[--noise-seeds K] [--duration T] [--workers W | --scheduler ADDR] [--out DIR] [--cache DIR]``

Runs the evaluation of issue 11 on the random scenes of Simulation 1 (methods: :mod:`sims.eval.methods`,
noise: :mod:`sims.eval.noise`) on Dask (a LocalCluster of ``--workers`` processes, all cores by default,
or an existing scheduler) and writes ``report.json``, ``report.md`` and the figures into DIR (default
``out/eval``; ``--quick``: ``out/eval-quick``, 4 seeds, fewer methods). Records are cached per (scene,
run, code hash) under ``DIR/cache`` (:mod:`sims.eval.cache`): a rerun computes only what changed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from sims.eval.methods import DEFAULT_METHODS, QUICK_METHODS
from sims.eval.noise import LEVELS

QUICK = {"seeds": 4, "methods": ",".join(QUICK_METHODS), "noise": "0,0.2,bias0.2"}


def _list(text: str) -> list[str]:
    return [x for x in text.split(",") if x]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sims.eval", description=__doc__.split("\n\n")[1])
    p.add_argument("--quick", action="store_true", help=f"the CI set: {QUICK}")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (default 500; quick 4)")
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--methods", default=None, help=f"comma-separated (default {','.join(DEFAULT_METHODS)})")
    p.add_argument("--noise", default=None, help=f"comma-separated levels of {list(LEVELS)} (default all)")
    p.add_argument("--noise-seeds", type=int, default=None,
                   help="run the noisy levels on the first K seeds only (default 100; quick: all)")
    p.add_argument("--duration", type=float, default=None, help="override the scenes' duration [s]")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="Dask worker processes (default: all cores); 0 = in-process")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default out/eval; quick: out/eval-quick)")
    p.add_argument("--cache", type=Path, default=None, help="cache folder (default OUT/cache)")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--franka-suite", type=Path, default=None,
                   help="a finished `python -m sims.franka.suite` folder to report as the franka suite")
    a = p.parse_args(argv)
    n_seeds = a.seeds if a.seeds is not None else (QUICK["seeds"] if a.quick else 500)
    methods = _list(a.methods or (QUICK["methods"] if a.quick else ",".join(DEFAULT_METHODS)))
    levels = _list(a.noise or (QUICK["noise"] if a.quick else ",".join(LEVELS)))
    noise_seeds = a.noise_seeds if a.noise_seeds is not None else (n_seeds if a.quick else 100)
    out = a.out or Path("out/eval-quick" if a.quick else "out/eval")
    if n_seeds < 1 or a.first_seed < 0 or a.workers < 0 or noise_seeds < 0:
        p.error("--seeds must be >= 1; --first-seed, --workers, --noise-seeds >= 0")
    if a.duration is not None and not a.duration > 0:
        p.error("--duration must be > 0")

    from runtime.errors import InvalidParameterError
    from sims.eval.cache import Cache, code_hash
    from sims.eval.methods import runs as make_runs
    from sims.eval.report import build_report, franka_suite, markdown
    from sims.eval.run import run_scene
    from sims.suite.runner import Progress, run_suite

    try:
        runs = make_runs(methods, levels, a.duration)
        franka = franka_suite(a.franka_suite) if a.franka_suite is not None else None
    except InvalidParameterError as e:
        p.error(str(e))
    seeds = list(range(a.first_seed, a.first_seed + n_seeds))
    subset = {r.name: noise_seeds for r in runs if r.noise != "0"}
    out.mkdir(parents=True, exist_ok=True)
    cache = Cache(a.cache or out / "cache")
    by_name = {r.name: r for r in runs}
    cached: list[dict[str, Any]] = []
    for i, s in enumerate(seeds):
        for r in runs:
            if r.name in subset and i >= subset[r.name]:
                continue
            rec = cache.get(s, r)
            if rec is not None:
                cached.append(rec)
    skip = {(r["seed"], r["variant"]) for r in cached}
    fresh: list[dict[str, Any]] = []

    def sink(batch: list[dict[str, Any]]) -> None:
        for rec in batch:
            cache.put(rec, by_name[rec["variant"]])
            fresh.append(rec)

    t0 = time.perf_counter()
    total = sum(1 for i in range(len(seeds)) for r in runs if not (r.name in subset and i >= subset[r.name]))
    print(f"{total} runs, {len(cached)} cached; code {code_hash()}", file=sys.stderr)
    if len(cached) < total:
        run_suite(seeds, runs, workers=a.workers, subset=subset, scene_dir=cache.folder,
                  progress=Progress(every=max(1, n_seeds // 20)), scheduler=a.scheduler, skip=skip,
                  sink=sink, task=run_scene)
    wall = time.perf_counter() - t0
    meta = {"code_hash": code_hash(), "seeds": [seeds[0], seeds[-1]], "methods": methods, "levels": levels,
            "noise_seeds": noise_seeds, "duration": a.duration, "workers": a.workers,
            "scheduler": a.scheduler, "computed": len(fresh), "cached": len(cached), "wall_time_s": wall}
    report = build_report(cached + fresh, methods, levels, seeds, meta, franka)
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    figs: list[str] = []
    if not a.no_figures:
        from sims.eval.figures import all_figures

        figs = all_figures(report, out)
    md = markdown(report, figs)
    (out / "report.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
