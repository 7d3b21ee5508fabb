"""``python -m sims.franka.suite --seeds 0-119 --out DIR [--variants shipped nocbf paper]
[--noise 0.1 0.2 [--noise-for shipped]] [--subset paper=40] [--workers 2 | --scheduler ADDRESS]
[--duration S] [--resume] [--report-only]``.

Runs the Simulation 2 suite (:mod:`sims.franka.suite`) on Dask and writes into DIR: ``records.jsonl``
(one record per seed and variant, appended as seeds finish), ``summary.json`` and ``summary.md``
(:mod:`sims.franka.suite.summary`), ``meta.json`` (seeds, variants, wall time [s], workers) and the
scenes' scenario files under ``scenes/``. ``--resume`` keeps DIR's successful records and runs only what
is missing; ``--report-only`` rewrites the summary from DIR's records. ``--noise`` adds, for every CBF
variant chosen (or those of ``--noise-for``), the variant ``VARIANT@LEVEL`` whose barriers see that
velocity noise (issue 11 item 3, :mod:`sims.eval.noise`); ``--subset`` takes those names too.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path
from typing import Any


def parse_seeds(text: str) -> list[int]:
    """``"0-119"`` or ``"3,5,8"`` (or a mix: ``"0-9,20"``) → the seeds, in order."""
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    if not out or min(out) < 0:
        raise ValueError(f"seeds must be non-negative integers, got {text!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    from runtime.errors import InvalidParameterError
    from sims.eval.noise import LEVELS
    from sims.franka.suite.task import run_seed, variants, with_noise
    from sims.suite.runner import Progress, parse_subset, read_records, run_suite

    known = variants()
    p = argparse.ArgumentParser(prog="python -m sims.franka.suite", description=__doc__.split("\n\n")[1])
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--seeds", default="0-119", help="seeds, e.g. 0-119 or 1,4,9 (default 0-119)")
    p.add_argument("--variants", nargs="+", choices=sorted(known), default=["shipped", "nocbf"])
    p.add_argument("--noise", nargs="*", default=[], choices=[n for n in LEVELS if n != "0"],
                   help="velocity-noise levels: adds VARIANT@LEVEL for every CBF variant chosen")
    p.add_argument("--noise-for", nargs="+", default=None, metavar="VARIANT",
                   help="the variants --noise applies to (default: every CBF variant chosen)")
    p.add_argument("--subset", nargs="*", default=[], metavar="VARIANT=N",
                   help="run VARIANT on the first N seeds only")
    p.add_argument("--workers", type=int, default=2, help="Dask worker processes (0: in this process)")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument("--duration", type=float, default=None, help="override the scenes' duration [s]")
    p.add_argument("--resume", action="store_true", help="keep DIR's records, run only the missing ones")
    p.add_argument("--report-only", action="store_true", help="rewrite the summary from DIR/records.jsonl")
    args = p.parse_args(argv)

    path = args.out / "records.jsonl"
    if args.report_only:
        recs = read_records(path) if path.exists() else []
        if not recs:
            p.error(f"--report-only: {path} has no records")
        from sims.franka.suite.summary import write_summary

        meta_file = args.out / "meta.json"
        meta = json.loads(meta_file.read_text()) if meta_file.exists() else None
        names = (meta or {}).get("variants") or list(dict.fromkeys(r["variant"] for r in recs))
        for w in write_summary(recs, names, args.out, meta=meta):
            print(f"wrote {w}")
        return 0
    try:
        seeds = parse_seeds(args.seeds)
        subset = parse_subset(",".join(args.subset))
    except (ValueError, argparse.ArgumentTypeError) as e:
        p.error(str(e))
    if args.workers < 0:
        p.error(f"--workers must be >= 0, got {args.workers}")
    if args.duration is not None and not args.duration > 0:
        p.error(f"--duration must be > 0, got {args.duration}")
    args.out.mkdir(parents=True, exist_ok=True)
    kept = [r for r in read_records(path) if "error" not in r] if args.resume and path.exists() else []
    path.write_text("".join(json.dumps(r) + "\n" for r in kept))
    t0 = time.perf_counter()

    def sink(batch: list[dict[str, Any]]) -> None:
        with path.open("a") as fh:
            fh.writelines(json.dumps(r) + "\n" for r in batch)

    chosen = [known[v] for v in args.variants]
    noisy = ([v for v in chosen if v.use_cbf] if args.noise_for is None
             else [known.get(v) for v in args.noise_for])
    if any(v is None or v not in chosen for v in noisy):
        p.error(f"--noise-for takes variants chosen by --variants, got {args.noise_for}")
    try:
        chosen += [with_noise(v, n) for n in args.noise for v in noisy if v is not None]
    except InvalidParameterError as e:
        p.error(str(e))
    new = run_suite(seeds, chosen, workers=args.workers, subset=subset, scene_dir=args.out / "scenes",
                    progress=Progress(every=5), scheduler=args.scheduler, sink=sink,
                    skip={(r["seed"], r["variant"]) for r in kept},
                    task=functools.partial(run_seed, duration=args.duration))
    wall = time.perf_counter() - t0
    recs = kept + new
    meta_path = args.out / "meta.json"
    prev = json.loads(meta_path.read_text()) if args.resume and meta_path.exists() else {}
    # a resumed run adds to the earlier one: its variants, subsets and wall time are kept
    names = list(dict.fromkeys([*prev.get("variants", []), *(v.name for v in chosen)]))
    order = {v: i for i, v in enumerate(names)}
    path.write_text("".join(json.dumps(r) + "\n" for r in sorted(
        recs, key=lambda r: (r["seed"], order.get(r["variant"], len(order))))))
    meta = {"seeds": args.seeds, "variants": names, "duration": args.duration,
            "subset": {**prev.get("subset", {}), **subset}, "workers": args.workers,
            "wall_time_s": wall + prev.get("wall_time_s", 0.0)}
    meta_path.write_text(json.dumps(meta) + "\n")
    from sims.franka.suite.summary import write_summary

    for w in write_summary(recs, names, args.out, meta=meta):
        print(f"wrote {w}")
    print(f"{len(new)} new records, {wall:.0f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
