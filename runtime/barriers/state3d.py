"""Checks of the 3D barrier's state arguments (poses and velocities in W, SI units).

Kept apart from the barrier so the per-call path stays short: :func:`check_rotations` is plain float
arithmetic on the packed state; :func:`state_error` runs only after a copy into the state buffer failed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError, NonFiniteInputError

#: Largest accepted deviation of ᵂR from a proper rotation (entries of RRᵀ − I, and det R − 1).
ROTATION_TOL = 1e-6
_NDARRAY, _FLOAT64 = np.ndarray, np.dtype(np.float64)


def check_rotations(x: list[float]) -> None:
    """R_a = x[3:12] and R_b = x[15:24] (row-major) must be proper rotations to :data:`ROTATION_TOL`.

    Rejects scaled (2·I), reflected (−I) and sheared matrices, which the projection would silently use.
    """
    for name, i in (("rot_a", 3), ("rot_b", 15)):
        a, b, c, d, e, f, g, h, k = x[i : i + 9]
        err = max(
            abs(a * a + b * b + c * c - 1.0),
            abs(d * d + e * e + f * f - 1.0),
            abs(g * g + h * h + k * k - 1.0),
            abs(a * d + b * e + c * f),
            abs(a * g + b * h + c * k),
            abs(d * g + e * h + f * k),
            abs(a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g) - 1.0),
        )
        if not err <= ROTATION_TOL:
            raise InvalidParameterError(
                f"{name} must be a proper rotation matrix (RRᵀ = I, det R = +1)",
                **{name: [x[i : i + 3], x[i + 3 : i + 6], x[i + 6 : i + 9]]},
                deviation=err,
                tolerance=ROTATION_TOL,
            )


def state_error(
    pos_a: Any, rot_a: Any, vel_a: Any, pos_b: Any, rot_b: Any, vel_b: Any
) -> InvalidParameterError:
    """The typed error naming the first argument that is not a (3,) vector or a (3, 3) matrix."""
    for name, val, shape in (
        ("pos_a", pos_a, (3,)),
        ("rot_a", rot_a, (3, 3)),
        ("vel_a", vel_a, (3,)),
        ("pos_b", pos_b, (3,)),
        ("rot_b", rot_b, (3, 3)),
        ("vel_b", vel_b, (3,)),
    ):
        try:
            got = np.asarray(val, dtype=float).shape
        except (TypeError, ValueError):
            return InvalidParameterError(f"{name} must be a real array of shape {shape}", **{name: val})
        if got != shape:
            return InvalidParameterError(f"{name} must have shape {shape}", **{name: val, "shape": got})
    return InvalidParameterError("3D CBF state does not fit (r, R, v) of both bodies")


def check_omega(name: str, omega: Any) -> None:
    """An angular velocity [rad/s] in W: None (zero) or a finite real (3,) vector.

    Raises
    ------
    InvalidParameterError
        Not a real (3,) vector (a scalar, a string, the wrong length).
    NonFiniteInputError
        NaN or inf entries.
    """
    if omega is None:
        return
    if type(omega) is _NDARRAY and omega.dtype is _FLOAT64 and omega.shape == (3,):  # the per-call case
        x, y, z = omega.tolist()  # plain floats: np.isfinite and np.all cost ~3 µs on a 3-vector
        if (x - x) + (y - y) + (z - z) == 0.0:  # x − x is 0 for finite x, NaN for NaN and ±inf
            return
        raise NonFiniteInputError("angular velocity holds NaN or inf", **{name: omega})
    try:
        w = np.asarray(omega, dtype=float) if not isinstance(omega, (str, bytes)) else None
    except (TypeError, ValueError):
        w = None
    if w is None or w.shape != (3,):
        raise InvalidParameterError(f"{name} must be None or a real vector of shape (3,)", **{name: omega})
    if not np.all(np.isfinite(w)):
        raise NonFiniteInputError("angular velocity holds NaN or inf", **{name: omega})
