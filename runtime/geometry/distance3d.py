"""Minimum distance d_min between two convex polyhedra by GJK (``coal``), and its rate (paper eqs. 37–38).

``coal`` (the collision library shipped with Pinocchio, in the ``sims`` extra) is imported lazily, when the
first :class:`PairDistance` is built, so the 2D runtime never needs it. Geometry objects, transforms and the
request/result are built once; each call only updates the two poses.

Rate of d_min: for disjoint bodies with witness points w_A, w_B and unit normal n = (w_B − w_A)/d_min, the
envelope theorem gives ḋ_min = ⟨n, ẇ_B − ẇ_A⟩ with the rigid-body velocity of the witness point held fixed
in each body, ẇ = v + ω × (w − r) (v the centroid velocity, ω the world-frame angular velocity). This is
exact wherever the witness points are unique (generic: not face-parallel-to-face) and one-sided otherwise.
At contact or penetration d_min is clamped to 0 and its rate taken as 0.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3

Array = NDArray[np.float64]


def import_coal() -> Any:
    """The ``coal`` module, or an ImportError saying how to install it."""
    try:
        import coal
    except ImportError as exc:  # pragma: no cover - exercised only without coal
        raise ImportError(
            "3D barriers need the GJK library 'coal' (pip install coal, or pip install 'dpcbf[sims]' "
            "which brings it with pin)"
        ) from exc
    return coal


class Distance3D(NamedTuple):
    """GJK result for one pair of poses.

    Attributes
    ----------
    signed : float
        coal's signed distance [m] (negative: penetration depth).
    d_min : float
        max(signed, 0) [m], the d_min of eq. 37.
    point_a, point_b : (3,) arrays
        Witness points on A and B in W [m].
    normal : (3,) array
        Unit normal from A to B in W.
    """

    signed: float
    d_min: float
    point_a: Array
    point_b: Array
    normal: Array


def _geometry(coal: Any, shape: ConvexPolytope) -> Any:
    if shape.box_size is not None:
        return coal.Box(*map(float, shape.box_size))
    pts = coal.StdVec_Vec3s()
    for v in shape.vertices:
        pts.append(np.array(v, dtype=float))
    tris = coal.StdVec_Triangle()
    for a, b, c in shape.triangles:
        tris.append(coal.Triangle(int(a), int(b), int(c)))
    return coal.Convex(pts, tris)


class PairDistance:
    """Repeated GJK distance queries between two fixed shapes at varying poses.

    Parameters
    ----------
    shape_a, shape_b : ConvexPolytope
        Bodies in their centroid frames.
    """

    def __init__(self, shape_a: ConvexPolytope, shape_b: ConvexPolytope) -> None:
        coal = import_coal()
        self._coal = coal
        self._geom_a = _geometry(coal, shape_a)
        self._geom_b = _geometry(coal, shape_b)
        self._tf_a = coal.Transform3s()
        self._tf_b = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()

    def signed_distance(self, pos_a: Array, rot_a: Array, pos_b: Array, rot_b: Array) -> float:
        """coal's signed distance [m] only (the cheapest query; used by eq. 38)."""
        self._tf_a.setTranslation(pos_a)
        self._tf_a.setRotation(rot_a)
        self._tf_b.setTranslation(pos_b)
        self._tf_b.setRotation(rot_b)
        self._res.clear()
        return float(self._coal.distance(self._geom_a, self._tf_a, self._geom_b, self._tf_b, self._req,
                                         self._res))

    def compute(self, pos_a: Array, rot_a: Array, pos_b: Array, rot_b: Array) -> Distance3D:
        """Distance and witness points for poses (r, ᵂR) of A and B (world frame, metres).

        The poses must be finite: a NaN pose leaves coal's internal state poisoned for later calls.
        """
        signed = self.signed_distance(pos_a, rot_a, pos_b, rot_b)
        res = self._res
        return Distance3D(signed, max(signed, 0.0), res.getNearestPoint1(), res.getNearestPoint2(),
                          res.normal)

    def rate(self, dist: Distance3D, v_rel: Array, pos_a: Array, omega_a: ArrayLike | None, pos_b: Array,
             omega_b: ArrayLike | None) -> float:
        """Analytic ḋ_min [m/s] (module docstring); 0 at contact.

        ḋ = ⟨n, (v_B + ω_B × (w_B − r_B)) − (v_A + ω_A × (w_A − r_A))⟩, written with v_rel = v_B − v_A.
        """
        if dist.signed <= 0.0:
            return 0.0
        nx, ny, nz = dist.normal.tolist()
        vx, vy, vz = np.asarray(v_rel, dtype=float).tolist()
        sa = _spin(dist.point_a, pos_a, omega_a)
        sb = _spin(dist.point_b, pos_b, omega_b)
        return float(nx * (vx + sb[0] - sa[0]) + ny * (vy + sb[1] - sa[1]) + nz * (vz + sb[2] - sa[2]))

    def rate_finite_difference(self, pos_a: Array, rot_a: Array, vel_a: Array, omega_a: Array | None,
                               pos_b: Array, rot_b: Array, vel_b: Array, omega_b: Array | None,
                               dt: float) -> tuple[float, float]:
        """(d_min(t), d_min(t + dt)) [m] with both bodies moved rigidly for dt (input to eq. 38)."""
        d0 = max(self.signed_distance(pos_a, rot_a, pos_b, rot_b), 0.0)
        ra, ta = _advance(pos_a, rot_a, vel_a, omega_a, dt)
        rb, tb = _advance(pos_b, rot_b, vel_b, omega_b, dt)
        d1 = max(self.signed_distance(ra, ta, rb, tb), 0.0)
        return d0, d1


def _spin(w: Array, r: Array, omega: ArrayLike | None) -> tuple[float, float, float]:
    """ω × (w − r) in plain floats (3-vectors are faster this way than through NumPy)."""
    if omega is None:
        return 0.0, 0.0, 0.0
    wx, wy, wz = w.tolist()
    rx, ry, rz = np.asarray(r, dtype=float).tolist()
    lx, ly, lz = wx - rx, wy - ry, wz - rz
    ox, oy, oz = np.asarray(omega, dtype=float).tolist()
    return oy * lz - oz * ly, oz * lx - ox * lz, ox * ly - oy * lx


def _advance(r: Array, rot: Array, v: Array, omega: Array | None, dt: float) -> tuple[Array, Array]:
    """Pose after dt of constant twist: r + v dt, exp([ω dt]×) R (world-frame rotation, eq. 46)."""
    r1 = np.asarray(r, dtype=float) + dt * np.asarray(v, dtype=float)
    if omega is None:
        return r1, np.asarray(rot, dtype=float)
    return r1, exp_so3(dt * np.asarray(omega, dtype=float)) @ rot

