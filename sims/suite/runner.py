"""The suite: seeds × variants of Simulation 1, in-process or on a Dask ``LocalCluster``.

A *variant* is a controller setting applied to every scene: a JSON object merged into the scene's data
(as a scenario file's keys override its ``extends`` base) and whether the CBF is on. The scenes carry the
shipped settings of ``sims/mobile/scenario.json``; the shipped variants set the trigger and the backup:

* ``paper``: the paper's method alone (``paper.json``: trigger eq. 36, no backup);
* ``latched``: the latched trigger of ``sims/mobile/headon_latched.json``, no backup;
* ``paper_gk``: the paper's trigger with the certified backup of :mod:`sims.mobile.gatekeeper`;
* ``latched_gk``: the latch and the backup, i.e. the shipped settings of ``scenario.json``;
* ``nocbf``: the clipped nominal controller (every scene is built to collide with it).

One task per seed generates the scene, checks its avoidability (:mod:`sims.suite.escape`, once per seed)
and runs each requested variant; a scene that raises is recorded with its error and never stops the
sweep. ``workers = 0`` runs in this process (tests); otherwise a LocalCluster of ``workers`` processes
with one thread each.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runtime.errors import InvalidParameterError
from sims.mobile.scenario import DEFAULT_SCENARIO, PAPER_SCENARIO

LATCHED_FILE = DEFAULT_SCENARIO.with_name("headon_latched.json")
PAPER_FILE = PAPER_SCENARIO


@dataclass(frozen=True)
class Variant:
    """A controller setting: ``overrides`` merged into each scene's data; ``use_cbf`` False = nominal."""

    name: str
    overrides: dict[str, Any] = field(default_factory=dict)
    use_cbf: bool = True


def shipped_variants() -> dict[str, Variant]:
    """The variants of the module docstring; the latch and the backup are read from their files."""
    latched = json.loads(LATCHED_FILE.read_text())["trigger"]
    backup = json.loads(DEFAULT_SCENARIO.read_text())["backup"]
    paper = json.loads(PAPER_FILE.read_text()).get("trigger", {"mode": "centroid"})
    off = {"mode": "off"}
    return {"paper": Variant("paper", {"trigger": paper, "backup": off}),
            "latched": Variant("latched", {"trigger": latched, "backup": off}),
            "paper_gk": Variant("paper_gk", {"trigger": paper, "backup": backup}),
            "latched_gk": Variant("latched_gk", {"trigger": latched, "backup": backup}),
            "nocbf": Variant("nocbf", use_cbf=False)}


def run_seed(seed: int, variants: Sequence[Variant], write_scene: str | None = None) -> list[dict[str, Any]]:
    """Records of one seed under each variant; errors are recorded, not raised.

    ``write_scene``: a folder to write the scene's scenario file into (``seed_NNNNN.json``).
    """
    from sims.mobile.simulate import simulate
    from sims.suite.escape import check_avoidable
    from sims.suite.record import run_record
    from sims.suite.scenes import generate_scene, nominal_trajectory

    try:
        scene = generate_scene(seed)
        if write_scene is not None:
            path = Path(write_scene) / f"seed_{seed:05d}.json"
            path.write_text(json.dumps(scene.data, indent=1) + "\n")
        nominal = nominal_trajectory()
        avoid = check_avoidable(scene.scenario(), nominal).as_dict()
    except Exception as e:  # noqa: BLE001 - a broken scene is a result, recorded with its error
        return [_error_record(seed, v.name, e) for v in variants]
    out = []
    for v in variants:
        try:
            sc = scene.scenario(v.overrides)
            out.append(run_record(scene, v.name, sc, simulate(sc, use_cbf=v.use_cbf), nominal, avoid))
        except Exception as e:  # noqa: BLE001
            out.append(_error_record(seed, v.name, e))
    return out


def _error_record(seed: int, variant: str, e: BaseException) -> dict[str, Any]:
    tb = "".join(traceback.format_exception_only(type(e), e)).strip()
    return {"seed": seed, "variant": variant, "error": tb}


def _tasks(seeds: Iterable[int], variants: Sequence[Variant], subset: dict[str, int],
           skip: frozenset[tuple[int, str]]) -> list[tuple[int, list[Variant]]]:
    """(seed, variants) pairs: a variant named in ``subset`` runs only on the first that many seeds; the
    (seed, variant name) pairs in ``skip`` are left out."""
    out = []
    for i, s in enumerate(seeds):
        vs = [v for v in variants if (v.name not in subset or i < subset[v.name]) and (s, v.name) not in skip]
        if vs:
            out.append((s, vs))
    return out


