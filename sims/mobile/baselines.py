"""The baseline barriers of issue 11 for Simulation 1, selected by the scenario's ``barrier.kind``.

:func:`baseline_barrier` builds the barrier between the robot and obstacle j for a kind other than
``"dp"`` (the directional projection CBF, built by :func:`sims.mobile.simulate.default_barrier`); see
:class:`sims.mobile.scenario.BarrierConfig` for the keys.
"""

from __future__ import annotations

from runtime.barriers.baselines.collision_cone import CollisionConeCbf2D
from runtime.barriers.baselines.distance_hocbf import DistanceHocbf2D
from runtime.barriers.baselines.min_scaling_hocbf import MinScalingHocbf2D
from runtime.errors import InvalidParameterError
from sims.mobile.scenario import Scenario


def baseline_barrier(sc: Scenario, j: int) -> DistanceHocbf2D | CollisionConeCbf2D | MinScalingHocbf2D:
    """The baseline of ``sc.barrier.kind`` between the robot and obstacle ``j``.

    Raises
    ------
    InvalidParameterError
        The kind is ``"dp"`` or unknown.
    """
    b, shape_a, shape_b = sc.barrier, sc.robot.shape, sc.obstacles[j].shape
    if b.kind == "distance_hocbf":
        return DistanceHocbf2D(shape_a, shape_b, b.gamma1, circles=b.circles, margin=b.margin)
    if b.kind == "c3bf":
        return CollisionConeCbf2D(shape_a, shape_b, margin=b.margin)
    if b.kind == "min_scaling_hocbf":  # ω̇_A = (u1 − ω_A)/dt over the scenario's control period
        return MinScalingHocbf2D(shape_a, shape_b, b.gamma1, dt=sc.dt, alpha0=b.alpha0, kappa=b.kappa)
    raise InvalidParameterError("barrier.kind is not a baseline", kind=b.kind)
