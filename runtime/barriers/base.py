"""The contract shared by the 2D and 3D directional projection barriers (paper eqs. 33–38).

A barrier evaluates h = α − α0 between a controlled body A and an obstacle B. The 2D and 3D classes
supply only their kernel (the C driver computing α and ∂α/∂x along v_rel) and their distance oracle
(d_min for α0 of eq. 37); everything below is common and holds for both.

Conventions (world frame W, SI units; x_rel = r_B − r_A, v_rel = v_B − v_A as in eq. 33)
------------------------------------------------------------------------------------------
* Trigger (eq. 36): ``active`` iff ⟨x_rel, v_rel⟩ ≤ 0 and |v_rel| ≥ ``v_floor``.
* Speed floor, including v_rel = 0: below the floor the projection direction is undefined (α depends on
  v_rel only through its direction, and |∂α/∂v| = |∂α/∂φ|/|v_rel| grows without bound). There the barrier
  reports α = h = +inf, zero gradients and ``active = False``: no relative motion, no constraint. d_min, α0
  and α̇0 are still reported. Nothing reaching a QP is NaN, and no row without gradients is ever produced —
  the latch (:mod:`runtime.barriers.trigger`) never imposes a non-finite h either.
* Scale before squaring: the kernels see v_rel multiplied by a power of two (exact) when |v_rel| lies
  outside [2⁻³², 2³²], and the velocity gradient is scaled back; any finite v_rel whose difference does not
  overflow gives the right projection.
* α̇0: analytic (witness-point kinematics) or eq. 38 over ``fd_step`` seconds.
* ``gradients="always"``: ∂α/∂x whenever |v_rel| ≥ v_floor, also where eq. 36 is off (for a latch).
* Timings (``record_timings``): seconds, keys ``c`` (the native call), ``distance`` (the distance oracle,
  α0 and α̇0, when it runs outside the C call) and ``total`` (the whole ``evaluate``).
* Threads: one object may be shared. The 3D barrier serialises its buffers, its warm start and the C call
  with a per-object lock; the 2D barrier (no state between calls) takes a buffer set from a per-object
  pool with an atomic ``list.pop`` and gives it back, and a call that finds the pool empty runs on a set of
  its own.
"""

from __future__ import annotations

import math
import threading
from typing import ClassVar

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array, BodyGradient, CbfEvaluation
from runtime.barriers.options import BarrierOptions
from runtime.errors import InvalidParameterError

#: |v_rel| outside [1/SPEED_RANGE, SPEED_RANGE] is rescaled by a power of two before the kernel squares it.
SPEED_RANGE = 2.0**32
_new = object.__new__


def velocity_scale(speed: float) -> float:
    """Power of two s with s·|v_rel| in [0.5, 1) when |v_rel| is outside the safe range, else 1 (exact)."""
    if 1.0 / SPEED_RANGE <= speed <= SPEED_RANGE or not speed > 0.0 or not math.isfinite(speed):
        return 1.0
    return math.ldexp(1.0, -math.frexp(speed)[1])


class ProjectionBarrier:
    """Base of :class:`~runtime.barriers.cbf2d.DirectionalProjectionCbf2D` and the 3D barrier.

    Parameters
    ----------
    alpha0 : Alpha0Schedule
        α0 = exp(−τ d_min) + δ (eq. 37) or a constant.
    options : BarrierOptions
        The shared, validated options (:mod:`runtime.barriers.options`).
    dim : int
        2 or 3 (sizes of the gradient parts).
    """

    #: Constructor keywords accepted besides the shapes and α0 (checked by the facade).
    OPTIONS: ClassVar[tuple[str, ...]] = ("v_floor", "alpha0_rate", "fd_step", "gradients", "record_timings")

    def __init__(self, alpha0: Alpha0Schedule, options: BarrierOptions, dim: int) -> None:
        if not isinstance(alpha0, Alpha0Schedule):
            raise InvalidParameterError("alpha0 must be an Alpha0Schedule", alpha0=alpha0)
        self.alpha0 = alpha0
        self.options = options
        self.v_floor = options.v_floor
        self.alpha0_rate = options.alpha0_rate
        self.fd_step = options.fd_step
        self.record_timings = options.record_timings
        self.always_gradients = options.gradients == "always"
        self._lock = threading.Lock()
        self._dim = dim
        self._orient = 1 if dim == 2 else 3
        self._n_grad = n = dim + self._orient + dim  # (position, orientation, velocity) of one body
        d, o = dim, self._orient
        self._slices = tuple(slice(i + a, i + b) for i in (0, n) for a, b in ((0, d), (d, d + o), (d + o, n)))

    # --- records ------------------------------------------------------------------------------------------
    def _record(
        self, alpha: float, alpha0: float, alpha0_dot: float, d_min: float, active: bool, grad: Array,
        timings: dict[str, float],
    ) -> CbfEvaluation:  # fmt: skip
        """The evaluation record; ``grad`` (both bodies' ∂α/∂(position, orientation, velocity)) is owned by
        it and viewed, not copied. Built without ``__init__`` (:func:`runtime.barriers.barrier.fast_record`,
        inlined: three records per obstacle and step)."""
        pa, oa, va, pb, ob, vb = self._slices
        ga, gb, ev = _new(BodyGradient), _new(BodyGradient), _new(CbfEvaluation)
        d = ga.__dict__  # item stores: cheaper than update(**fields) for three fields
        d["position"], d["orientation"], d["velocity"] = grad[pa], grad[oa], grad[va]
        d = gb.__dict__
        d["position"], d["orientation"], d["velocity"] = grad[pb], grad[ob], grad[vb]
        ev.__dict__.update(h=alpha - alpha0, alpha=alpha, alpha0=alpha0, alpha0_dot=alpha0_dot, d_min=d_min,
                           active=active, grad_a=ga, grad_b=gb, timings=timings, alpha0_dot_omega_a=0.0,
                           omega_a=0.0, one_sided=())
        return ev

    def _body_gradients(self, grad: Array) -> tuple[BodyGradient, BodyGradient]:
        """Views of ``grad`` (both bodies' ∂α/∂(position, orientation, velocity)) as two BodyGradients."""
        pa, oa, va, pb, ob, vb = self._slices
        ga, gb = _new(BodyGradient), _new(BodyGradient)
        ga.__dict__.update(position=grad[pa], orientation=grad[oa], velocity=grad[va])
        gb.__dict__.update(position=grad[pb], orientation=grad[ob], velocity=grad[vb])
        return ga, gb

    def _below_floor(
        self, alpha0: float, alpha0_dot: float, d_min: float, timings: dict[str, float]
    ) -> CbfEvaluation:
        """The record below the speed floor (module docstring): α = h = +inf, no gradients, inactive."""
        return self._record(math.inf, alpha0, alpha0_dot, d_min, False, np.zeros(2 * self._n_grad), timings)