def run_suite(seeds: Sequence[int], variants: Sequence[Variant], *, workers: int = 2,
              subset: dict[str, int] | None = None, scene_dir: Path | None = None,
              progress: Callable[[int, int], None] | None = None,
              scheduler: str | None = None, skip: Iterable[tuple[int, str]] = (),
              sink: Callable[[list[dict[str, Any]]], None] | None = None,
              task: Callable[[int, Sequence[Any], str | None], list[dict[str, Any]]] | None = None,
              ) -> list[dict[str, Any]]:
    """All records, sorted by (seed, variant order).

    Parameters
    ----------
    seeds : sequence of int
    variants : sequence of Variant
    workers : int
        0: in this process; otherwise Dask worker processes (one thread each).
    subset : dict, optional
        Variant name → number of leading seeds it runs on (e.g. ``{"nocbf": 200}``).
    scene_dir : Path, optional
        Write each scene's scenario file there.
    progress : callable, optional
        Called with (tasks done, tasks total).
    scheduler : str, optional
        Address of an existing Dask scheduler (``workers`` is then ignored).
    skip : iterable of (seed, variant name), optional
        Runs already done (e.g. read back from a previous, interrupted run): not repeated, not returned.
    sink : callable, optional
        Called with each seed's records as soon as they arrive (e.g. to append them to a file).
    task : callable, optional
        What runs one seed, ``task(seed, variants, scene_dir)`` → records (default :func:`run_seed`); a
        module-level function, so that Dask workers can import it (used by :mod:`sims.eval`).
    """
    if workers < 0:
        raise InvalidParameterError("workers must be >= 0", workers=workers)
    run = run_seed if task is None else task
    tasks = _tasks(seeds, variants, subset or {}, frozenset(skip))
    sd = None if scene_dir is None else str(scene_dir)
    if scene_dir is not None:
        scene_dir.mkdir(parents=True, exist_ok=True)
    done: list[list[dict[str, Any]]] = []
    if workers == 0 and scheduler is None:
        for s, vs in tasks:
            done.append(run(s, vs, sd))
            if sink:
                sink(done[-1])
            if progress:
                progress(len(done), len(tasks))
    else:
        done = _run_dask(tasks, workers, sd, progress, scheduler, sink, run)
    order = {v.name: i for i, v in enumerate(variants)}
    recs = [r for batch in done for r in batch]
    return sorted(recs, key=lambda r: (r["seed"], order.get(r["variant"], 99)))


def _run_dask(tasks: list[tuple[int, list[Variant]]], workers: int, scene_dir: str | None,
              progress: Callable[[int, int], None] | None, scheduler: str | None,
              sink: Callable[[list[dict[str, Any]]], None] | None,
              run: Callable[..., list[dict[str, Any]]] = run_seed) -> list[list[dict[str, Any]]]:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,  # type: ignore[no-untyped-call]
                               dashboard_address=None)
        client = Client(cluster)  # type: ignore[no-untyped-call]
    else:
        client = Client(scheduler)  # type: ignore[no-untyped-call]
    try:
        futs = [client.submit(run, s, vs, scene_dir, key=f"seed-{s}", pure=False) for s, vs in tasks]
        out = []
        for f in as_completed(futs):  # type: ignore[no-untyped-call]
            try:
                out.append(f.result())
            except Exception as e:  # noqa: BLE001 - a lost worker: record the seed, keep going
                seed = tasks[futs.index(f)][0]
                out.append([_error_record(seed, v.name, e) for v in tasks[futs.index(f)][1]])
            if sink:
                sink(out[-1])
            if progress:
                progress(len(out), len(tasks))
        return out
    finally:
        client.close()  # type: ignore[no-untyped-call]
        if cluster is not None:
            cluster.close()


def parse_subset(text: str) -> dict[str, int]:
    """``"nocbf=200,paper=40"`` → ``{"nocbf": 200, "paper": 40}`` (the ``subset`` of :func:`run_suite`);
    ``argparse.ArgumentTypeError`` for an item that is not NAME=COUNT."""
    out: dict[str, int] = {}
    for item in filter(None, text.split(",")):
        name, _, n = item.partition("=")
        if not n.isdigit():
            raise argparse.ArgumentTypeError(f"--subset: expected NAME=COUNT, got {item!r}")
        out[name] = int(n)
    return out


def read_records(path: Path) -> list[dict[str, Any]]:
    """The records of a ``records.jsonl`` file (the last one wins for a repeated (seed, variant))."""
    recs: dict[tuple[int, str], dict[str, Any]] = {}
    for line in path.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            recs[(r["seed"], r["variant"])] = r
    return list(recs.values())


class Progress:
    """Prints ``done/total`` with the elapsed time to stderr every ``every`` tasks."""

    def __init__(self, every: int = 25) -> None:
        self.every, self.t0 = every, time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if done % self.every == 0 or done == total:
            el = time.perf_counter() - self.t0
            print(f"\r{done}/{total} scenes, {el:.0f} s", end="\n" if done == total else "",
                  file=sys.stderr, flush=True)
