"""Exact minimum distance between two convex polygons, with witness points (d_min of eq. 37).

Pure NumPy, one vectorised pass over all (edge, vertex) pairs; it runs every control step.

Method
------
Points are handled as complex numbers z = x + iy. For an edge e = z_{i+1} − z_i and a vertex q of the other
polygon, u = (q − z_i) / e gives in one complex division both the edge parameter t = Re u of the projection
of q and the side of q: sign Im u = sign cross(e, q − z_i) (> 0: left of the edge, the inside of a CCW
polygon).

* Overlap (separating axis theorem): two convex polygons are disjoint iff some edge has every vertex of the
  other polygon strictly on its outer side, i.e. max_q Im u < 0 for that edge.
* Distance: the minimum distance between two disjoint convex polygons is attained between a vertex of one and
  an edge of the other, so d = min over pairs of |u − clip(t, 0, 1)|·|e|.

Conventions: world frame W, metres. Inputs are (N, 2) float64 vertex arrays, convex and CCW, without
repeated vertices (the padded copies used by the generated code must not be passed here).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.geometry.polygon2d import as_ccw

Array = NDArray[np.float64]


class DistanceResult(NamedTuple):
    """Minimum distance between polygons A and B.

    Attributes
    ----------
    distance : float
        d_min ≥ 0 [m]; 0 when the polygons overlap or touch.
    point_a, point_b : (2,) arrays
        Witness points on A and B in W [m], |point_b − point_a| = distance. Both zero when overlapping.
    overlapping : bool
        The closed polygons intersect (touching counts).
    """

    distance: float
    point_a: Array
    point_b: Array
    overlapping: bool


class _Tables(NamedTuple):
    nxt: NDArray[np.intp]  # next vertex of the same polygon, into the stacked vertices
    seg: NDArray[np.intp]  # edge start of each (edge, vertex) pair
    pt: NDArray[np.intp]  # vertex of each pair
    starts: NDArray[np.intp]  # first pair of each edge (for reduceat)
    n_first: int  # pairs (edge of A, vertex of B) come first


_TABLES: dict[tuple[int, int], _Tables] = {}


def _tables(na: int, nb: int) -> _Tables:
    key = (na, nb)
    tab = _TABLES.get(key)
    if tab is None:
        ia, ib = np.arange(na), na + np.arange(nb)
        nxt = np.concatenate((np.roll(ia, -1), np.roll(ib, -1)))
        seg = np.concatenate((np.repeat(ia, nb), np.repeat(ib, na)))
        pt = np.concatenate((np.tile(ib, na), np.tile(ia, nb)))
        starts = np.concatenate((np.arange(na) * nb, na * nb + np.arange(nb) * na))
        tab = _Tables(nxt, seg, pt, starts, na * nb)
        _TABLES[key] = tab
    return tab


_ZERO = np.zeros(2)


def polygon_distance(a: Array, b: Array) -> DistanceResult:
    """Minimum distance and witness points between convex CCW polygons ``a`` (N_A, 2) and ``b`` (N_B, 2) [m].

    See the module docstring for the method. The arrays are not validated (this is the per-step path);
    validate shapes once, e.g. with :func:`runtime.geometry.polygon2d.as_ccw`.
    """
    return stacked_distance(np.concatenate((a, b)).view(np.complex128).ravel(), a.shape[0])


def stacked_distance(z: NDArray[np.complex128], na: int) -> DistanceResult:
    """:func:`polygon_distance` on complex vertices x + iy: A's N_A vertices, then B's (both CCW)."""
    tab = _tables(na, z.shape[0] - na)
    e = z[tab.nxt] - z
    zs = z[tab.seg]
    es = e[tab.seg]
    u = (z[tab.pt] - zs) / es
    if np.maximum.reduceat(u.imag, tab.starts).min() >= 0.0:  # no edge separates: overlap (SAT)
        return DistanceResult(0.0, _ZERO.copy(), _ZERO.copy(), True)
    t = np.minimum(np.maximum(u.real, 0.0), 1.0)  # clip to the edge; np.clip is ~2x slower here
    dist = np.abs(u - t) * np.abs(es)  # |q − closest point| = |u − t|·|e|
    k = int(dist.argmin())
    on_edge = zs[k] + t[k] * es[k]
    vertex = z[tab.pt[k]]
    if k < tab.n_first:  # edge of A, vertex of B
        pa, pb = on_edge, vertex
    else:
        pa, pb = vertex, on_edge
    return DistanceResult(
        float(dist[k]), np.array((pa.real, pa.imag)), np.array((pb.real, pb.imag)), False
    )


def distance_rate(
    res: DistanceResult,
    pos_a: ArrayLike,
    vel_a: ArrayLike,
    heading_rate_a: float,
    pos_b: ArrayLike,
    vel_b: ArrayLike,
    heading_rate_b: float,
) -> float:
    """ḋ_min [m/s] from the witness points and rigid-body motion of both polygons.

    Each witness point moves with its body, ẇ = v + ω × (w − p) = v + ω·perp(w − p) (2D, ω the heading rate
    [rad/s], perp(x, y) = (−y, x)); then ḋ = ⟨(w_B − w_A)/d, ẇ_B − ẇ_A⟩. This is the exact derivative where
    the witness pair is unique (vertex–edge or vertex–vertex); for parallel edges in contact only translation
    is differentiable and the value is one one-sided rate. Returns 0 when the polygons overlap (d_min is then
    clamped at 0, so α0 = 1 + δ is flat).
    """
    if res.overlapping or res.distance <= 0.0:
        return 0.0
    ra, rb = np.asarray(pos_a, dtype=np.float64), np.asarray(pos_b, dtype=np.float64)
    va, vb = np.asarray(vel_a, dtype=np.float64), np.asarray(vel_b, dtype=np.float64)
    ax, ay = res.point_a[0] - ra[0], res.point_a[1] - ra[1]
    bx, by = res.point_b[0] - rb[0], res.point_b[1] - rb[1]
    dvx = (vb[0] - heading_rate_b * by) - (va[0] - heading_rate_a * ay)
    dvy = (vb[1] + heading_rate_b * bx) - (va[1] + heading_rate_a * ax)
    nx = res.point_b[0] - res.point_a[0]
    ny = res.point_b[1] - res.point_a[1]
    return float((nx * dvx + ny * dvy) / res.distance)


def polygon_distance_checked(a: ArrayLike, b: ArrayLike) -> DistanceResult:
    """:func:`polygon_distance` for arbitrary input: converts to CCW float64 first (slower, convenience)."""
    return polygon_distance(as_ccw(a, name="a"), as_ccw(b, name="b"))


__all__ = [
    "DistanceResult", "distance_rate", "polygon_distance", "polygon_distance_checked", "stacked_distance",
]  # fmt: skip
