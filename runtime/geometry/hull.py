"""2D convex hull of projected vertices (paper section V, text after eq. 35), NumPy reference.

The production path is the C function ``dpcbf_hull2d`` in ``codegen/csrc/hull2d.c``; this module is the
readable reference the tests compare it against, index for index.

Algorithm: Andrew's monotone chain.
- Points are sorted lexicographically by (x, y, input index), so ties (coincident points) resolve
  deterministically towards the lower index first.
- A point is kept on a chain only for a strict left turn: cross(o, a, b) > rel_tol · s², s = the larger
  side of the bounding box. Collinear points, points within the tolerance of an edge and coincident points
  are dropped.
- The chains cannot test the two junction vertices, so a cyclic pass then drops, one at a time, the first
  vertex whose incoming edge is shorter than rel_tol · (bounding-box diagonal) or whose turn has
  |sin| ≤ rel_tol. Every returned vertex is a strict corner by the same criteria (with a 10× margin) that
  the α* solver's polygon check applies, so a hull never fails that check.
- Output: indices into the input, counter-clockwise, starting at the lexicographically smallest point (or at
  its successor if the cyclic pass dropped it).

Piecewise constancy: which vertices form the hull changes only where three projected points become collinear
(within tol). Between such events the index set is constant and the hull vertices are smooth functions of the
state, so gradients of α* are taken with the hull held fixed. At an event α* itself may jump by at most the
LogSumExp offset ln(N)/κ (both hulls describe the same polygon and eqs. 21–22 bound each padded set between
the polygon scaled by α and by α + ln(N)/κ); gradients there are one-sided.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from runtime.errors import DegeneratePolygonError, NonFiniteInputError

Array = NDArray[np.float64]

#: Default relative tolerance; the C default DPCBF_HULL2D_REL_TOL is the same.
DEFAULT_REL_TOL = 1e-8


def _cross(p: Array, o: int, a: int, b: int) -> float:
    return float((p[a, 0] - p[o, 0]) * (p[b, 1] - p[o, 1]) - (p[a, 1] - p[o, 1]) * (p[b, 0] - p[o, 0]))


def hull_indices(points: Array, rel_tol: float = DEFAULT_REL_TOL) -> NDArray[np.intp]:
    """Indices of the convex hull vertices of 2D points, CCW, strict corners only.

    Parameters
    ----------
    points : (n, 2) array
        Projected points (p'_x, p'_y) [m], any order, duplicates allowed.
    rel_tol : float
        Relative tolerance (dimensionless): chain area test against rel_tol · side², then the cyclic pass
        (edge length against rel_tol · diagonal, |sin turn| against rel_tol); see the module docstring.

    Returns
    -------
    (m,) int array
        m = 0 for no points, 1 if all points coincide, 2 if all are collinear, else the hull size.

    Raises
    ------
    NonFiniteInputError
        If a coordinate is NaN or inf.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = p.shape[0]
    if not np.all(np.isfinite(p)):
        raise NonFiniteInputError("hull input holds NaN or inf", n=n)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    order = [int(i) for i in np.lexsort((np.arange(n), p[:, 1], p[:, 0]))]
    scale = float(max(np.ptp(p[:, 0]), np.ptp(p[:, 1])))
    if scale == 0.0:
        return np.array([order[0]], dtype=np.intp)
    tol = rel_tol * scale * scale  # chain test: cross ≤ tol means no strict left turn

    def chain(seq: list[int]) -> list[int]:
        out: list[int] = []
        for i in seq:
            while len(out) >= 2 and _cross(p, out[-2], out[-1], i) <= tol:
                out.pop()
            out.append(i)
        return out

    hull = chain(order)[:-1] + chain(order[::-1])[:-1]
    diag = float(np.hypot(np.ptp(p[:, 0]), np.ptp(p[:, 1])))
    while len(hull) >= 3:
        weak = _first_weak(p, hull, rel_tol, diag)
        if weak < 0:
            break
        del hull[weak]
    return np.array(hull, dtype=np.intp)


def _first_weak(p: Array, h: list[int], rel_tol: float, diag: float) -> int:
    """First vertex of the cyclic polygon h that nearly duplicates its predecessor or barely turns, or −1."""
    m = len(h)
    for k in range(m):
        o, a, b = h[k - 1], h[k], h[(k + 1) % m]
        l0 = float(np.hypot(*(p[a] - p[o])))
        l1 = float(np.hypot(*(p[b] - p[a])))
        if l0 <= rel_tol * diag or _cross(p, o, a, b) <= rel_tol * l0 * l1:
            return k
    return -1


def convex_hull(points: Array, rel_tol: float = DEFAULT_REL_TOL) -> Array:
    """Hull polygon of 2D points as a (m, 2) CCW vertex array with m ≥ 3.

    Raises
    ------
    DegeneratePolygonError
        If the points span no area (all coincident or collinear within tolerance).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    idx = hull_indices(p, rel_tol)
    if idx.size < 3:
        raise DegeneratePolygonError("projected points span no area", n_points=p.shape[0], n_hull=idx.size)
    return p[idx]


def signed_area(poly: Array) -> float:
    """Signed area of a polygon [m²] (positive for CCW, eq. 16)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
