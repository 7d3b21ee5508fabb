"""Convex polyhedra for the 3D directional projection CBF (paper section V).

A :class:`ConvexPolytope` is built from any finite point set: the constructor finds the convex hull itself
(deterministically, without external libraries), keeps only its extreme points, and re-expresses them in a
body frame whose origin is the solid centroid — the reference point r of eq. 33, whose velocity is the body
velocity v. The body frame axes are those of the input.

Hull method: every plane through three input points that has all points on one side (within a relative
tolerance) supports the hull; distinct such planes whose on-plane points span a polygon (≥ 3 strict corners,
found with :func:`runtime.geometry.hull.hull_indices`) are the facets. Coincident points are merged first.
This is
O(n⁴), but every decision is a plain tolerance test (deterministic, no incremental state) and it is fast
for the small vertex sets a CBF uses (n ≤ :data:`MAX_INPUT_POINTS`; 8 points take < 1 ms, 64 about 1 s).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import DegeneratePolygonError, GeometryError, NonFiniteInputError, TooManyVerticesError
from runtime.geometry.hull import hull_indices

Array = NDArray[np.float64]

#: Largest input point count accepted by the brute-force facet search.
MAX_INPUT_POINTS = 64
#: Largest |coordinate| [m] accepted: squares of differences must stay finite in double precision.
MAX_COORDINATE = 1e150
#: Relative tolerance of the facet search (distances against tol · bounding-box diagonal).
REL_TOL = 1e-9
#: Facet corner search: on-plane points within this relative cross-product tolerance of a chord are not
#: corners (coplanarity is only known to REL_TOL, so the exact 2D hull would keep noise as corners).
HULL_NOISE_TOL = 1e-8


@dataclass(frozen=True, eq=False)  # identity semantics: array fields make == ambiguous
class ConvexPolytope:
    """A convex polyhedron in its body frame (origin at the solid centroid).

    Attributes
    ----------
    vertices : (K, 3) array
        Extreme points in the body frame [m], in input order.
    faces : tuple of int arrays
        Vertex indices of each facet, counter-clockwise seen from outside.
    normals : (F, 3) array
        Outward unit facet normals (body frame).
    offsets : (F,) array
        Facet offsets [m]: the body is {x : normals @ x ≤ offsets}; all > 0 (centroid inside).
    volume : float
        Volume [m³].
    origin_in_input : (3,) array
        The centroid in the frame of the input points [m] (body frame = input frame shifted by this).
    box_size : (3,) array or None
        Full side lengths [m] if built by :meth:`box` (lets the GJK stage use an exact box primitive).
    """

    vertices: Array
    faces: tuple[NDArray[np.intp], ...]
    normals: Array
    offsets: Array
    volume: float
    origin_in_input: Array
    box_size: Array | None = None

    @classmethod
    def from_points(cls, points: ArrayLike) -> ConvexPolytope:
        """Convex hull of a point set, recentred at its solid centroid.

        Parameters
        ----------
        points : (n, 3) array-like
            Points [m] in any frame; interior, repeated and non-extreme boundary points are allowed.

        Raises
        ------
        NonFiniteInputError, TooManyVerticesError, DegeneratePolygonError
            For NaN/inf, more than :data:`MAX_INPUT_POINTS` points, or points spanning no volume.
        """
        p = _real_points(points)
        if p.ndim != 2 or p.shape[1] != 3:
            raise GeometryError("points must be an (n, 3) array", shape=p.shape)
        if not np.all(np.isfinite(p)):
            raise NonFiniteInputError("polytope points hold NaN or inf", n=p.shape[0])
        big = float(np.max(np.abs(p))) if p.size else 0.0
        if big > MAX_COORDINATE:
            raise GeometryError(f"points must lie within {MAX_COORDINATE:g} m of the origin (squared "
                                "distances of the facet search would overflow)", max_abs=big)
        if p.shape[0] > MAX_INPUT_POINTS:
            raise TooManyVerticesError(
                "too many points for the facet search; pass the polytope's vertices only",
                n=p.shape[0], max=MAX_INPUT_POINTS,
            )
        keep, faces_in, normals, offsets = _facets(p)
        verts = p[keep]
        remap = {int(old): new for new, old in enumerate(keep)}
        faces = tuple(np.array([remap[int(i)] for i in f], dtype=np.intp) for f in faces_in)
        volume, centroid = _volume_centroid(verts, faces)
        return cls(
            vertices=verts - centroid,
            faces=faces,
            normals=normals,
            offsets=offsets - normals @ centroid,
            volume=volume,
            origin_in_input=centroid,
        )

    @classmethod
    def box(cls, lx: float, ly: float, lz: float) -> ConvexPolytope:
        """Cuboid with full side lengths (lx, ly, lz) [m] along the body axes, centred at the origin."""
        if not all(isinstance(s, (int, float, np.integer, np.floating)) and not isinstance(s, bool)
                   for s in (lx, ly, lz)):
            raise GeometryError("box side lengths must be real numbers", size=[lx, ly, lz])
        size = np.array([lx, ly, lz], dtype=float)
        if not (np.all(np.isfinite(size)) and np.all(size > 0)):
            raise GeometryError("box side lengths must be positive and finite", size=size.tolist())
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size / 2
        poly = cls.from_points(corners)
        return cls(poly.vertices, poly.faces, poly.normals, poly.offsets, poly.volume,
                   poly.origin_in_input, box_size=size)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def triangles(self) -> NDArray[np.intp]:
        """(T, 3) fan triangulation of the facets, outward (counter-clockwise) orientation."""
        tris = [(f[0], f[i], f[i + 1]) for f in self.faces for i in range(1, len(f) - 1)]
        return np.array(tris, dtype=np.intp)

    def max_outline_vertices(self) -> int:
        """Largest vertex count of the outline (projected hull) over all projection directions.

        The outline along u is the cycle of edges whose two facets face opposite ways, sign(n₁·u) ≠
        sign(n₂·u); its count is constant on each cell of the arrangement of the great circles n_f·u = 0.
        Every cell has a corner ±(n_i × n_j) and is one of the four quadrants there, so the directions
        ±(n_i × n_j) + ε(±n_i ± n_j) visit every cell. Used to reject, at construction, shapes whose
        outline the α* solver (at most n_max vertices per polygon) could not take (issue 10.8).
        """
        edges: dict[tuple[int, int], list[int]] = {}
        for fi, f in enumerate(self.faces):
            for a, b in zip(f.tolist(), np.roll(f, -1).tolist(), strict=True):
                edges.setdefault((min(a, b), max(a, b)), []).append(fi)
        pairs = np.array([fs for fs in edges.values() if len(fs) == 2], dtype=np.intp)
        n = self.normals
        i, j = np.triu_indices(n.shape[0], k=1)
        c = np.cross(n[i], n[j])
        norm = np.linalg.norm(c, axis=1)
        ok = norm > 1e-9
        c, ni, nj = c[ok] / norm[ok, None], n[i[ok]], n[j[ok]]
        eps = 1e-7
        dirs = [sc * c + eps * (s1 * ni + s2 * nj) for sc in (1.0, -1.0) for s1 in (1.0, -1.0)
                for s2 in (1.0, -1.0)]
        side = np.sign(np.concatenate(dirs) @ n.T)
        return int(np.max(np.sum(side[:, pairs[:, 0]] * side[:, pairs[:, 1]] < 0, axis=1)))

    def world_vertices(self, position: ArrayLike, rotation: ArrayLike) -> Array:
        """Vertices in W, p_k = r + R q_k [m], for pose (r, ᵂR_body)."""
        rot = np.asarray(rotation, dtype=np.float64)
        return np.asarray(position, dtype=np.float64) + self.vertices @ rot.T

    def contains(self, points_body: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether body-frame points lie in the polytope (within ``tol`` [m] of every facet)."""
        q = np.atleast_2d(np.asarray(points_body, dtype=float))
        # q has ndim ≥ 2, so the reduction is always an array; asarray returns it unchanged (no copy).
        return np.asarray(np.all(q @ self.normals.T <= self.offsets + tol, axis=1), dtype=np.bool_)


