"""``python -m sims.suite [--seeds N] [--first-seed S] [--variants paper,latched,latched_gk,nocbf]
[--variant NAME=JSON] [--subset nocbf=200]
[--workers W] [--scheduler ADDR] [--out DIR] [--write-scenes] [--resume | --summary-only]``

Runs the random-scene suite of Simulation 1 (:mod:`sims.suite.runner`) and writes into DIR (default
``out/suite``): ``records.jsonl`` (one record per seed and variant, :mod:`sims.suite.record`, appended as
the runs finish), ``summary.json`` and ``summary.md`` (:mod:`sims.suite.summary`, of the requested seeds
and variants) and, with ``--write-scenes``, each scene's scenario file under ``scenes/`` (runnable with
``python -m sims.mobile --scenario FILE``). ``--resume`` keeps the records already in ``records.jsonl``
(errors excepted) and runs only the missing ones; ``--summary-only`` runs nothing and summarises the file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any


def _variant(text: str) -> tuple[str, dict[str, Any]]:
    name, _, body = text.partition("=")
    try:
        overrides = json.loads(body)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"--variant {name}: not JSON ({e})") from None
    if not name or not isinstance(overrides, dict):
        raise argparse.ArgumentTypeError(f"--variant: expected NAME={{...}}, got {text!r}")
    return name, overrides


def main(argv: list[str] | None = None) -> int:
    from sims.suite.runner import parse_subset, read_records

    p = argparse.ArgumentParser(prog="python -m sims.suite", description=__doc__.split("\n\n")[1])
    p.add_argument("--seeds", type=int, default=1000, help="number of seeds")
    p.add_argument("--first-seed", type=int, default=0, help="first seed")
    p.add_argument("--variants", default="paper,latched,latched_gk,nocbf",
                   help="comma-separated variant names")
    p.add_argument("--subset", type=parse_subset, default={"nocbf": 200},
                   help="NAME=COUNT,...: run a variant on the first COUNT seeds only (default nocbf=200)")
    p.add_argument("--variant", type=_variant, action="append", default=[], metavar="NAME=JSON",
                   help="define a variant by the scenario keys it overrides, e.g. "
                        "'gk_fast={\"backup\": {\"horizon\": 5}}'; repeatable, then name it in --variants")
    p.add_argument("--workers", type=int, default=2, help="Dask worker processes; 0 = in-process")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument("--out", type=Path, default=Path("out/suite"), help="output folder")
    p.add_argument("--write-scenes", action="store_true", help="also write each scene's scenario file")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="keep the records in records.jsonl, run the rest")
    mode.add_argument("--summary-only", action="store_true", help="summarise records.jsonl, run nothing")
    args = p.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0 or args.workers < 0:
        p.error("--seeds must be >= 1, --first-seed and --workers >= 0")

    from sims.suite.runner import Progress, Variant, run_suite, shipped_variants
    from sims.suite.summary import markdown, summarize

    known = shipped_variants()
    known.update({name: Variant(name, overrides) for name, overrides in args.variant})
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in known]
    if unknown or not names:
        p.error(f"--variants: unknown {unknown}, known {sorted(known)}")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "records.jsonl"
    old = read_records(path) if (args.resume or args.summary_only) and path.exists() else []
    done = {(r["seed"], r["variant"]) for r in old if r.get("error") is None}
    t0 = time.perf_counter()
    if not args.summary_only:
        with path.open("a" if args.resume else "w") as f:
            def sink(batch: list[dict[str, Any]]) -> None:
                f.writelines(json.dumps(r) + "\n" for r in batch)
                f.flush()

            run_suite(seeds, [known[v] for v in names], workers=args.workers, subset=args.subset,
                      scene_dir=args.out / "scenes" if args.write_scenes else None, progress=Progress(),
                      scheduler=args.scheduler, skip=done, sink=sink)
    wall = time.perf_counter() - t0
    wanted = set(seeds)
    recs = [r for r in read_records(path) if r["seed"] in wanted and r["variant"] in names]
    summary = summarize(recs, names)
    meta = {"seeds": [seeds[0], seeds[-1]], "variants": names, "subset": args.subset,
            "workers": args.workers, "wall_time_s": wall}
    (args.out / "summary.json").write_text(json.dumps({"run": meta, "variants": summary}, indent=1) + "\n")
    md = markdown(summary) + f"\nSeeds {seeds[0]}–{seeds[-1]}, subset {args.subset}, {args.workers} " \
                             f"workers, wall time {wall:.0f} s.\n"
    (args.out / "summary.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
