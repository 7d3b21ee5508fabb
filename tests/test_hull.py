"""2D convex hull of projected vertices: C (codegen/csrc/hull2d.c) against the NumPy reference."""

from __future__ import annotations

import ctypes as C
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from runtime.errors import DegeneratePolygonError, NonFiniteInputError
from runtime.geometry.hull import DEFAULT_REL_TOL, convex_hull, hull_indices, signed_area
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
    fn.argtypes = [C.c_void_p, C.c_int, C.c_double, C.c_void_p]

    def call(points: np.ndarray, rel_tol: float = DEFAULT_REL_TOL) -> tuple[int, np.ndarray]:
        p = np.ascontiguousarray(points, dtype=np.float64)
        idx = np.full(max(p.shape[0], 1), -7, dtype=np.int32)
        m = fn(p.ctypes.data, p.shape[0], rel_tol, idx.ctypes.data)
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


def test_c_matches_reference_index_for_index(c_hull):
    count = 0
    for p in _point_sets():
        m, idx = c_hull(p)
        ref = hull_indices(p)
        assert m == ref.size
        np.testing.assert_array_equal(idx, ref)
        count += 1
    assert count > 300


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


def _strictly_convex_ccw(poly: np.ndarray, rel_tol: float) -> bool:
    e0 = poly - np.roll(poly, 1, axis=0)
    e1 = np.roll(poly, -1, axis=0) - poly
    cr = e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0]
    return bool(np.all(cr > rel_tol * np.linalg.norm(e0, axis=1) * np.linalg.norm(e1, axis=1)))


def test_hull_is_strictly_convex_ccw_and_contains_all_points():
    for p in _point_sets(seed=2):
        idx = hull_indices(p)
        if idx.size < 3:
            continue
        poly = p[idx]
        assert signed_area(poly) > 0
        assert _strictly_convex_ccw(poly, DEFAULT_REL_TOL)
        assert len(set(idx.tolist())) == idx.size
        # Every input point is inside or within the tolerance of the hull (edge half-planes).
        e = np.roll(poly, -1, axis=0) - poly
        scale = np.ptp(p, axis=0).max()
        side = e[:, 0][None] * (p[:, 1][:, None] - poly[:, 1][None]) - e[:, 1][None] * (
            p[:, 0][:, None] - poly[:, 0][None])
        assert np.all(side >= -1e-7 * scale * np.linalg.norm(e, axis=1)[None])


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
        assert hull_indices(pts).size == n, v
    rng = np.random.default_rng(6)
    sizes = {int(hull_indices(project_points(box.world_vertices(np.zeros(3), exp_so3(w)),
                                             projection_rotation(rng.normal(size=3)))).size)
             for w in rng.normal(size=(200, 3))}
    assert sizes == {6}  # a generic orientation shows three faces
