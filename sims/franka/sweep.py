"""``python -m sims.franka.sweep --out DIR [--workers 2] [--grid split|full] [--duration S]
[--resume]``: the paper's parameters of Simulation 2 swept (issue 9 item 5). ``--report-only`` rewrites the
report of DIR; ``--resume`` keeps DIR's successful records (also those outside a restricted grid) and runs
only the missing points.

Each grid point is one run of the shipped scene (``sims/franka/scenario.json``) with an override merged
into its data (:func:`sims.config.merge`, as a scenario file's keys override its ``extends`` base):

* ``cbf.padding`` with ``cbf.delta`` = null, i.e. δ = the padding's own containment offset
  (:func:`runtime.solver.min_scaling.lse_offset`): ln(6)/κ for the paper's uniform LogSumExp (eq. 22), 0 for
  the edge-length-weighted one — no margin on α0;
* ``trigger.mode``: eq. 36 (``"centroid"``) or the latch (``"latched"``);
* ``cbf.kappa`` κ (eq. 23), ``qp.gamma`` γ (eq. 41) [1/s], ``cbf.tau`` τ (eq. 37) [1/m].

Every other setting stays at the shipped value (``cbf.h_margin`` 0.05, ``cbf.hull_tol`` 5e-3, every body
guarded, 1 kHz, 4 s, the QP's weights, box and slack costs), so the sweep isolates the paper's parameters.

Grids: ``full`` is padding × trigger × κ ∈ {50, 100, 300, 1000, 3000} × γ ∈ {0.5, 1, 5} × τ ∈ {5, 10, 20}
(180 runs); ``split`` (default; one run takes ≈ 18 s wall on the shared machine) runs that κ × γ × τ grid
for the weighted padding with the latch only and κ ∈ {100, 1000} × γ ∈ {1, 5} × τ = 10 for the other
three (padding, trigger) combinations (57 runs).

Writes ``records.jsonl`` (one record per run, appended as runs finish, see :func:`run_point`),
``sweep_meta.json`` (grid, wall time [s], workers), ``summary.md`` and ``sweep.png``
(:mod:`sims.franka.sweep_report`) into DIR. Runs go on a Dask ``LocalCluster`` of ``workers`` processes
(0: in this process); a run that raises is recorded with its error and never stops the sweep.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from runtime.errors import InvalidParameterError
from sims.franka.scenario import DEFAULT_SCENARIO

KAPPAS = (50.0, 100.0, 300.0, 1000.0, 3000.0)
GAMMAS = (0.5, 1.0, 5.0)
TAUS = (5.0, 10.0, 20.0)
PADDINGS = ("uniform", "weighted")
TRIGGERS = ("centroid", "latched")
GRIDS = ("split", "full")
#: The (padding, trigger) combination that gets the whole κ × γ × τ grid in the ``split`` grid.
FULL_COMBINATION = ("weighted", "latched")
REDUCED = {"kappa": (100.0, 1000.0), "gamma": (1.0, 5.0), "tau": (10.0,)}


@dataclass(frozen=True)
class GridPoint:
    """One setting of the sweep: padding (δ = its own offset), trigger, κ [1/m], γ [1/s], τ [1/m]."""

    padding: str
    trigger: str
    kappa: float
    gamma: float
    tau: float

    def __post_init__(self) -> None:
        if self.padding not in PADDINGS:
            raise InvalidParameterError(f"padding must be one of {PADDINGS}", padding=self.padding)
        if self.trigger not in TRIGGERS:
            raise InvalidParameterError(f"trigger must be one of {TRIGGERS}", trigger=self.trigger)
        for name in ("kappa", "gamma", "tau"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0 or v == float("inf"):
                raise InvalidParameterError(f"{name} must be a finite number > 0", **{name: v})

    @property
    def name(self) -> str:
        return f"{self.padding}-{self.trigger}-k{self.kappa:g}-g{self.gamma:g}-t{self.tau:g}"

    def overrides(self) -> dict[str, Any]:
        """The scenario keys this point sets (``delta`` null: the padding's own offset, no margin)."""
        return {"cbf": {"padding": self.padding, "delta": None, "kappa": self.kappa, "tau": self.tau},
                "trigger": {"mode": self.trigger}, "qp": {"gamma": self.gamma}}


def product(paddings: Sequence[str], triggers: Sequence[str], kappas: Sequence[float],
            gammas: Sequence[float], taus: Sequence[float]) -> list[GridPoint]:
    """Every combination, in the order padding, trigger, κ, γ, τ."""
    return [GridPoint(p, tr, float(k), float(g), float(t))
            for p, tr, k, g, t in itertools.product(paddings, triggers, kappas, gammas, taus)]


def grid(kind: str = "split") -> list[GridPoint]:
    """The ``full`` or ``split`` grid of the module docstring."""
    if kind == "full":
        return product(PADDINGS, TRIGGERS, KAPPAS, GAMMAS, TAUS)
    if kind != "split":
        raise InvalidParameterError(f"grid must be one of {GRIDS}", grid=kind)
    out = product([FULL_COMBINATION[0]], [FULL_COMBINATION[1]], KAPPAS, GAMMAS, TAUS)
    for p, tr in itertools.product(PADDINGS, TRIGGERS):
        if (p, tr) != FULL_COMBINATION:
            out += product([p], [tr], REDUCED["kappa"], REDUCED["gamma"], REDUCED["tau"])
    return out


def run_point(point: GridPoint, scenario: str = str(DEFAULT_SCENARIO),
              duration: float | None = None) -> dict[str, Any]:
    """One run and its record; an exception is recorded under ``error``, not raised.

    Record keys: the point's fields, ``name``, and those of :func:`sims.franka.metrics.run_record`.
    """
    from runtime.robots.franka import FrankaModel
    from sims.config import build, merge, read_scenario
    from sims.franka.metrics import compute_metrics, run_record
    from sims.franka.reference import shared_joint_reference
    from sims.franka.scenario import Scenario
    from sims.franka.simulate import simulate

    base: dict[str, Any] = {**asdict(point), "name": point.name}
    try:
        data = merge(read_scenario(scenario), point.overrides())
        if duration is not None:
            data = merge(data, {"duration": duration})
        sc = build(Scenario, data, file=f"<sweep {point.name}>")
        model = FrankaModel()
        m = compute_metrics(sc, simulate(sc, model=model, reference=shared_joint_reference(sc, model)),
                            scenario)
    except Exception as e:  # noqa: BLE001 - a failed run is a result, recorded with its error
        return {**base, "error": "".join(traceback.format_exception_only(type(e), e)).strip()}
    return {**base, **run_record(sc, m)}


def run_sweep(points: Sequence[GridPoint], *, workers: int = 2, scenario: str = str(DEFAULT_SCENARIO),
              duration: float | None = None,
              sink: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Records of every point, in the order of ``points``; ``sink`` gets each one as it finishes."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise InvalidParameterError("workers must be an integer >= 0", workers=workers)
    if not points:
        raise InvalidParameterError("points must not be empty", points=list(points))
    done: dict[str, dict[str, Any]] = {}

    def take(rec: dict[str, Any]) -> None:
        done[rec["name"]] = rec
        if sink:
            sink(rec)

    if workers == 0:
        for p in points:
            take(run_point(p, scenario, duration))
    else:
        from dask.distributed import Client, LocalCluster, as_completed

        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,  # type: ignore[no-untyped-call]
                               dashboard_address=None)
        client = Client(cluster)  # type: ignore[no-untyped-call]
        try:
            futs = {client.submit(run_point, p, scenario, duration, key=f"sweep-{p.name}", pure=False): p
                    for p in points}
            for f in as_completed(futs):  # type: ignore[no-untyped-call]
                try:
                    take(f.result())
                except Exception as e:  # noqa: BLE001 - a lost worker: record the point, keep going
                    take({**asdict(futs[f]), "name": futs[f].name, "error": f"{type(e).__name__}: {e}"})
        finally:
            client.close()  # type: ignore[no-untyped-call]
            cluster.close()
    return [done[p.name] for p in points]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sims.franka.sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--workers", type=int, default=2, help="Dask worker processes (0: in this process)")
    p.add_argument("--grid", choices=GRIDS, default="split", help="which grid (module docstring)")
    p.add_argument("--duration", type=float, default=None, help="override the scenario duration [s]")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="base scenario file")
    for name, vals in (("padding", PADDINGS), ("trigger", TRIGGERS)):
        p.add_argument(f"--{name}", nargs="+", choices=vals, default=None, help=f"restrict the grid's {name}")
    for name in ("kappa", "gamma", "tau"):
        p.add_argument(f"--{name}", nargs="+", type=float, default=None, help=f"restrict the grid's {name}")
    p.add_argument("--resume", action="store_true",
                   help="keep the records already in DIR/records.jsonl and run only the missing points")
    p.add_argument("--report-only", action="store_true",
                   help="rewrite summary.md and sweep.png from DIR/records.jsonl and DIR/sweep_meta.json")
    args = p.parse_args(argv)
    from sims.franka.sweep_report import write_report

    if args.report_only:
        return _report_only(p, args.out)
    if args.workers < 0:
        p.error(f"--workers must be >= 0, got {args.workers}")
    points = [g for g in grid(args.grid) if all(
        getattr(args, k) is None or getattr(g, k) in getattr(args, k)
        for k in ("padding", "trigger", "kappa", "gamma", "tau"))]
    if not points:
        p.error("the restrictions leave no grid point")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "records.jsonl"
    kept = _kept_records(path) if args.resume else {}
    path.write_text("".join(json.dumps(r) + "\n" for r in kept.values()))
    t0 = time.perf_counter()

    def sink(rec: dict[str, Any]) -> None:
        with path.open("a") as fh:
            fh.write(json.dumps(rec) + "\n")
        print(f"{rec['name']}: " + (rec["error"] if "error" in rec else
                                    f"collided={rec['collided']} min_distance={rec['min_distance']:.4f} m "
                                    f"({rec['closest_body']}) wall={rec['wall_time_s']:.1f} s"),
              file=sys.stderr, flush=True)

    todo = [g for g in points if g.name not in kept]
    new = run_sweep(todo, workers=args.workers, scenario=str(args.scenario), duration=args.duration,
                    sink=sink) if todo else []
    by_name = {**kept, **{r["name"]: r for r in new}}
    recs = [by_name[g.name] for g in points]
    names = {g.name for g in points}
    others = [r for r in kept.values() if r["name"] not in names]  # a restricted resume keeps the rest
    path.write_text("".join(json.dumps(r) + "\n" for r in recs + others))  # grid order, then the others
    wall = time.perf_counter() - t0
    restricted = len(points) < len(grid(args.grid))
    label = f"{args.grid}, restricted" if restricted else args.grid
    if kept:  # the wall time of a resumed sweep adds the earlier runs' time
        prev = _previous_wall(args.out / "sweep_meta.json")
        wall += prev
    meta = {"grid": label, "wall_time_s": wall, "workers": args.workers}
    (args.out / "sweep_meta.json").write_text(json.dumps(meta) + "\n")
    for w in write_report(recs, args.out, **meta):
        print(f"wrote {w}")
    print(f"wrote {path} ({len(recs)} runs, {wall:.0f} s wall)")
    return 0


def _kept_records(path: Path) -> dict[str, dict[str, Any]]:
    """Records of ``path`` that did not fail (a failed run is run again), by name."""
    if not path.exists():
        return {}
    recs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["name"]: r for r in recs if "name" in r and "error" not in r}


def _previous_wall(meta: Path) -> float:
    """Wall time [s] recorded by the earlier part of a resumed sweep (0 if none)."""
    try:
        return float(json.loads(meta.read_text())["wall_time_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0.0


def _report_only(p: argparse.ArgumentParser, out: Path) -> int:
    from sims.franka.sweep_report import write_report

    try:
        recs = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines() if line]
        meta = json.loads((out / "sweep_meta.json").read_text())
    except (OSError, ValueError) as e:
        p.error(f"--report-only needs {out}/records.jsonl and {out}/sweep_meta.json: {e}")
    if not recs:
        p.error(f"--report-only: {out}/records.jsonl has no records")
    for w in write_report(recs, out, grid=meta["grid"], wall_time_s=meta["wall_time_s"],
                          workers=meta["workers"]):
        print(f"wrote {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
