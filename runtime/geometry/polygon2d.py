"""Small 2D rigid-polygon helpers used by the 2D directional projection CBF (paper section VI-A).

Conventions: vertices are (N, 2) float64 arrays [m], counter-clockwise (CCW) when a winding matters; the body
frame has its origin at the body's reference point (the centroid for the paper's rectangles); heading θ [rad]
rotates the body frame into the world frame W, world vertex w = p + R(θ) v. Validation of convexity and
degeneracy is :mod:`runtime.geometry.polygon`'s job, not this module's.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import GeometryError, NonFiniteInputError, TooManyVerticesError

Array = NDArray[np.float64]


def rectangle(length: float, width: float) -> Array:
    """CCW vertices of a length × width rectangle centred at the origin, length along body x [m].

    The paper's robot and obstacles are 3 m × 2 m with the velocity along the longer side (section VI-A).
    """
    if not (length > 0 and width > 0 and math.isfinite(length) and math.isfinite(width)):
        raise GeometryError("rectangle sides must be positive and finite", length=length, width=width)
    hx, hy = 0.5 * length, 0.5 * width
    return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], dtype=float)


def rotation(heading: float) -> Array:
    """2×2 rotation R(θ) from body to world frame."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c, -s], [s, c]])


def world_vertices(body: Array, position: ArrayLike, heading: float) -> Array:
    """World vertices p + R(θ) v of body-frame vertices ``body`` (N, 2) [m]; keeps the winding."""
    c, s = math.cos(heading), math.sin(heading)
    # body @ Rᵀ, with Rᵀ built inline: cheaper than rotation() for the per-step path.
    out = body @ np.array([[c, s], [-s, c]], dtype=np.float64)
    out += np.asarray(position, dtype=float)
    return out


def signed_area(vertices: Array) -> float:
    """Signed area [m²] by the shoelace formula: positive for CCW."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def as_ccw(vertices: ArrayLike, *, name: str = "vertices") -> Array:
    """(N, 2) C-contiguous float64 copy of ``vertices`` in CCW order (reversed if given clockwise).

    Raises
    ------
    GeometryError
        Wrong shape or zero signed area.
    NonFiniteInputError
        NaN or inf entries.
    """
    v = np.array(vertices, dtype=float, order="C")
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise GeometryError(f"{name} must be an (N, 2) array with N >= 3", shape=v.shape)
    if not np.all(np.isfinite(v)):
        raise NonFiniteInputError(f"{name} hold NaN or inf", vertices=v.tolist())
    area = signed_area(v)
    if area == 0.0:
        raise GeometryError(f"{name} enclose zero area", vertices=v.tolist())
    return v if area > 0 else np.ascontiguousarray(v[::-1])


def pad_vertices(vertices: Array, n_max: int) -> Array:
    """(n_max, 2) copy padded by repeating the last vertex (harmless for min/max projections, eq. 42).

    Raises
    ------
    TooManyVerticesError
        More than ``n_max`` vertices (regenerate with ``python -m codegen --n-max N``).
    """
    n = vertices.shape[0]
    if n > n_max:
        raise TooManyVerticesError(
            "polygon has more vertices than the generated code supports; run `python -m codegen --n-max N`",
            n_vertices=n,
            n_max=n_max,
        )
    out = np.empty((n_max, 2))
    out[:n] = vertices
    out[n:] = vertices[-1]
    return out
