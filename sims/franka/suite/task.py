"""One seed of the Simulation 2 suite under each variant: generate, check avoidability, run, record.

Variants (:class:`sims.suite.runner.Variant`: scenario keys merged over ``sims/franka/scenario.json``
after the scene's own keys, and whether the CBF is on):

* ``shipped``: ``scenario.json`` as shipped (every body guarded, δ = 0.5, h_margin 0.05, latched trigger);
* ``paper``: the keys of ``sims/franka/paper.json`` (δ = ln 6/κ, κ 1000, γ 0.5, h_margin 0.01);
* ``eq36``: the shipped settings with the paper's trigger ⟨x_rel, v_rel⟩ ≤ 0 (eq. 36) instead of the latch;
* ``distance_hocbf``: baseline (a) of issue 11, the bounding-sphere distance HOCBF on every guarded body
  (``barrier.kind``, :mod:`runtime.barriers.baselines.distance_hocbf3d`; γ1 = 5 /s, the QP's γ = 5 /s);
* ``c3bf``: baseline (b), the collision-cone CBF on the same bounding spheres
  (:mod:`runtime.barriers.baselines.collision_cone3d`);
* ``min_scaling_hocbf``: baseline (c), the LogSumExp minimum scaling of the full boxes as an HOCBF
  (:mod:`runtime.barriers.baselines.min_scaling_hocbf3d`; κ = 20, α0 = 1.02, γ1 = 5 /s);
* ``shipped_gk``: the shipped settings with the certified brake-and-hold backup (``backup.mode``
  ``"gatekeeper"``, :mod:`sims.franka.gatekeeper`; a departure); ``distance_hocbf_gk``: baseline (a) with
  the same backup;
* ``nocbf``: the nominal controller (backstepping, eq. 43) without barriers;
* ``VARIANT@LEVEL`` (:func:`with_noise`): a CBF variant whose barriers see velocity noise of a level of
  :mod:`sims.eval.noise` (issue 11 item 3), drawn per step and body–obstacle pair.

:func:`run_seed` is the ``task`` of :func:`sims.suite.runner.run_suite` (Dask-importable, module level);
a run that raises is recorded with its error and never stops the suite.
"""

from __future__ import annotations

import json
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from runtime.errors import InvalidParameterError
from sims.eval.noise import level as noise_level
from sims.franka.scenario import DEFAULT_SCENARIO
from sims.suite.runner import Variant

PAPER_FILE = DEFAULT_SCENARIO.with_name("paper.json")


def variants() -> dict[str, Variant]:
    """The variants of the module docstring (``paper`` read from its file)."""
    paper = {k: v for k, v in json.loads(PAPER_FILE.read_text()).items()
             if k not in ("extends", "description")}
    return {"shipped": Variant("shipped"), "paper": Variant("paper", paper),
            "eq36": Variant("eq36", {"trigger": {"mode": "centroid"}}),
            "distance_hocbf": Variant("distance_hocbf", {"barrier": {"kind": "distance_hocbf"}}),
            "c3bf": Variant("c3bf", {"barrier": {"kind": "c3bf"}}),
            "min_scaling_hocbf": Variant("min_scaling_hocbf", {"barrier": {"kind": "min_scaling_hocbf"}}),
            "shipped_gk": Variant("shipped_gk", {"backup": {"mode": "gatekeeper"}}),
            "distance_hocbf_gk": Variant("distance_hocbf_gk", {"barrier": {"kind": "distance_hocbf"},
                                                               "backup": {"mode": "gatekeeper"}}),
            "nocbf": Variant("nocbf", use_cbf=False)}


@dataclass(frozen=True)
class NoisyVariant(Variant):
    """A variant whose barriers see velocity noise of level ``noise`` (a :data:`sims.eval.noise.LEVELS`
    name); ``name`` is ``VARIANT@LEVEL``."""

    noise: str = "0"


def with_noise(v: Variant, noise: str) -> Variant:
    """``v`` with its barriers seeing the velocity noise ``noise`` (``v`` itself for ``"0"``).

    Raises
    ------
    InvalidParameterError
        An unknown level, or ``v`` has no barrier (``use_cbf`` False): there is nothing to perturb.
    """
    noise_level(noise)
    if not v.use_cbf:
        raise InvalidParameterError("velocity noise needs a CBF variant", variant=v.name, noise=noise)
    return v if noise == "0" else NoisyVariant(f"{v.name}@{noise}", v.overrides, v.use_cbf, noise=noise)


def _error(seed: int, variant: str, e: BaseException, scene: dict[str, Any] | None) -> dict[str, Any]:
    return {"seed": seed, "variant": variant, **(scene or {}),
            "error": "".join(traceback.format_exception_only(type(e), e)).strip()}


def run_seed(seed: int, variant_list: Sequence[Variant], scene_dir: str | None = None,
             duration: float | None = None) -> list[dict[str, Any]]:
    """Records of one seed under each variant: the scene (:meth:`FrankaScene.describe`), ``n_obstacles``,
    the hold witness (:mod:`sims.franka.suite.avoid`: ``avoidable``, ``hold_clearance`` [m],
    ``hold_closest``) and :func:`sims.franka.metrics.run_record`. ``scene_dir``: write the scene's
    scenario file there (``seed_NNNNN.json``, runnable by ``python -m sims.franka --scenario``)."""
    from runtime.robots.franka import FrankaModel
    from sims.config import build, merge, read_scenario
    from sims.eval.noise import perception
    from sims.franka.metrics import compute_metrics, run_record
    from sims.franka.reference import shared_joint_reference
    from sims.franka.scenario import Scenario
    from sims.franka.simulate import simulate
    from sims.franka.suite.avoid import check_avoidable
    from sims.franka.suite.scenes import generate_scene

    scene_info: dict[str, Any] | None = None
    try:
        scene = generate_scene(seed)
        scene_info = {**scene.describe(), "n_obstacles": scene.n_obstacles}
        data = merge(read_scenario(DEFAULT_SCENARIO), scene.overrides)
        if duration is not None:
            data = merge(data, {"duration": duration})
        if scene_dir is not None:
            file = {"extends": str(DEFAULT_SCENARIO), "description": f"suite seed {seed} ({scene.kind})",
                    **scene.overrides, **({"duration": duration} if duration is not None else {})}
            (Path(scene_dir) / f"seed_{seed:05d}.json").write_text(json.dumps(file, indent=1) + "\n")
        scene_info.update(check_avoidable(build(Scenario, data, file=f"<suite seed {seed}>")).as_dict())
    except Exception as e:  # noqa: BLE001 - a broken scene is a result, recorded with its error
        return [_error(seed, v.name, e, scene_info) for v in variant_list]
    model = FrankaModel()
    out = []
    for v in variant_list:
        try:
            sc = build(Scenario, merge(data, v.overrides), file=f"<suite seed {seed} {v.name}>")
            r = simulate(sc, use_cbf=v.use_cbf, model=model, reference=shared_joint_reference(sc, model),
                         perception=perception(getattr(v, "noise", "0"), seed))
            out.append({"seed": seed, "variant": v.name, "noise": getattr(v, "noise", "0"), **scene_info,
                        **run_record(sc, compute_metrics(sc, r, f"suite seed {seed}"))})
        except Exception as e:  # noqa: BLE001 - recorded, the other variants still run
            out.append(_error(seed, v.name, e, scene_info))
    return out
