"""2D convex hull of projected vertices: C (codegen/csrc/hull2d.c) against the NumPy reference."""

from __future__ import annotations

import ctypes as C
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime.errors import DegeneratePolygonError, InvalidParameterError, NonFiniteInputError
from runtime.geometry.hull import DEFAULT_REL_TOL, convex_hull, hull_indices, outline, signed_area
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3, project_points, projection_rotation
from runtime.native.contract import current

CSRC = Path(__file__).resolve().parent.parent / "codegen" / "csrc"


@pytest.fixture(scope="module")
def c_hull(tmp_path_factory):
    """hull2d.c compiled on its own (warnings are errors) against the generated headers, as the build does."""
    cc = shutil.which("gcc") or shutil.which("cc")
    assert cc is not None, "a C compiler is required (the build step needs one too)"
    d = tmp_path_factory.mktemp("hull2d")
    lib = d / "libhull2d.so"
    cmd = [cc, "-O3", "-fPIC", "-shared", "-std=c99", "-Wall", "-Wextra", "-Werror", str(CSRC / "hull2d.c"),
           "-I", str(CSRC.parent.parent / "generated"), "-I", str(CSRC), "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    fn = C.CDLL(str(lib)).dpcbf_hull2d
    fn.restype = C.c_int
    fn.argtypes = [C.c_void_p, C.c_int, C.c_double, C.c_void_p, C.c_void_p]

    def call(points: np.ndarray, rel_tol: float = DEFAULT_REL_TOL, with_keep: bool = False):
        p = np.ascontiguousarray(points, dtype=np.float64)
        idx = np.full(max(p.shape[0], 1), -7, dtype=np.int32)
        keep = np.full(max(p.shape[0], 1), -7, dtype=np.int32)
        m = fn(p.ctypes.data, p.shape[0], rel_tol, idx.ctypes.data, keep.ctypes.data)
        if with_keep:
            return m, idx[: max(m, 0)], keep[: max(m, 0)].astype(bool)
        return m, idx[: max(m, 0)]

    return call


def _point_sets(seed: int = 0):
    rng = np.random.default_rng(seed)
    for n in (1, 2, 3, 4, 5, 8, 16, 40):
        yield rng.normal(size=(n, 2))
    for _ in range(200):  # integer grids: many collinear and coincident points
        yield rng.integers(-2, 3, size=(int(rng.integers(3, 30)), 2)).astype(float)
    for _ in range(100):  # random polygons with duplicated vertices and points on edges, far from the origin
        ang = np.sort(rng.uniform(0, 2 * np.pi, size=int(rng.integers(3, 9))))
        v = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.01, 100.0) + rng.uniform(-1e3, 1e3, size=2)
        j = rng.integers(0, len(v), size=5)
        t = rng.uniform(size=(5, 1))
        on_edges = v[j] * t + np.roll(v, -1, axis=0)[j] * (1 - t)
        yield rng.permutation(np.vstack([v, v[:2], on_edges]))
    yield np.zeros((6, 2))  # all coincident
    yield np.c_[np.linspace(0, 1, 7), 2 * np.linspace(0, 1, 7)]  # all collinear


def _silhouettes(rng: np.random.Generator, count: int):
    """Projected vertex sets of boxes and random polytopes, many along near-degenerate directions: a face
    almost parallel to the projection direction (tilt 1e-12 ... 1e-2 rad), where corners nearly merge."""
    shapes = [ConvexPolytope.box(0.16, 0.08, 0.06), ConvexPolytope.box(0.12, 0.12, 0.12)]
    shapes += [ConvexPolytope.from_points(rng.normal(size=(int(rng.integers(5, 12)), 3)) * 0.1)
               for _ in range(6)]
    for i in range(count):
        shape = shapes[i % len(shapes)]
        rot = exp_so3(rng.normal(size=3)) if i % 3 else np.eye(3)
        pos = rng.uniform(-2.0, 2.0, size=3)
        if i % 4 == 3:  # generic direction
            u = rng.normal(size=3)
        else:  # in the plane of a face, tilted out of it by a tiny angle
            f = int(rng.integers(len(shape.faces)))
            nrm = rot @ shape.normals[f]
            t = np.cross(nrm, rng.normal(size=3))
            t /= np.linalg.norm(t)
            u = t + nrm * 10.0 ** rng.uniform(-12, -2) * rng.choice([-1.0, 1.0])
        yield project_points(shape.world_vertices(pos, rot), projection_rotation(u))


