"""Argument checks of the α* solver: every bad value raises a typed error that names the argument.

The checks on the hot path (vertices, κ, warm start) cost a few hundred nanoseconds; the C driver repeats
the geometric ones (convexity, degeneracy, finiteness) and its status codes are mapped here too.
"""

from __future__ import annotations

import math
import sys
from numbers import Integral, Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import GeometryError, InvalidParameterError, TooManyVerticesError

Array = NDArray[np.float64]

#: Smallest κ accepted: the smallest normal double. Below it (subnormal κ) the LSE offset ln(N)/κ of eq. 22
#: overflows and the solve ends in a non-finite iterate.
KAPPA_MIN = sys.float_info.min
_FLOAT64 = np.dtype(np.float64)
#: Largest κ a barrier accepts. Beyond it the padding ln(N)/κ (< 2e-10) is below what the α* Newton solve
#: resolves in double precision: measured on 150 random 3D barrier evaluations each, no failure up to
#: κ = 1e10, then NotConvergedError in 1 at 1e12, 3 at 1e15 and 119 at 1e18.
KAPPA_MAX_BARRIER = 1e10
MAX_ITER_LIMIT = 10_000  # Newton iterations per phase; far beyond any solve (a few dozen), well inside C int
_REAL_KINDS = "fiu"  # numpy dtype kinds accepted as coordinates: float, signed and unsigned integer


def check_max_iter(max_iter: object) -> int:
    """``max_iter`` as an int in [1, MAX_ITER_LIMIT] (a C ``int``: larger values would wrap)."""
    if isinstance(max_iter, bool) or not isinstance(max_iter, Integral):
        raise InvalidParameterError("max_iter must be an integer", max_iter=max_iter)
    if not 1 <= int(max_iter) <= MAX_ITER_LIMIT:
        raise InvalidParameterError(f"max_iter must be in [1, {MAX_ITER_LIMIT}]", max_iter=max_iter)
    return int(max_iter)


def check_tol(tol: object) -> float:
    """``tol`` as a float in (0, 1): the relative KKT tolerance (NaN would make every test pass)."""
    if isinstance(tol, bool) or not isinstance(tol, Real) or not 0.0 < float(tol) < 1.0:
        raise InvalidParameterError("tol must be a real number in (0, 1)", tol=tol)
    return float(tol)


def check_kappa(kappa: object) -> float:
    """LogSumExp sharpness κ (eq. 23) as a finite float ≥ :data:`KAPPA_MIN` (positive, not subnormal)."""
    if isinstance(kappa, bool) or not isinstance(kappa, Real) or not KAPPA_MIN <= float(kappa) < math.inf:
        raise InvalidParameterError("kappa must be positive and finite (and not subnormal)", kappa=kappa)
    return float(kappa)


def real_array(x: ArrayLike, name: str) -> NDArray[np.generic]:
    """``x`` as a numpy array of real numbers (no copy for a real ndarray), or a :class:`GeometryError`.

    Ragged nesting, strings, ``None`` and complex values are rejected here rather than coerced (numpy
    would raise a bare ValueError, or drop an imaginary part with only a warning).
    """
    if type(x) is np.ndarray and x.dtype is _FLOAT64:  # the per-call case: nothing to convert or check
        return x
    if isinstance(x, np.ndarray):
        arr = x
    else:
        try:
            arr = np.asarray(x)
        except (ValueError, TypeError) as exc:
            raise GeometryError(f"{name} must be a rectangular array of real numbers ({exc})") from None
    if arr.dtype.kind not in _REAL_KINDS:
        raise GeometryError(f"{name} must hold real numbers, got dtype {arr.dtype}", dtype=str(arr.dtype))
    return arr


def load_polygon(dst: Array, v: ArrayLike, name: str, n_max: int) -> int:
    """Copy an (N, 2) polygon into the first N rows of ``dst``; returns N (the C driver checks the rest)."""
    arr = real_array(v, name)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GeometryError(f"{name} must be an (N, 2) array of vertices", shape=arr.shape)
    n = int(arr.shape[0])
    if n > n_max:
        raise TooManyVerticesError(
            f"{name} has more vertices than the generated code supports; regenerate with "
            "`python -m codegen --n-max N` and rebuild", n_vertices=n, n_max=n_max,
        )
    dst[:n] = arr
    return n


def load_ellipse(dst: Array, e: ArrayLike, name: str) -> None:
    """Copy an ellipse (c_x, c_y, P11, P12, P22) into ``dst`` (the C driver checks P ≻ 0 and finiteness)."""
    arr = real_array(e, name)
    if arr.shape != (5,):
        raise GeometryError(f"{name} must be (c_x, c_y, P11, P12, P22)", shape=arr.shape)
    dst[:] = arr


def load_warm(dst: Array, warm: ArrayLike, name: str = "warm_start") -> None:
    """Copy a warm start (z_x [m], z_y [m], λ ∈ (0, 1)) into ``dst``: exactly three finite reals."""
    try:
        arr = real_array(warm, name)
    except GeometryError as exc:
        raise InvalidParameterError(str(exc)) from None
    if arr.shape != (3,):
        raise InvalidParameterError(f"{name} must be (z_x, z_y, lambda) or a MinScaling result",
                                    shape=arr.shape)
    dst[:] = arr
    if not (np.isfinite(dst).all() and 0.0 < dst[2] < 1.0):
        raise InvalidParameterError(f"{name} must be finite with lambda in (0, 1)", warm_start=dst.tolist())


def load_kkt_point(dst: Array, z: ArrayLike, lam: object) -> None:
    """Copy the KKT point (z [m], λ) of ``kkt_sensitivity`` into ``dst``: z two finite reals, λ in (0, 1)."""
    try:
        arr = real_array(z, "z")
    except GeometryError as exc:
        raise InvalidParameterError(str(exc)) from None
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise InvalidParameterError("z must be two finite coordinates (z_x, z_y)", z=np.asarray(arr).tolist())
    if isinstance(lam, bool) or not isinstance(lam, Real) or not 0.0 < float(lam) < 1.0:
        raise InvalidParameterError("lam must be a real number in (0, 1)", lam=lam)
    dst[:2] = arr
    dst[2] = float(lam)


def raise_status(status: int, shapes: dict[str, int], names: dict[str, str], kappa: object,
                 pair: int | None = None) -> None:
    """Raise the typed error of a negative C status (the contract's BAD_KAPPA, or a code of the SHAPE_A /
    SHAPE_B ranges naming the shape)."""
    from runtime.native.contract import current

    c = current()
    if status == c.status["BAD_KAPPA"]:
        raise InvalidParameterError("kappa must be positive and finite", kappa=kappa)
    which = "A" if status > c.status["SHAPE_B"] else "B"
    where = f"{names.get(which, 'shape')} (shape {which})" if pair is None else \
        f"{names.get(which, 'shape')}[{pair}] (pair {pair}, shape {which})"
    raise c.error(status, where, n_vertices=shapes.get(which))
