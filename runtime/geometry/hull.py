"""2D convex hull and outline of projected vertices (paper section V, text after eq. 35), NumPy reference.

The production path is the C function ``dpcbf_hull2d`` in ``codegen/csrc/hull2d.c``; this module is the
readable reference the tests compare it against, index for index and flag for flag.

Two steps (issue 9, item 1):

1. **Exact hull** (:func:`hull_indices` with ``rel_tol = 0``): Andrew's monotone chain, points sorted
   lexicographically by (x, y, input index), a point kept on a chain only for a strict left turn,
   cross(o, a, b) > 0. Collinear and coincident points are dropped (they lie on the boundary, so the hull
   is unchanged). Every true corner is kept and no interior point is: the only approximation is the rounding
   of one cross product (≈ 1e-16 · side²), so a corner closer than that to the chord of its neighbours may
   be dropped, or a point within that distance inside may be kept.
2. **Outline** (:func:`outline`): the α* solver needs strict corners (edges longer than 1e-9 of the
   diagonal, |sin turn| > 1e-9, see ``check_polygon``). Near-degenerate parts of the exact hull are merged
   by **removing half-planes**, never vertices: the outline is the intersection of a subset of the exact
   hull's edge half-planes, so it always CONTAINS the exact hull. Removing edge line j of the current
   outline replaces its two end vertices by the intersection X of lines j−1 and j+1. An edge line is *weak*
   if its outline edge is not longer than ``rel_tol · diag`` or the turn at either end has
   |sin| ≤ ``rel_tol``; it is *removable* if lines j−1 and j+1 meet on the outer side (the outline stays
   bounded), the outline keeps ≥ 3 edges, and its cost c_j = distance from X to the removed edge segment
   fits the budget. The weakest-cost removable line is removed (ties: lowest position), repeatedly.

   **Bound:** Σ c_j ≤ rel_tol · diag (diag = bounding-box diagonal of the points), hence
   exact hull ⊂ outline ⊂ exact hull ⊕ disc(rel_tol · diag): every point of the outline lies within
   rel_tol · diag of the exact hull (each removal adds a triangle within c_j of the outline before it).
   A weak line that is not removable within the budget is kept (the solver then rejects the polygon with a
   typed DegeneratePolygonError only if it violates its own 1e-9 checks).

Vertices of the outline: vertex j is where edge lines j−1 and j meet. Edge line k of the exact hull is the
line through hull points h[k] and h[k+1]; if lines j−1 and j are consecutive hull edges, vertex j is the hull
point itself (exact, no arithmetic), else it is the intersection of the two lines (:func:`intersect`), and
its gradient is taken through the four points (``codegen/csrc/dp3d.c``).

Piecewise constancy: the exact vertex set changes where three projected points become collinear; the
outline's merge set changes where a weak line's cost crosses the budget or a length/turn crosses
``rel_tol``. Gradients are taken with both held fixed (one-sided at a switch). α* continuity across vertex
set changes is a property of the padding, not of the hull (``codegen/polygon.py``, weighted padding).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from runtime.errors import DegeneratePolygonError, InvalidParameterError, NonFiniteInputError

Array = NDArray[np.float64]

#: Default relative tolerance of the outline merges (and the C default DP_HULL2D_REL_TOL): 10× the solver's
#: own degeneracy checks (1e-9), so that every outline passes them; the enlargement is ≤ 1e-8 · diagonal.
DEFAULT_REL_TOL = 1e-8


def _cross(p: Array, o: int, a: int, b: int) -> float:
    return float((p[a, 0] - p[o, 0]) * (p[b, 1] - p[o, 1]) - (p[a, 1] - p[o, 1]) * (p[b, 0] - p[o, 0]))


def _checked(points: Array) -> Array:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(p)):
        raise NonFiniteInputError("hull input holds NaN or inf", n=p.shape[0])
    return p


def hull_indices(points: Array, rel_tol: float = 0.0) -> NDArray[np.intp]:
    """Indices of the convex hull vertices of 2D points, CCW.

    Parameters
    ----------
    points : (n, 2) array
        Projected points (p'_x, p'_y) [m], any order, duplicates allowed.
    rel_tol : float
        0 (default): the exact hull (module docstring, step 1). > 0: a point is also dropped from a chain
        when cross(o, a, b) ≤ rel_tol · s² (s = larger bounding-box side), which can drop true corners
        (the hull SHRINKS by up to about rel_tol · s): only for noise-tolerant facet finding
        (:mod:`runtime.geometry.polytope`), never for the barrier, which uses :func:`outline`.

    Returns
    -------
    (m,) int array
        m = 0 for no points, 1 if all points coincide, 2 if all are collinear, else the hull size; starting
        at the lexicographically smallest (x, y, index) point.

    Raises
    ------
    NonFiniteInputError
        If a coordinate is NaN or inf.
    """
    p = _checked(points)
    n = p.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    order = [int(i) for i in np.lexsort((np.arange(n), p[:, 1], p[:, 0]))]
    scale = float(max(np.ptp(p[:, 0]), np.ptp(p[:, 1])))
    if scale == 0.0:
        return np.array([order[0]], dtype=np.intp)
    tol = rel_tol * scale * scale

    def chain(seq: list[int]) -> list[int]:
        out: list[int] = []
        for i in seq:
            while len(out) >= 2 and _cross(p, out[-2], out[-1], i) <= tol:
                out.pop()
            out.append(i)
        return out

    return np.array(chain(order)[:-1] + chain(order[::-1])[:-1], dtype=np.intp)


def intersect(p1: Array, p2: Array, p3: Array, p4: Array) -> Array:
    """Intersection of line (p1, p2) with line (p3, p4) [m]; same operations as hull2d.c ``intersect``."""
    d1x, d1y = p2[0] - p1[0], p2[1] - p1[1]
    d2x, d2y = p4[0] - p3[0], p4[1] - p3[1]
    den = d1x * d2y - d1y * d2x
    t = ((p3[0] - p1[0]) * d2y - (p3[1] - p1[1]) * d2x) / den
    return np.array([p1[0] + t * d1x, p1[1] + t * d1y])


class _Outline:
    """Working state of the merge loop: exact hull h, kept edge positions k (edge k = h[k] → h[k+1])."""

    def __init__(self, p: Array, h: list[int]) -> None:
        self.p, self.h, self.kept = p, h, list(range(len(h)))

    def line(self, j: int) -> tuple[Array, Array]:
        m, k = len(self.h), self.kept[j % len(self.kept)]
        return self.p[self.h[k]], self.p[self.h[(k + 1) % m]]

    def vertex(self, j: int) -> Array:
        """Vertex j: where kept lines j−1 and j meet (the hull point if they are consecutive edges)."""
        n, m = len(self.kept), len(self.h)
        k0, k1 = self.kept[(j - 1) % n], self.kept[j % n]
        if (k0 + 1) % m == k1:
            point: Array = self.p[self.h[k1]]
            return point
        return intersect(*self.line(j - 1), *self.line(j))

    def weak(self, j: int, rel_tol: float, diag: float) -> bool:
        v0, v1 = self.vertex(j), self.vertex(j + 1)
        if math.hypot(v1[0] - v0[0], v1[1] - v0[1]) <= rel_tol * diag:
            return True
        here = self.line(j)
        return _flat(self.line(j - 1), here, rel_tol) or _flat(here, self.line(j + 1), rel_tol)

    def cost(self, j: int) -> float:
        """Distance from the merged vertex X(line j−1, line j+1) to edge j, or inf if not removable."""
        (a1, a2), (b1, b2) = self.line(j - 1), self.line(j + 1)
        den = (a2[0] - a1[0]) * (b2[1] - b1[1]) - (a2[1] - a1[1]) * (b2[0] - b1[0])
        if not den > 0.0:  # lines j−1 and j+1 parallel or meeting behind: the outline would be unbounded
            return math.inf
        x = intersect(a1, a2, b1, b2)
        return _segment_distance(x, self.vertex(j), self.vertex(j + 1))


def _flat(la: tuple[Array, Array], lb: tuple[Array, Array], rel_tol: float) -> bool:
    """|sin| of the turn from line la to line lb is ≤ rel_tol."""
    ax, ay = la[1][0] - la[0][0], la[1][1] - la[0][1]
    bx, by = lb[1][0] - lb[0][0], lb[1][1] - lb[0][1]
    return bool(abs(ax * by - ay * bx) <= rel_tol * math.hypot(ax, ay) * math.hypot(bx, by))


def _segment_distance(x: Array, a: Array, b: Array) -> float:
    ex, ey = b[0] - a[0], b[1] - a[1]
    den = ex * ex + ey * ey
    t = ((x[0] - a[0]) * ex + (x[1] - a[1]) * ey) / den if den > 0.0 else 0.0
    t = min(1.0, max(0.0, t))
    return math.hypot(x[0] - a[0] - t * ex, x[1] - a[1] - t * ey)


def outline(
    points: Array, rel_tol: float = DEFAULT_REL_TOL
) -> tuple[NDArray[np.intp], NDArray[np.bool_], Array]:
    """Exact hull, the kept edge half-planes and the outline polygon containing the hull (module docstring).

    Parameters
    ----------
    points : (n, 2) array
        Projected points [m].
    rel_tol : float
        Merge tolerance (≥ 0, dimensionless): weak-edge length rel_tol · diag, weak turn |sin| ≤ rel_tol,
        total enlargement budget rel_tol · diag.

    Returns
    -------
    hull : (m,) int array
        The exact hull (:func:`hull_indices` with rel_tol 0), CCW.
    keep : (m,) bool array
        keep[k]: the half-plane of hull edge k (hull[k] → hull[k+1]) bounds the outline.
    poly : (M, 2) array
        Outline vertices, CCW, M = keep.sum(): vertex j is the start of the j-th kept edge, where its line
        meets the previous kept edge's line (the hull point itself where the two are consecutive hull
        edges); with nothing merged, poly = points[hull]. Empty for m < 3.

    Raises
    ------
    NonFiniteInputError
        If a coordinate is NaN or inf.
    InvalidParameterError
        If rel_tol is negative or not finite.
    """
    if not (isinstance(rel_tol, (int, float)) and math.isfinite(rel_tol) and rel_tol >= 0.0):
        raise InvalidParameterError("rel_tol must be a finite number >= 0", rel_tol=rel_tol)
    p = _checked(points)
    h = [int(i) for i in hull_indices(p)]
    keep = np.zeros(len(h), dtype=bool)
    if len(h) < 3:
        return np.array(h, dtype=np.intp), keep, np.zeros((0, 2))
    diag = float(np.hypot(np.ptp(p[:, 0]), np.ptp(p[:, 1])))
    st = _Outline(p, h)
    budget = rel_tol * diag
    while len(st.kept) > 3:
        best, best_cost = -1, math.inf
        for j in range(len(st.kept)):
            if st.weak(j, rel_tol, diag):
                c = st.cost(j)
                if c < best_cost:
                    best, best_cost = j, c
        if best < 0 or not best_cost <= budget:
            break
        budget -= best_cost
        del st.kept[best]
    keep[st.kept] = True
    poly = np.array([st.vertex(j) for j in range(len(st.kept))])
    return np.array(h, dtype=np.intp), keep, poly


def convex_hull(points: Array, rel_tol: float = DEFAULT_REL_TOL) -> Array:
    """Outline polygon of 2D points (contains their exact hull, see :func:`outline`), (M, 3+) CCW vertices.

    Raises
    ------
    DegeneratePolygonError
        If the points span no area (all coincident or collinear).
    """
    p = _checked(points)
    hull, _, poly = outline(p, rel_tol)
    if hull.size < 3:
        raise DegeneratePolygonError("projected points span no area", n_points=p.shape[0], n_hull=hull.size)
    return poly


def signed_area(poly: Array) -> float:
    """Signed area of a polygon [m²] (positive for CCW, eq. 16)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
