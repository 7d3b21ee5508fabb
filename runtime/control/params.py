"""Validation of the CBF-QP controller's parameters: each bad value raises
:class:`~runtime.errors.InvalidParameterError` naming the argument (never a raw NumPy or OSQP error)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from runtime.barriers.barrier import Array
from runtime.errors import InvalidParameterError

#: Largest |input bound| accepted. OSQP treats ±1e30 as infinite, and rows whose normalised bound lies beyond
#: BOUND_LIMIT (far outside any input in the box, see :mod:`runtime.control.problem`) are clamped to it.
BOX_LIMIT = 1e15


def vector(name: str, value: Any, length: int | None = None) -> Array:
    """``value`` as a 1-D float array (of ``length`` entries if given)."""
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(f"{name} must be a vector of numbers", **{name: value}) from exc
    if out.ndim != 1 or (length is not None and out.size != length):
        want = f"length {length}" if length is not None else "a 1-D vector"
        raise InvalidParameterError(f"{name} must be {want}", **{name: value, "shape": out.shape})
    return out


def input_bounds(u_min: Any, u_max: Any) -> tuple[Array, Array]:
    """The box u_min ≤ u ≤ u_max: equal non-zero lengths, finite, |bound| ≤ :data:`BOX_LIMIT`,
    u_min ≤ u_max."""
    lo, hi = vector("u_min", u_min), vector("u_max", u_max)
    if lo.size == 0 or hi.size != lo.size:
        raise InvalidParameterError("u_min and u_max need one equal non-zero length", u_min=lo.size,
                                    u_max=hi.size)
    for name, v in (("u_min", lo), ("u_max", hi)):
        if not (np.all(np.isfinite(v)) and np.all(np.abs(v) <= BOX_LIMIT)):
            raise InvalidParameterError(f"{name} must be finite and at most {BOX_LIMIT:g} in magnitude "
                                        "(the braking and relaxed links rely on a bounded box)",
                                        **{name: v.tolist()})
    if np.any(lo > hi):
        raise InvalidParameterError("u_min must not exceed u_max", u_min=lo.tolist(), u_max=hi.tolist())
    return lo, hi


def weight_matrix(weights: Sequence[float] | Array | None, m: int) -> Array:
    """W of ‖u − u_ref‖²_W: identity for None, a positive finite diagonal, or a symmetric positive definite
    (m, m) matrix."""
    if weights is None:
        return np.eye(m)
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError("weights must be numbers", weights=weights) from exc
    if w.ndim == 1:
        if w.shape != (m,) or not np.all(np.isfinite(w)) or not np.all(w > 0):
            raise InvalidParameterError(f"weights as a vector must be {m} positive finite numbers",
                                        weights=w.tolist())
        diag: Array = np.diag(w)
        return diag
    if w.shape != (m, m) or not np.all(np.isfinite(w)):
        raise InvalidParameterError(f"weights must be a length-{m} vector or a finite {m}x{m} matrix",
                                    shape=w.shape)
    if not np.allclose(w, w.T, rtol=1e-12, atol=1e-12 * float(np.abs(w).max())):
        raise InvalidParameterError("weights must be symmetric", weights=w.tolist())
    sym: Array = 0.5 * (w + w.T)  # exactly symmetric (P and q of the QP are built from it)
    if np.linalg.eigvalsh(sym).min() <= 0:
        raise InvalidParameterError("weights must be positive definite", weights=sym.tolist())
    return sym


def positive_int(name: str, value: Any) -> int:
    """``value`` as an int ≥ 1 (an integral number, not a bool)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise InvalidParameterError(f"{name} must be an integer >= 1", **{name: value})
    return int(value)


def non_negative(name: str, value: Any) -> float:
    """``value`` as a finite float ≥ 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            math.isfinite(float(value)) and float(value) >= 0.0):
        raise InvalidParameterError(f"{name} must be a finite number >= 0", **{name: value})
    return float(value)