def test_c_matches_reference_index_for_index(c_hull):
    """Exact hull indices and the outline's kept edges agree between C and NumPy, for several tolerances."""
    count = 0
    for p in list(_point_sets()) + list(_silhouettes(np.random.default_rng(11), 150)):
        for tol in (0.0, DEFAULT_REL_TOL, 5e-3):
            m, idx, keep = c_hull(p, tol, with_keep=True)
            ref, ref_keep, _ = outline(p, tol)
            assert m == ref.size
            np.testing.assert_array_equal(idx, ref)
            if m >= 3:
                np.testing.assert_array_equal(keep, ref_keep)
            count += 1
    assert count > 1000


def test_degenerate_counts(c_hull):
    assert c_hull(np.zeros((6, 2)))[0] == 1
    assert c_hull(np.c_[np.linspace(0, 1, 7), 2 * np.linspace(0, 1, 7)])[0] == 2
    assert hull_indices(np.zeros((0, 2))).size == 0
    with pytest.raises(DegeneratePolygonError):
        convex_hull(np.c_[np.arange(4.0), np.arange(4.0)])


def test_c_error_codes(c_hull):
    codes = current().status
    assert c_hull(np.zeros((0, 2)))[0] == codes["HULL2D_BAD_COUNT"]
    assert c_hull(np.zeros((257, 2)))[0] == codes["HULL2D_BAD_COUNT"]
    p = np.random.default_rng(1).normal(size=(5, 2))
    p[3, 1] = np.nan
    assert c_hull(p)[0] == codes["HULL2D_NONFINITE"]
    with pytest.raises(NonFiniteInputError):
        hull_indices(p)
    q = np.random.default_rng(1).normal(size=(5, 2))
    for bad in (-1e-3, np.nan, np.inf):
        assert c_hull(q, bad)[0] == codes["HULL2D_BAD_TOL"]
        with pytest.raises(InvalidParameterError, match="rel_tol"):
            outline(q, bad)


def _strictly_convex_ccw(poly: np.ndarray, rel_tol: float) -> bool:
    e0 = poly - np.roll(poly, 1, axis=0)
    e1 = np.roll(poly, -1, axis=0) - poly
    cr = e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0]
    return bool(np.all(cr > rel_tol * np.linalg.norm(e0, axis=1) * np.linalg.norm(e1, axis=1)))


