"""What the 3D bounding-sphere baselines share: their state check and their record.

Both :mod:`~runtime.barriers.baselines.distance_hocbf3d` and :mod:`~runtime.barriers.baselines.
collision_cone3d` depend on the two bodies' reference points and velocities only (W frame, SI units), with
gradients of opposite sign for the two bodies, no orientation terms, and are imposed at every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.barriers.barrier import Array, BodyGradient, CbfEvaluation, fast_record
from runtime.barriers.baselines.circles import non_negative
from runtime.errors import InvalidParameterError, NonFiniteInputError

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


def vec3(name: str, v: Any) -> Array:
    """``v`` as a finite float 3-vector; a typed error naming ``name`` otherwise.

    Raises
    ------
    InvalidParameterError
        Not a 3-vector of real numbers.
    NonFiniteInputError
        An entry is NaN or inf.
    """
    try:
        raw = np.asarray(v)
    except (TypeError, ValueError):  # ragged
        raw = np.zeros(0)
    if raw.dtype.kind not in "fiu" or raw.shape != (3,):
        raise InvalidParameterError(f"{name} must be a 3-vector of real numbers", **{name: str(v)})
    out: Array = raw.astype(np.float64)
    if not np.all(np.isfinite(out)):
        raise NonFiniteInputError(f"{name} must be finite, got {out.tolist()}")
    return out


def sphere_radius(radius_a: Any, radius_b: Any, margin: float) -> float:
    """r_A + r_B + m [m], the radii checked finite and ≥ 0 (``InvalidParameterError`` otherwise)."""
    return non_negative("radius_a", radius_a) + non_negative("radius_b", radius_b) + margin


def sphere_states(pos_a: Any, vel_a: Any, pos_b: Any, vel_b: Any) -> tuple[Array, Array, Array, Array]:
    """(p_A, v_A, p_B, v_B) checked by :func:`vec3`."""
    return (vec3("pos_a", pos_a), vec3("vel_a", vel_a), vec3("pos_b", pos_b), vec3("vel_b", vel_b))


def sphere_record(h: float, d_min: float, dh_dpos_a: Array, dh_dvel_a: Array) -> CbfEvaluation:
    """The record of an always-imposed sphere barrier: α = h, α0 = α̇0 = 0, A's position and velocity
    gradients as given, B's their negatives, no orientation terms.

    Raises
    ------
    InvalidParameterError
        h is not finite (the state is too large).
    """
    if not np.isfinite(h):
        raise InvalidParameterError("the state is too large: h is not finite", h=h)
    ga = fast_record(BodyGradient, {"position": dh_dpos_a, "orientation": _ZERO3, "velocity": dh_dvel_a})
    gb = fast_record(BodyGradient, {"position": -dh_dpos_a, "orientation": _ZERO3, "velocity": -dh_dvel_a})
    return fast_record(CbfEvaluation, {
        "h": h, "alpha": h, "alpha0": 0.0, "alpha0_dot": 0.0, "d_min": d_min, "active": True, "grad_a": ga,
        "grad_b": gb, "timings": {}, "alpha0_dot_omega_a": 0.0, "omega_a": 0.0, "one_sided": ()})
