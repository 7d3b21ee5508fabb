"""``python -m bench.compare --before A.json [B.json ...] --after C.json [D.json ...] [--limit 1.10]
[--stat median|best]``:
the per-figure ratio of two sets of ``bench.json`` files (a release and the one before it, measured in one
session on one machine).

Every timing figure both sides have (leaves named ``median_us`` or ``p50``, the medians the bench reports)
is compared two ways: ``median(after) / median(before)`` over each side's runs (the verdict, ``--stat
median``, default) and ``best(after) / best(before)`` with best = the fastest run (``--stat best``). Run the
two releases alternately, several times each: the machine's speed drifts both ways during a session (one
lucky run of either side moves the best ratio by 30 % on the 2-core CI machines), so the median over
alternated runs is the robust figure and the best one is shown beside it. A figure is flagged when its
ratio exceeds ``--limit`` (issue 8: no figure worse by more than 10 %). The reference solvers (IPOPT,
Clarabel, SCS, the CasADi VM) are not part of the release and are listed apart: their ratios show the
session's noise.

Writes the Markdown table to stdout (or ``--out FILE``); exits 1 if a release figure is over the limit.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Leaf names that hold a median time [µs].
MEDIAN_KEYS = ("median_us", "p50")
#: Key fragments of figures that are not the release's code (reference solvers): the noise floor.
REFERENCE_PARTS = (".vm.", ".ipopt.", ".clarabel.", ".scs.", "clock_overhead")
DEFAULT_LIMIT = 1.10


@dataclass(frozen=True)
class Ratio:
    """One figure: best and median [µs] of each side's runs and the ratio of the bests (after / before)."""

    key: str
    before_best: float
    after_best: float
    before_median: float
    after_median: float
    runs: tuple[int, int]

    @property
    def best_ratio(self) -> float:
        return self.after_best / self.before_best

    @property
    def median_ratio(self) -> float:
        return self.after_median / self.before_median

    def ratio(self, stat: str = "median") -> float:
        """The verdict's ratio: ``"median"`` or ``"best"`` (module docstring)."""
        return self.median_ratio if stat == "median" else self.best_ratio

    @property
    def reference(self) -> bool:
        return any(p in self.key for p in REFERENCE_PARTS)


def flatten(data: Any, prefix: str = "") -> dict[str, float]:
    """Dotted key → number for every numeric leaf of a JSON document (lists indexed as ``[i]``)."""
    out: dict[str, float] = {}
    if isinstance(data, Mapping):
        for k, v in data.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.update(flatten(v, f"{prefix}[{i}]"))
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        out[prefix] = float(data)
    return out


def medians(run: Mapping[str, float]) -> dict[str, float]:
    """The median-time figures of one flattened run (positive values only)."""
    return {k: v for k, v in run.items() if k.rsplit(".", 1)[-1] in MEDIAN_KEYS and v > 0}


def compare(before: Sequence[Mapping[str, float]], after: Sequence[Mapping[str, float]]) -> list[Ratio]:
    """Ratios of every median figure present in at least one run of each side, in the before runs' order."""
    if not before or not after:
        raise ValueError("need at least one run on each side")
    b_runs, a_runs = [medians(r) for r in before], [medians(r) for r in after]
    keys: dict[str, None] = {}
    for r in b_runs:
        keys.update(dict.fromkeys(r))
    out = []
    for k in keys:
        bv = [r[k] for r in b_runs if k in r]
        av = [r[k] for r in a_runs if k in r]
        if av:
            out.append(Ratio(k, min(bv), min(av), statistics.median(bv), statistics.median(av),
                             (len(bv), len(av))))
    return out


def over_limit(ratios: Iterable[Ratio], limit: float = DEFAULT_LIMIT, stat: str = "median") -> list[Ratio]:
    """The release figures (not the reference solvers) whose ``stat`` ratio exceeds ``limit``."""
    return [r for r in ratios if not r.reference and r.ratio(stat) > limit]


def table(ratios: Iterable[Ratio], limit: float = DEFAULT_LIMIT, stat: str = "median") -> str:
    """Markdown: the verdict, the release's figures, then the reference solvers (noise floor)."""
    rows = list(ratios)
    head = ("| figure | runs (before / after) | before median [µs] | after median [µs] | median ratio | "
            "before best | after best | best ratio |\n|---|---|---|---|---|---|---|---|")
    parts = []
    for title, group in (("Release figures", [r for r in rows if not r.reference]),
                         ("Reference solvers (not part of the release: the session's noise)",
                          [r for r in rows if r.reference])):
        if not group:
            continue
        lines = [f"## {title}", "", head]
        for r in group:
            flag = " **over**" if r.ratio(stat) > limit and not r.reference else ""
            med, best = (flag, "") if stat == "median" else ("", flag)
            lines.append(f"| `{r.key}` | {r.runs[0]} / {r.runs[1]} | {r.before_median:.4g} | "
                         f"{r.after_median:.4g} | {r.median_ratio:.2f}{med} | {r.before_best:.4g} | "
                         f"{r.after_best:.4g} | {r.best_ratio:.2f}{best} |")
        parts.append("\n".join(lines))
    over = over_limit(rows, limit, stat)
    worst = max((r for r in rows if not r.reference), key=lambda r: r.ratio(stat), default=None)
    verdict = (f"**{len(over)} release figure(s) over {limit:.2f}× ({stat} ratio)**: "
               + ", ".join(f"`{r.key}`" for r in over) if over
               else f"No release figure over {limit:.2f}× ({stat} ratio)"
               + (f"; worst `{worst.key}` {worst.ratio(stat):.2f}×." if worst else "."))
    return "\n\n".join([verdict, *parts]) + "\n"


def _load(paths: Sequence[Path]) -> list[dict[str, float]]:
    runs = []
    for p in paths:
        text = p.read_text()
        docs = [json.loads(line) for line in text.splitlines() if line.strip()] if p.suffix == ".jsonl" \
            else [json.loads(text)]
        runs.extend(flatten(d) for d in docs)
    return runs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.compare", description=__doc__.split("\n\n")[0])
    p.add_argument("--before", type=Path, nargs="+", required=True,
                   help="bench.json files (or .jsonl, one run per line) of the earlier release")
    p.add_argument("--after", type=Path, nargs="+", required=True, help="the same for the new release")
    p.add_argument("--limit", type=float, default=DEFAULT_LIMIT, help="largest accepted best ratio")
    p.add_argument("--stat", choices=("median", "best"), default="median", help="the verdict's ratio")
    p.add_argument("--out", type=Path, default=None, help="write the table here instead of stdout")
    args = p.parse_args(argv)
    if not args.limit > 1.0:
        p.error(f"--limit must be > 1, got {args.limit}")
    try:
        before, after = _load(args.before), _load(args.after)
    except (OSError, ValueError) as e:
        p.error(f"cannot read the bench files: {e}")
    ratios = compare(before, after)
    if not ratios:
        p.error("the two sides share no median figure")
    text = table(ratios, args.limit, args.stat)
    if args.out:
        args.out.write_text(text)
    else:
        print(text, end="")
    return 1 if over_limit(ratios, args.limit, args.stat) else 0


if __name__ == "__main__":
    sys.exit(main())