def _outside(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Largest distance [m] of each point outside the CCW polygon's edge lines (≤ 0: inside or on it)."""
    e = np.roll(poly, -1, axis=0) - poly
    n = np.c_[e[:, 1], -e[:, 0]] / np.linalg.norm(e, axis=1)[:, None]  # outward unit normals
    return np.max(np.einsum("pkd,kd->pk", pts[:, None, :] - poly[None], n), axis=1)


def test_outline_is_strictly_convex_ccw_and_contains_all_points():
    for p in _point_sets(seed=2):
        for tol in (DEFAULT_REL_TOL, 5e-3):
            idx, keep, poly = outline(p, tol)
            if idx.size < 3:
                continue
            assert signed_area(poly) > 0
            assert poly.shape[0] == keep.sum()
            diag = float(np.hypot(*np.ptp(p, axis=0)))
            # The solver's own checks (check_polygon: 1e-9) pass with the default tolerance's 10x margin.
            assert _strictly_convex_ccw(poly, 1e-9)
            assert np.all(np.linalg.norm(poly - np.roll(poly, 1, axis=0), axis=1) > 1e-9 * diag)
            assert len(set(idx.tolist())) == idx.size
            # Every input point is inside or on the outline (up to rounding): containment, never a shrink.
            assert np.all(_outside(poly, p) <= 1e-12 * diag)


def test_outline_contains_the_exact_hull_within_the_stated_bound():
    """Random polytopes and poses incl. near-degenerate faces (issue 9.1), against shapely's hull (GEOS):
    the exact hull keeps every true corner and no interior point; the outline contains every point and lies
    within rel_tol · diag of the true hull (the bound of runtime/geometry/hull.py)."""
    import shapely
    rng = np.random.default_rng(12)
    merged = checked = 0
    worst_out = worst_enlarge = 0.0
    for p in _silhouettes(rng, 1200):
        diag = float(np.hypot(*np.ptp(p, axis=0)))
        true = shapely.MultiPoint([tuple(q) for q in p]).convex_hull
        ring = true.exterior
        idx = hull_indices(p)
        # Exact hull: every true corner is a hull index, and every hull index is on the true boundary.
        corners = np.array(true.exterior.coords)[:-1]
        dist_to_kept = np.min(np.linalg.norm(corners[:, None] - p[idx][None], axis=2), axis=1)
        assert np.all(dist_to_kept <= 1e-12 * diag), "a true corner was dropped"
        assert max(ring.distance(shapely.Point(*q)) for q in p[idx]) <= 1e-12 * diag, "interior point kept"
        for tol in (DEFAULT_REL_TOL, 5e-3, 2e-2):
            _, keep, poly = outline(p, tol)
            out = float(np.max(_outside(poly, p)))
            enlarge = max(true.distance(shapely.Point(*q)) for q in poly)
            assert out <= 1e-12 * diag, f"a point lies {out:.3g} m outside the outline"
            assert enlarge <= tol * diag * (1 + 1e-9) + 1e-13 * diag
            worst_out, worst_enlarge = max(worst_out, out / diag), max(worst_enlarge, enlarge / (tol * diag))
            merged += int(keep.size - keep.sum())
            checked += 1
    assert checked == 3600 and merged > 100  # the tolerance did merge near-degenerate corners
    print(f"max outside/diag {worst_out:.2e}, max enlargement/(tol·diag) {worst_enlarge:.3f}, "
          f"{merged} merges")


def test_the_old_tolerance_dropped_a_corner_the_outline_keeps():
    """Issue 9: the block viewed almost along a face (0.16 × 0.08 × 0.06 m, v tilted 1e-3 rad out of the
    x–y face): the old 5e-3 hull dropped a true corner (cross below its area tolerance); the outline
    encloses it."""
    box = ConvexPolytope.box(0.16, 0.08, 0.06)
    u = np.array([1.0, 0.3, 1e-3])
    p = project_points(box.vertices, projection_rotation(u))
    shrunk = hull_indices(p, rel_tol=5e-3)  # the old chain test: shrinks
    assert np.max(_outside(p[shrunk], p)) > 1e-5  # a corner tens of µm outside the shrunk hull
    _, _, poly = outline(p, 5e-3)
    assert np.max(_outside(poly, p)) <= 1e-15


def test_general_position_matches_scipy():
    import scipy.spatial as spatial
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = rng.normal(size=(int(rng.integers(3, 40)), 2))
        assert set(hull_indices(p).tolist()) == set(spatial.ConvexHull(p).vertices.tolist())


def test_deterministic_under_permutation():
    rng = np.random.default_rng(4)
    for p in list(_point_sets(seed=5))[:150]:
        idx = hull_indices(p)
        perm = rng.permutation(p.shape[0])
        idx2 = hull_indices(p[perm])
        if idx.size < 3:
            assert idx2.size == idx.size
            continue
        # Same polygon, same start (lexicographic minimum) and orientation; ties may pick another copy.
        np.testing.assert_array_equal(p[perm][idx2], p[idx])


def test_cuboid_projects_to_rectangle_or_hexagon():
    box = ConvexPolytope.box(0.16, 0.08, 0.06)
    cases = {  # viewing direction -> hull size
        (0.0, 0.0, 1.0): 4,  # along a face normal
        (0.0, 0.0, -1.0): 4,
        (1.0, 1.0, 0.0): 4,  # in a face plane, along its diagonal: still a rectangle
        (1.0, 1.0, 1.0): 6,
        (0.3, -0.2, -0.9): 6,
    }
    for v, n in cases.items():
        pts = project_points(box.vertices, projection_rotation(np.array(v)))
        assert int(outline(pts)[1].sum()) == n, v  # the exact in-plane case: rounding-level corners merged
    rng = np.random.default_rng(6)
    sizes = {int(outline(project_points(box.world_vertices(np.zeros(3), exp_so3(w)),
                                        projection_rotation(rng.normal(size=3))))[1].sum())
             for w in rng.normal(size=(200, 3))}
    assert sizes == {6}  # a generic orientation shows three faces
