"""One evaluation task: a scene (seed) under a list of runs (:class:`sims.eval.methods.Run`).

Reuses the suite: the scene generator (:mod:`sims.suite.scenes`), the avoidability check
(:mod:`sims.suite.escape`, cached per seed and code hash) and the per-run record
(:func:`sims.suite.record.run_record`), and adds what the evaluation reports:

* ``min_distance`` (overall and per obstacle): the exact rectangle distance [m] over every sample,
  recomputed from the trajectories so that every method is measured alike (the baselines' own ``d_min``
  is their circle clearance, kept as ``min_distance_barrier``);
* ``step_us``: median and p99 of the controller time per step [µs] (barriers, QP, and the gatekeeper where
  present; plant, referee and logging excluded), and ``step_hist``, counts over :data:`STEP_BINS`, to pool
  the percentiles over runs;
* ``fallback_steps``: steps where the hard QP did not deliver (relaxed or brake), of ``steps``.

A scene or run that raises is recorded with its error and never stops the sweep.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sims.eval.noise import perception
from sims.suite.runner import _error_record

#: Edges [s] of the step-time histogram: 1 µs … 1 s, 40 bins per decade.
STEP_BINS = np.logspace(-6, 0, 241)


def exact_min_distances(sc: Any, r: Any) -> list[float]:
    """Per obstacle, the minimum exact polygon distance [m] over all samples of run ``r``."""
    from runtime.barriers.cbf2d import pose_distance

    za = np.ascontiguousarray(sc.robot.shape).view(np.complex128).ravel()
    out = []
    for j, o in enumerate(sc.obstacles):
        zb = np.ascontiguousarray(o.shape).view(np.complex128).ravel()
        out.append(min(pose_distance(za, zb, r.state[i, :2], float(r.state[i, 2]), r.obstacles[i, j, :2],
                                     float(r.obstacles[i, j, 2])).distance for i in range(r.state.shape[0])))
    return out


def _avoidability(seed: int, scene: Any, nominal: Any, cache_dir: str | None) -> dict[str, Any]:
    from sims.eval.cache import code_hash
    from sims.suite.escape import check_avoidable

    path = None if cache_dir is None else Path(cache_dir) / f"avoid_{seed}_{code_hash()}.json"
    if path is not None and path.exists():
        out: dict[str, Any] = json.loads(path.read_text())
        return out
    avoid = check_avoidable(scene.scenario(), nominal).as_dict()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(avoid))
    return avoid


def eval_record(scene: Any, run: Any, nominal: Any, avoid: dict[str, Any]) -> dict[str, Any]:
    """The record of one run of ``scene`` (module docstring)."""
    from sims.mobile.simulate import default_barrier, simulate
    from sims.suite.record import run_record

    sc = scene.scenario(run.overrides)
    r = simulate(sc, use_cbf=run.use_cbf, barrier_factory=default_barrier,
                 perception=perception(run.noise, scene.seed))
    rec = run_record(scene, run.name, sc, r, nominal, avoid)
    exact = exact_min_distances(sc, r)
    rec["min_distance_barrier"] = rec["min_distance"]
    rec["min_distance"] = min(exact)
    for o, d in zip(rec["obstacles"], exact, strict=True):
        o["min_distance"] = d
    us = 1e6 * np.asarray(r.total_time)
    rec.update(method=run.method, noise=run.noise, steps=int(us.size),
               fallback_steps=int(rec["relaxed_steps"] + rec["brake_steps"]),
               step_us={"median": float(np.median(us)), "p99": float(np.percentile(us, 99))},
               step_hist=np.histogram(np.asarray(r.total_time), STEP_BINS)[0].tolist())
    if not all(math.isfinite(x) for x in exact):
        rec["error"] = "non-finite distance"
    return rec


def run_scene(seed: int, runs: Sequence[Any], cache_dir: str | None = None) -> list[dict[str, Any]]:
    """Records of one seed under each run; errors are recorded, not raised.

    ``cache_dir``: the folder of :class:`sims.eval.cache.Cache`, where the seed's avoidability is kept
    (the third argument of a :func:`sims.suite.runner.run_suite` task).
    """
    from sims.suite.scenes import generate_scene, nominal_trajectory

    try:
        scene = generate_scene(seed)
        nominal = nominal_trajectory()
        avoid = _avoidability(seed, scene, nominal, cache_dir)
    except Exception as e:  # noqa: BLE001 - a broken scene is a result, recorded with its error
        return [_tag(_error_record(seed, v.name, e), v) for v in runs]
    out = []
    for v in runs:
        try:
            out.append(eval_record(scene, v, nominal, avoid))
        except Exception as e:  # noqa: BLE001
            out.append(_tag(_error_record(seed, v.name, e), v))
    return out


def _tag(rec: dict[str, Any], run: Any) -> dict[str, Any]:
    rec.update(method=run.method, noise=run.noise)
    return rec