def _real_points(points: ArrayLike) -> Array:
    """``points`` as a float array; strings, ragged, complex or object input is a GeometryError (issue 10)."""
    try:
        arr = np.asarray(points)
    except (TypeError, ValueError):
        raise GeometryError("points must be a rectangular (n, 3) array of real numbers") from None
    if arr.dtype.kind not in "fiu":
        raise GeometryError("points must hold real numbers", dtype=str(arr.dtype))
    return arr.astype(float)


def _facets(p: Array) -> tuple[NDArray[np.intp], list[NDArray[np.intp]], Array, Array]:
    """Extreme point indices, facets (input indices, CCW from outside), normals and offsets of hull(p)."""
    n = p.shape[0]
    diag = float(np.linalg.norm(np.ptp(p, axis=0))) if n else 0.0
    if n < 4 or diag == 0.0:
        raise DegeneratePolygonError("need at least 4 points spanning a volume", n=n)
    tol = REL_TOL * diag
    # Merge coincident points first (keep the lowest index): facets must agree on which copy is a vertex.
    first = [i for i in range(n) if not np.any(np.linalg.norm(p[:i] - p[i], axis=1) <= tol)]
    if len(first) < n:
        keep_u, faces_u, normals_u, offsets_u = _facets(p[first])
        idx = np.array(first, dtype=np.intp)
        return idx[keep_u], [idx[f] for f in faces_u], normals_u, offsets_u
    tri = np.array(list(combinations(range(n), 3)), dtype=np.intp)
    cr = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    norm = np.linalg.norm(cr, axis=1)
    ok = norm > tol * diag
    tri, cr, norm = tri[ok], cr[ok], norm[ok]
    nrm = cr / norm[:, None]
    dist = p @ nrm.T - np.sum(nrm * p[tri[:, 0]], axis=1)  # (n, T) signed distances to each plane
    planes: list[tuple[Array, float]] = []
    for t in range(nrm.shape[0]):
        for sign in (1.0, -1.0):
            if np.all(sign * dist[:, t] <= tol):
                u = sign * nrm[t]
                d = float(u @ p[tri[t, 0]])
                if not any(u @ v > 1 - 1e-9 and abs(d - e) <= tol for v, e in planes):
                    planes.append((u, d))
    faces: list[NDArray[np.intp]] = []
    normals: list[Array] = []
    offsets: list[float] = []
    for u, d in planes:
        on = np.flatnonzero(np.abs(p @ u - d) <= tol)
        e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)  # (e1, e2, u) right-handed: CCW in (e1, e2) is CCW seen from outside
        corners = hull_indices(p[on] @ np.stack([e1, e2], axis=1), rel_tol=HULL_NOISE_TOL)
        if corners.size >= 3:
            faces.append(on[corners])
            normals.append(u)
            offsets.append(d)
    if len(faces) < 4:
        raise DegeneratePolygonError("points span no volume (all coplanar within tolerance)", n=n)
    keep = np.unique(np.concatenate(faces))
    return keep, faces, np.array(normals), np.array(offsets)


def _volume_centroid(v: Array, faces: tuple[NDArray[np.intp], ...]) -> tuple[float, Array]:
    """Volume and solid centroid by the divergence theorem over fan tetrahedra about the vertex mean."""
    o = v.mean(axis=0)
    vol = 0.0
    mom = np.zeros(3)
    for f in faces:
        for i in range(1, len(f) - 1):
            a, b, c = v[f[0]] - o, v[f[i]] - o, v[f[i + 1]] - o
            dv = float(a @ np.cross(b, c)) / 6.0
            vol += dv
            mom += dv * (a + b + c) / 4.0
    if not vol > 0:
        raise DegeneratePolygonError("polytope has no volume", volume=vol)
    return vol, o + mom / vol
