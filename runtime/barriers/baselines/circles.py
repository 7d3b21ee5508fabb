"""Circles that contain a planar convex polygon, and the shared state handling of the circle baselines.

Used by the baselines of issue 11 (:mod:`runtime.barriers.baselines.distance_hocbf`,
:mod:`runtime.barriers.baselines.collision_cone`). Conventions as in :mod:`runtime.barriers.cbf2d`: world
frame W, metres, radians; a body's pose is its reference point p (the body-frame origin) and heading θ,
world point w = p + R(θ) o for a body-frame point o.

Containment
-----------
* :func:`bounding_circle`: centred at the body-frame origin, radius max_i |v_i| over the vertices: the disc
  contains every vertex, hence (being convex) the polygon. For the paper's rectangles (centroid at the
  origin) this is the circumscribed circle, radius = half the diagonal.
* :func:`covering_circles` with n circles: the polygon's axis-aligned bounding box [x0, x1] × [y0, y1]
  (body frame) is cut into n equal slabs along x; circle i is centred at slab i's centre and passes through
  its corners. polygon ⊂ box = ∪ slabs ⊂ ∪ circles. n = 1 gives the box's circumscribed circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from runtime.barriers.barrier import Array
from runtime.barriers.cbf2d import pose_distance
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.geometry.distance2d import DistanceResult
from runtime.geometry.polygon import check_polygon
from runtime.geometry.polygon2d import as_ccw
from runtime.solver.inputs import real_array


@dataclass(frozen=True)
class CircleCover:
    """Discs of one radius whose union contains a body (body frame).

    Attributes
    ----------
    offsets : (n, 2) array
        Centres in the body frame [m].
    radius : float
        Common radius [m], > 0.
    """

    offsets: Array
    radius: float


def checked_polygon(vertices: ArrayLike, name: str) -> Array:
    """(N, 2) CCW float64 copy of a convex polygon (typed ``GeometryError`` naming ``name`` otherwise)."""
    return as_ccw(check_polygon(real_array(vertices, name), name=name), name=name)


def bounding_circle(vertices: Array) -> CircleCover:
    """The disc centred at the body-frame origin through the farthest vertex (module docstring)."""
    return CircleCover(np.zeros((1, 2)), float(np.max(np.hypot(vertices[:, 0], vertices[:, 1]))))


def covering_circles(vertices: Array, n: int) -> CircleCover:
    """n ≥ 1 equal discs over slabs of the polygon's bounding box along body x (module docstring).

    Raises
    ------
    InvalidParameterError
        n is not an integer ≥ 1.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidParameterError("circles must be an integer >= 1", circles=n)
    x0, y0 = vertices.min(axis=0)
    x1, y1 = vertices.max(axis=0)
    w = (x1 - x0) / n
    xs = x0 + w * (np.arange(n) + 0.5)
    offsets = np.column_stack((xs, np.full(n, 0.5 * (y0 + y1))))
    return CircleCover(offsets, float(math.hypot(0.5 * w, 0.5 * (y1 - y0))))


def positive(name: str, x: Any) -> float:
    """A finite real > 0 (``InvalidParameterError`` naming ``name`` otherwise)."""
    v = non_negative(name, x)
    if v <= 0.0:
        raise InvalidParameterError(f"{name} must be > 0", **{name: x})
    return v


def non_negative(name: str, x: Any) -> float:
    """A finite real ≥ 0 (``InvalidParameterError`` naming ``name`` otherwise)."""
    if isinstance(x, bool) or not isinstance(x, (int, float, np.floating, np.integer)):
        raise InvalidParameterError(f"{name} must be a real number", **{name: x})
    v = float(x)
    if not (math.isfinite(v) and v >= 0.0):
        raise InvalidParameterError(f"{name} must be finite and >= 0", **{name: x})
    return v


def state(pos_a: Any, heading_a: Any, vel_a: Any, pos_b: Any, heading_b: Any, vel_b: Any,
          rate_b: Any) -> tuple[Array, float, Array, Array, float, Array, float]:
    """The two bodies' states as float arrays and floats, checked finite.

    Raises
    ------
    InvalidParameterError
        A position or velocity is not a 2-vector, or a heading or rate is not a real number.
    NonFiniteInputError
        Any entry is NaN or inf.
    """
    vecs = []
    for name, v in (("pos_a", pos_a), ("vel_a", vel_a), ("pos_b", pos_b), ("vel_b", vel_b)):
        try:
            raw = np.asarray(v)
        except (TypeError, ValueError):  # ragged
            raw = np.zeros(0)
        if raw.dtype.kind not in "fiu" or raw.shape != (2,):
            raise InvalidParameterError(f"{name} must be a 2-vector of real numbers", **{name: v})
        vecs.append(raw.astype(np.float64))
    nums = []
    for name, x in (("heading_a", heading_a), ("heading_b", heading_b), ("heading_rate_b", rate_b)):
        if isinstance(x, (bool, str, bytes, complex)) or getattr(x, "shape", ()) != ():
            raise InvalidParameterError(f"{name} must be a real number", **{name: x})
        try:
            nums.append(float(x))
        except (TypeError, ValueError):
            raise InvalidParameterError(f"{name} must be a real number", **{name: x}) from None
    if not (all(math.isfinite(x) for x in nums) and all(np.isfinite(v).all() for v in vecs)):
        raise NonFiniteInputError("the bodies' states must be finite", pos_a=pos_a, vel_a=vel_a,
                                  pos_b=pos_b, vel_b=vel_b, headings=nums)
    return vecs[0], nums[0], vecs[1], vecs[2], nums[1], vecs[3], nums[2]


class PolygonPair:
    """The exact polygons of both bodies, for d_min (the distance the referee and the records use)."""

    def __init__(self, shape_a: ArrayLike, shape_b: ArrayLike) -> None:
        self.shape_a = checked_polygon(shape_a, "shape_a")
        self.shape_b = checked_polygon(shape_b, "shape_b")
        self._za = self.shape_a.view(np.complex128).ravel().copy()
        self._zb = self.shape_b.view(np.complex128).ravel().copy()

    def distance(self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
                 ) -> DistanceResult:
        """Exact minimum distance of the two polygons at the given poses [m] (NumPy)."""
        return pose_distance(self._za, self._zb, pos_a, heading_a, pos_b, heading_b)
