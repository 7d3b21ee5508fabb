"""3D DP-CBF (eqs. 33–38, 46): polytopes, GJK distance and its rate, the C pipeline, gradients, safety."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.barriers.barrier import Alpha0Schedule, BodyRates
from runtime.errors import (
    DegeneratePolygonError,
    NonFiniteInputError,
    TooManyVerticesError,
)
from runtime.geometry.distance3d import PairDistance
from runtime.geometry.hull import hull_indices, outline
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import BRANCH_SWITCH, exp_so3, project_points, projection_rotation

KAPPA = 20.0
SCHEDULE = Alpha0Schedule(tau=5.0, delta=math.log(6) / KAPPA)
# The paper's Franka scenario (section VI-B): grasped block and cubic obstacle [m].
BLOCK = ConvexPolytope.box(0.16, 0.08, 0.06)
CUBE = ConvexPolytope.box(0.12, 0.12, 0.12)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniform random rotation (normalised Gaussian quaternion)."""
    w, x, y, z = (q := rng.normal(size=4)) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def random_polytope(rng: np.random.Generator, n: int = 8, size: float = 0.1) -> ConvexPolytope:
    """A random convex polytope with at most n vertices (so every projection fits n_max = 8)."""
    p = rng.normal(size=(n, 3)) * size * rng.uniform(0.3, 1.0, size=3)
    return ConvexPolytope.from_points(p)


def random_state(rng: np.random.Generator, reach: float = 0.4) -> dict:
    d = rng.normal(size=3)
    return {
        "pos_a": rng.normal(size=3), "rot_a": random_rotation(rng), "vel_a": rng.normal(size=3),
        "rot_b": random_rotation(rng), "vel_b": rng.normal(size=3),
        "offset": d / np.linalg.norm(d) * rng.uniform(0.0, reach),
    }


def state_args(s: dict) -> dict:
    """Keyword arguments of ``evaluate`` (B placed at A's position plus the offset)."""
    return {"pos_a": s["pos_a"], "rot_a": s["rot_a"], "vel_a": s["vel_a"], "pos_b": s["pos_a"] + s["offset"],
            "rot_b": s["rot_b"], "vel_b": s["vel_b"]}


# --- polytopes --------------------------------------------------------------------------------
def test_box_polytope():
    assert BLOCK.n_vertices == 8 and len(BLOCK.faces) == 6 and all(len(f) == 4 for f in BLOCK.faces)
    assert BLOCK.volume == pytest.approx(0.16 * 0.08 * 0.06, rel=1e-12)
    np.testing.assert_allclose(np.sort(BLOCK.offsets), [0.03, 0.03, 0.04, 0.04, 0.08, 0.08], atol=1e-15)
    np.testing.assert_allclose(BLOCK.origin_in_input, 0.0, atol=1e-15)
    np.testing.assert_array_equal(BLOCK.box_size, [0.16, 0.08, 0.06])
    assert BLOCK.triangles.shape == (12, 3)


def test_from_points_keeps_extreme_points_and_recentres():
    """Square pyramid (base side 2 at z = 0, apex at z = 3) plus interior, repeated and edge points."""
    base = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=float)
    apex = np.array([[0.0, 0.0, 3.0]])
    extra = np.array([[0, 0, 1.0], [1, -1, 0], [0, -1, 0], [0.5, 0.5, 1.5]])  # interior, copy, edge, edge
    shift = np.array([5.0, -2.0, 1.0])
    poly = ConvexPolytope.from_points(np.vstack([base, apex, extra]) + shift)
    assert poly.n_vertices == 5
    assert sorted(len(f) for f in poly.faces) == [3, 3, 3, 3, 4]
    assert poly.volume == pytest.approx(4.0, rel=1e-12)  # base area 4 × height 3 / 3
    np.testing.assert_allclose(poly.origin_in_input, shift + [0, 0, 0.75], atol=1e-12)  # h/4 above base
    assert np.all(poly.offsets > 0)
    assert poly.contains(poly.vertices, tol=1e-12).all()
    assert not poly.contains(np.array([[0.0, 0.0, 2.3]]))[0]  # above the apex (apex at z = 2.25 here)
    v, f = poly.n_vertices, len(poly.faces)
    e = sum(len(x) for x in poly.faces) // 2
    assert v - e + f == 2


def test_from_points_matches_scipy_volume():
    import scipy.spatial as spatial
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = rng.normal(size=(int(rng.integers(4, 30)), 3))
        poly = ConvexPolytope.from_points(p)
        ref = spatial.ConvexHull(p)
        assert poly.volume == pytest.approx(ref.volume, rel=1e-10)
        assert poly.n_vertices == len(ref.vertices)


def test_from_points_errors():
    with pytest.raises(DegeneratePolygonError):
        ConvexPolytope.from_points(np.c_[np.random.default_rng(1).normal(size=(6, 2)), np.zeros(6)])
    with pytest.raises(NonFiniteInputError):
        ConvexPolytope.from_points(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]]))
    with pytest.raises(TooManyVerticesError):
        ConvexPolytope.from_points(np.zeros((65, 3)))


# --- distance and its rate --------------------------------------------------------------------
def test_box_distance_and_witness_points():
    pd = PairDistance(BLOCK, CUBE)
    eye = np.eye(3)
    d = pd.compute(np.zeros(3), eye, np.array([0.5, 0.01, 0.0]), eye)
    assert d.d_min == pytest.approx(0.5 - 0.08 - 0.06, abs=1e-9)
    assert d.point_a[0] == pytest.approx(0.08, abs=1e-9) and d.point_b[0] == pytest.approx(0.44, abs=1e-9)
    np.testing.assert_allclose(d.normal, [1, 0, 0], atol=1e-9)
    pen = pd.compute(np.zeros(3), eye, np.array([0.1, 0.0, 0.0]), eye)
    assert pen.signed < 0 and pen.d_min == 0.0
    assert pd.rate(pen, np.ones(3), np.zeros(3), None, np.zeros(3), None) == 0.0


def test_general_polytope_distance_matches_vertex_bound():
    """Convex (non-box) shapes go through coal.Convex; d_min ≤ distance between any two surface points."""
    rng = np.random.default_rng(2)
    a, b = random_polytope(rng), random_polytope(rng)
    pd = PairDistance(a, b)
    ra, rb = random_rotation(rng), random_rotation(rng)
    d = pd.compute(np.zeros(3), ra, np.array([0.6, 0.1, 0.0]), rb)
    va, vb = a.world_vertices(np.zeros(3), ra), b.world_vertices(np.array([0.6, 0.1, 0.0]), rb)
    assert 0 < d.d_min <= np.min(np.linalg.norm(va[:, None] - vb[None], axis=2)) + 1e-12
    np.testing.assert_allclose(np.linalg.norm(d.point_b - d.point_a), d.d_min, atol=1e-8)


def test_distance_rate_analytic_matches_finite_difference():
    rng = np.random.default_rng(3)
    pd = PairDistance(BLOCK, random_polytope(rng))
    checked = 0
    for _ in range(100):
        s = random_state(rng, reach=0.6)
        wa, wb = rng.normal(size=3), rng.normal(size=3)
        a = state_args(s)
        d = pd.compute(a["pos_a"], a["rot_a"], a["pos_b"], a["rot_b"])
        if d.d_min < 0.02:
            continue
        analytic = pd.rate(d, a["vel_b"] - a["vel_a"], a["pos_a"], wa, a["pos_b"], wb)
        dt = 1e-6
        d0, d1 = pd.rate_finite_difference(a["pos_a"], a["rot_a"], a["vel_a"], wa, a["pos_b"], a["rot_b"],
                                           a["vel_b"], wb, dt)
        dm = pd.rate_finite_difference(a["pos_a"], a["rot_a"], a["vel_a"], wa, a["pos_b"], a["rot_b"],
                                       a["vel_b"], wb, -dt)[1]
        assert analytic == pytest.approx((d1 - dm) / (2 * dt), abs=1e-4)
        checked += 1
    assert checked > 50


# --- the C pipeline ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lib():
    from runtime.native.library import load_library

    lib = load_library()  # missing/stale code fails loudly: `make test` builds it first
    assert "dpcbf_proj3d" in lib.manifest["functions"], "codegen.projection3d must be in codegen/registry.py"
    return lib


def make(lib, a=BLOCK, b=CUBE, **kw):
    from runtime.barriers.cbf3d import DirectionalProjectionCbf3D

    return DirectionalProjectionCbf3D(a, b, kw.pop("kappa", KAPPA), kw.pop("alpha0", SCHEDULE), library=lib,
                                      **kw)


def _hulls_numpy(cbf, a: dict):
    rot = projection_rotation(np.asarray(a["vel_b"]) - a["vel_a"])
    pa = project_points(cbf.shape_a.world_vertices(a["pos_a"], a["rot_a"]), rot)
    pb = project_points(cbf.shape_b.world_vertices(a["pos_b"], a["rot_b"]), rot)
    return pa, pb


def test_pipeline_matches_python_composition(lib):
    from runtime.solver.min_scaling import min_scaling

    rng = np.random.default_rng(4)
    cbf = make(lib, random_polytope(rng), CUBE, warm_start=False)
    for _ in range(200):
        a = state_args(random_state(rng))
        ev = cbf.evaluate(**a)
        pa, pb = _hulls_numpy(cbf, a)
        ia, ib = hull_indices(pa), hull_indices(pb)
        ha, hb = cbf.last_hulls()
        np.testing.assert_array_equal(ha, ia)
        np.testing.assert_array_equal(hb, ib)
        ref = min_scaling(pa[ia], pb[ib], kappa=KAPPA)
        assert ev.alpha == pytest.approx(ref.alpha, rel=1e-9)


def test_warm_start_along_trajectory_matches_cold(lib):
    rng = np.random.default_rng(14)
    shapes = (random_polytope(rng), BLOCK)
    warm, cold = make(lib, *shapes), make(lib, *shapes, warm_start=False)
    a = state_args(random_state(rng))
    a["pos_b"] = a["pos_a"] + np.array([0.4, 0.1, -0.05])
    a["vel_b"] = a["vel_a"] + np.array([-0.6, 0.05, 0.1])
    w = {"omega_a": np.array([0.3, -0.2, 0.5]), "omega_b": np.array([-0.4, 0.1, 0.2])}
    acc = {"a": np.array([0.0, 0.5, 0.0]), "b": np.zeros(3)}
    iters = []
    for k in range(300):  # 1 ms control steps
        s = _moved(a, w, acc, 1e-3 * k)
        e1, e2 = warm.evaluate(**s), cold.evaluate(**s)
        iters.append((warm.last_iterations, cold.last_iterations))
        assert e1.alpha == pytest.approx(e2.alpha, rel=1e-10)
        np.testing.assert_allclose(e1.grad_a.orientation, e2.grad_a.orientation, rtol=1e-6, atol=1e-9)
    n_warm, n_cold = np.median(iters, axis=0)
    assert n_warm < n_cold  # warm starts pay off


def test_cuboid_hull_sizes_through_pipeline(lib):
    cbf = make(lib)
    eye = np.eye(3)
    cbf.evaluate(np.zeros(3), eye, np.zeros(3), np.array([0.0, 0.0, 0.5]), eye, np.array([0.0, 0.0, -1.0]))
    assert cbf.last_hull_sizes == (4, 4)  # face-on: rectangles
    rot = exp_so3(np.array([0.4, -0.3, 0.2]))
    cbf.evaluate(np.zeros(3), rot, np.zeros(3), np.array([0.0, 0.0, 0.5]), rot.T, np.array([0.1, 0.2, -1.0]))
    assert cbf.last_hull_sizes == (6, 6)  # three faces visible: hexagons


GRAD_FIELDS = ("position", "orientation", "velocity")


def _perturbed(a: dict, body: str, field: str, e: np.ndarray) -> dict:
    b = dict(a)
    if field == "orientation":
        b[f"rot_{body}"] = exp_so3(e) @ a[f"rot_{body}"]
    else:
        key = {"position": "pos", "velocity": "vel"}[field]
        b[f"{key}_{body}"] = a[f"{key}_{body}"] + e
    return b


def _same_hulls(cbf, hulls) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(cbf.last_hulls(), hulls, strict=True))


def _moved(a: dict, w: dict, acc: dict, t: float) -> dict:
    """State after t of motion with constant angular velocity and acceleration (to first order)."""
    m = dict(a)
    for b in "ab":
        m[f"pos_{b}"] = a[f"pos_{b}"] + t * a[f"vel_{b}"]
        m[f"rot_{b}"] = exp_so3(t * w[f"omega_{b}"]) @ a[f"rot_{b}"]
        m[f"vel_{b}"] = a[f"vel_{b}"] + t * acc[b]
    return m


def test_gradients_match_finite_differences(lib):
    """Every component of dα*/d(r, ω, v) of both bodies, central differences, hulls held fixed."""
    rng = np.random.default_rng(5)
    cbf = make(lib, random_polytope(rng), random_polytope(rng), warm_start=False, tol=1e-13)
    h = 1e-6
    checked = switches = 0
    while checked < 40:
        a = state_args(random_state(rng))
        if np.dot(a["pos_b"] - a["pos_a"], a["vel_b"] - a["vel_a"]) > 0:  # make it active
            a["vel_b"] = a["vel_a"] - (a["vel_b"] - a["vel_a"])
        ev = cbf.evaluate(**a)
        assert ev.active
        hulls = cbf.last_hulls()
        fd: dict[tuple[str, str], np.ndarray] = {}
        same_hull = True
        for body in "ab":
            for field in GRAD_FIELDS:
                g = np.zeros(3)
                for i in range(3):
                    e = np.zeros(3)
                    e[i] = h
                    ap = cbf.evaluate(**_perturbed(a, body, field, e)).alpha
                    same_hull &= _same_hulls(cbf, hulls)
                    am = cbf.evaluate(**_perturbed(a, body, field, -e)).alpha
                    same_hull &= _same_hulls(cbf, hulls)
                    g[i] = (ap - am) / (2 * h)
                fd[(body, field)] = g
        if not same_hull:
            switches += 1
            continue
        for (body, field), g in fd.items():
            got = getattr(ev.grad_a if body == "a" else ev.grad_b, field)
            np.testing.assert_allclose(got, g, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(g).max()),
                                       err_msg=f"{body}.{field}")
        checked += 1
    assert switches < checked  # hull switches are rare events, not the norm


def _outline_keys(cbf, a: dict) -> tuple:
    """Exact hulls and the outline's kept edges of both projections (what the gradients hold fixed)."""
    pa, pb = _hulls_numpy(cbf, a)
    out = []
    for p in (pa, pb):
        h, keep, _ = outline(p, cbf._driver.args.hull_tol)
        out += [tuple(h.tolist()), tuple(keep.tolist())]
    return tuple(out)


def test_gradients_through_merged_outline_vertices(lib):
    """With hull_tol 5e-3 near face-parallel directions the outline merges corners into line intersections
    (runtime/geometry/hull.py); the gradient through those vertices (dp3d.c intersection_vjp) matches
    central differences, merge set held fixed."""
    rng = np.random.default_rng(15)
    cbf = make(lib, BLOCK, CUBE, warm_start=False, tol=1e-13, hull_tol=5e-3)
    h = 1e-7
    checked = 0
    for _ in range(60):
        rot = exp_so3(rng.normal(size=3) * 0.3)
        nrm = rot @ BLOCK.normals[int(rng.integers(6))]
        t = np.cross(nrm, rng.normal(size=3))
        v = -(t / np.linalg.norm(t) + nrm * rng.uniform(2e-4, 2e-3))  # almost parallel to a block face
        a = {"pos_a": np.zeros(3), "rot_a": rot, "vel_a": np.zeros(3), "pos_b": -0.5 * v / np.linalg.norm(v)
             + rng.normal(size=3) * 0.03, "rot_b": np.eye(3), "vel_b": v}
        key = _outline_keys(cbf, a)
        if all(key[1]):  # nothing merged on A: not the case under test
            continue
        ev = cbf.evaluate(**a)
        assert ev.active
        same = True
        for body in "ab":
            for field in GRAD_FIELDS:
                g = np.zeros(3)
                for i in range(3):
                    e = np.zeros(3)
                    e[i] = h
                    ap_, am_ = _perturbed(a, body, field, e), _perturbed(a, body, field, -e)
                    same &= _outline_keys(cbf, ap_) == key == _outline_keys(cbf, am_)
                    g[i] = (cbf.evaluate(**ap_).alpha - cbf.evaluate(**am_).alpha) / (2 * h)
                got = getattr(ev.grad_a if body == "a" else ev.grad_b, field)
                if same:
                    np.testing.assert_allclose(got, g, rtol=1e-5, atol=2e-5 * max(1.0, np.abs(g).max()),
                                               err_msg=f"{body}.{field}")
        checked += same
    assert checked >= 20


def test_gradient_invariances(lib):
    """α* is invariant under common translations, common rotations and scaling of v_rel."""
    rng = np.random.default_rng(6)
    cbf = make(lib, random_polytope(rng), CUBE)
    for _ in range(100):
        a = state_args(random_state(rng))
        a["vel_b"] = a["vel_a"] - (a["pos_b"] - a["pos_a"]) + 0.3 * rng.normal(size=3)  # approaching
        ev = cbf.evaluate(**a)
        if not ev.active:
            continue
        ga, gb = ev.grad_a, ev.grad_b
        scale = max(1.0, np.abs(ga.position).max(), np.abs(ga.velocity).max())
        np.testing.assert_allclose(ga.position + gb.position, 0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(ga.velocity + gb.velocity, 0.0, atol=1e-9 * scale)
        v_rel = a["vel_b"] - a["vel_a"]
        assert abs(gb.velocity @ v_rel) <= 1e-9 * scale * np.linalg.norm(v_rel)
        spin = (ga.orientation + gb.orientation + np.cross(a["pos_a"], ga.position)
                + np.cross(a["pos_b"], gb.position) + np.cross(a["vel_a"], ga.velocity)
                + np.cross(a["vel_b"], gb.velocity))
        np.testing.assert_allclose(spin, 0.0, atol=1e-8 * scale)


def test_alpha_continuous_across_frame_branch_switch(lib):
    """The two branches of ᵂR_P differ by an in-plane rotation, which leaves α* and its gradient unchanged."""
    rng = np.random.default_rng(7)
    cbf = make(lib)
    for _ in range(20):
        a = state_args(random_state(rng))
        phi = rng.uniform(0, 2 * np.pi)
        s = math.sqrt(1 - BRANCH_SWITCH**2)
        evs = []
        for dc in (-1e-12, 1e-12):
            c = BRANCH_SWITCH + dc
            u = np.array([s * math.cos(phi), s * math.sin(phi), c])
            a["vel_b"] = a["vel_a"] + 0.8 * u / np.linalg.norm(u)
            evs.append(cbf.evaluate(**a))
        assert evs[0].alpha == pytest.approx(evs[1].alpha, rel=1e-9)
        np.testing.assert_allclose(evs[0].grad_a.orientation, evs[1].grad_a.orientation, atol=1e-6)
        np.testing.assert_allclose(evs[0].grad_b.velocity, evs[1].grad_b.velocity, atol=1e-6)


def test_head_on_approach_is_finite_and_unsafe(lib):
    """v_rel ∥ −x_rel with symmetric bodies: the projected centroids coincide, Lemma 2's c_A ≠ c_B fails and
    α* drops to about ln(N)/κ (the LSE value at the common centre). h < 0 and everything stays finite."""
    cbf = make(lib)
    rng = np.random.default_rng(13)
    for _ in range(5):
        a = state_args(random_state(rng))
        a["pos_b"] = a["pos_a"] + np.array([0.5, 0.2, -0.1])
        a["vel_b"] = a["vel_a"] - 0.7 * (a["pos_b"] - a["pos_a"])
        ev = cbf.evaluate(**a)
        assert ev.active and ev.d_min > 0 and ev.h < 0
        assert ev.alpha <= math.log(max(cbf.last_hull_sizes)) / KAPPA + 1e-9
        assert all(np.all(np.isfinite(getattr(g, f))) for g in (ev.grad_a, ev.grad_b) for f in GRAD_FIELDS)


def test_activity_and_speed_floor(lib):
    cbf = make(lib, v_floor=1e-2)
    eye = np.eye(3)
    ra, rb = np.zeros(3), np.array([0.5, 0.0, 0.0])
    receding = cbf.evaluate(ra, eye, np.zeros(3), rb, eye, np.array([0.3, 0.1, 0.0]))
    assert not receding.active and math.isfinite(receding.h)
    assert not np.any(receding.grad_a.velocity) and not np.any(receding.grad_b.position)
    for speed in (0.0, 1e-9, 0.99e-2):
        slow = cbf.evaluate(ra, eye, np.zeros(3), rb, eye, np.array([-speed, 0.0, 0.0]))
        assert not slow.active and slow.alpha == math.inf and slow.h == math.inf
        assert all(np.all(np.isfinite(getattr(g, f))) and not np.any(getattr(g, f))
                   for g in (slow.grad_a, slow.grad_b) for f in GRAD_FIELDS)
    # Just above the floor: active, finite, velocity gradient bounded by |∂α*/∂u| / v_floor.
    unit = cbf.evaluate(ra, eye, np.zeros(3), rb, eye, np.array([-1.0, 0.3, 0.1]))
    near = cbf.evaluate(ra, eye, np.zeros(3), rb, eye, 1.01e-2 * np.array([-1.0, 0.3, 0.1]) / 1.0)
    assert near.active and np.all(np.isfinite(near.grad_b.velocity))
    du = np.linalg.norm(unit.grad_b.velocity) * np.linalg.norm([-1.0, 0.3, 0.1])  # |∂α*/∂u|
    speed = 1.01e-2 * np.linalg.norm([-1.0, 0.3, 0.1])
    assert np.linalg.norm(near.grad_b.velocity) == pytest.approx(du / speed, rel=1e-6)
    assert np.linalg.norm(near.grad_b.velocity) <= du / 1e-2


def test_alpha0_rate_analytic_matches_eq38(lib):
    rng = np.random.default_rng(8)
    shapes = (random_polytope(rng), BLOCK)
    analytic = make(lib, *shapes)
    fd = make(lib, *shapes, alpha0_rate="finite_difference", fd_step=1e-8)  # O(dt) truncation
    checked = 0
    for _ in range(100):
        a = state_args(random_state(rng, reach=0.6))
        w = {"omega_a": rng.normal(size=3), "omega_b": rng.normal(size=3)}
        e1, e2 = analytic.evaluate(**a, **w), fd.evaluate(**a, **w)
        if e1.d_min < 0.02:
            continue
        assert e1.alpha0 == e2.alpha0
        assert e1.alpha0_dot == pytest.approx(e2.alpha0_dot, rel=1e-3, abs=1e-6)
        checked += 1
    assert checked > 50


def test_dh_dt_matches_trajectory_finite_difference(lib):
    """dh/dt from the gradients and α̇0 (eq. 40) equals the difference quotient of h along a rigid motion."""
    rng = np.random.default_rng(9)
    cbf = make(lib, random_polytope(rng), CUBE, warm_start=False, tol=1e-13)
    checked = 0
    for _ in range(60):
        a = state_args(random_state(rng))
        a["vel_b"] = a["vel_a"] - (a["pos_b"] - a["pos_a"]) + 0.3 * rng.normal(size=3)  # approaching
        w = {"omega_a": rng.normal(size=3), "omega_b": rng.normal(size=3)}
        acc = {"a": rng.normal(size=3), "b": rng.normal(size=3)}
        ev = cbf.evaluate(**a, **w)
        if not ev.active or ev.d_min < 0.02:
            continue
        hulls = cbf.last_hulls()
        rates = {b: BodyRates(a[f"vel_{b}"], w[f"omega_{b}"], acc[b]) for b in "ab"}
        dt = 1e-6
        hp = cbf.evaluate(**_moved(a, w, acc, dt), **w)
        same = _same_hulls(cbf, hulls)
        hm = cbf.evaluate(**_moved(a, w, acc, -dt), **w)
        same &= _same_hulls(cbf, hulls)
        if not same:
            continue
        want = (hp.h - hm.h) / (2 * dt)
        assert ev.dh_dt(rates["a"], rates["b"]) == pytest.approx(want, rel=1e-4, abs=1e-5)
        checked += 1
    assert checked > 20


def test_safety_meaning_and_conservatism(lib):
    """α* > 1 + ln(N)/κ of the projected hulls ⇒ the bodies are disjoint (coal distance > 0), on 10,000
    random configurations; the converse failures (disjoint but not certified) measure the conservatism."""
    rng = np.random.default_rng(10)
    shapes = [BLOCK, CUBE, random_polytope(rng), random_polytope(rng)]
    n = 10_000
    certified = disjoint = conservative = violations = 0
    pairs = [(i, j) for i in range(4) for j in range(4)]
    cbfs = {p: make(lib, shapes[p[0]], shapes[p[1]], warm_start=False) for p in pairs}
    gjk = {p: PairDistance(shapes[p[0]], shapes[p[1]]) for p in pairs}
    for k in range(n):
        pair = pairs[k % len(pairs)]
        cbf = cbfs[pair]
        a = state_args(random_state(rng))
        ev = cbf.evaluate(**a)
        delta = math.log(max(cbf.last_hull_sizes)) / KAPPA
        sd = gjk[pair].signed_distance(a["pos_a"], a["rot_a"], a["pos_b"], a["rot_b"])
        if ev.alpha > 1 + delta:
            certified += 1
            violations += not sd > 0
        if sd > 0:
            disjoint += 1
            conservative += ev.alpha <= 1 + delta
    assert violations == 0
    assert certified > 1000 and disjoint > certified
    print(f"\nDP-CBF 3D conservatism: {conservative}/{disjoint} = {conservative / disjoint:.3f} of disjoint "
          f"configurations not certified; {certified} certified, 0 violations")


def test_errors(lib):
    rng = np.random.default_rng(11)
    sphere = rng.normal(size=(lib.k_max + 1, 3))
    big = ConvexPolytope.from_points(sphere / np.linalg.norm(sphere, axis=1, keepdims=True))
    assert big.n_vertices == lib.k_max + 1
    with pytest.raises(TooManyVerticesError):
        make(lib, big, CUBE)
    cbf = make(lib)
    a = state_args(random_state(rng))
    a["vel_b"] = a["vel_a"] - (a["pos_b"] - a["pos_a"]) + 0.3 * rng.normal(size=3)
    good = cbf.evaluate(**a)
    bad = dict(a, pos_b=np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(NonFiniteInputError):
        cbf.evaluate(**bad)
    with pytest.raises(NonFiniteInputError):
        cbf.evaluate(**a, omega_a=np.array([np.inf, 0.0, 0.0]))
    again = cbf.evaluate(**a)  # no state poisoned by the rejected calls (coal, warm start)
    assert again.alpha == pytest.approx(good.alpha, rel=1e-10) and again.d_min == pytest.approx(good.d_min)


def test_projected_hull_too_large_is_rejected_at_construction(lib):
    """A polytope whose outline can exceed n_max is rejected when the barrier is built (issue 10.8), and the
    bound is real: some projection of it has more than n_max hull vertices, none more than the bound."""
    rng = np.random.default_rng(12)
    pts = rng.normal(size=(lib.k_max, 3))
    poly = ConvexPolytope.from_points(pts / np.linalg.norm(pts, axis=1, keepdims=True) * 0.1)
    bound = poly.max_outline_vertices()
    assert bound > lib.n_max
    with pytest.raises(TooManyVerticesError, match="n_max") as info:
        make(lib, poly, CUBE)
    assert info.value.context["n_max"] == lib.n_max and info.value.context["max_outline_vertices"] == bound
    sizes = []
    for _ in range(300):
        u = rng.normal(size=3)
        sizes.append(hull_indices(project_points(poly.vertices, projection_rotation(u))).size)
    assert lib.n_max < max(sizes) <= bound


def test_octagonal_prism_rejected_hexagonal_prism_accepted(lib):
    """Issue 10.8: the 16-vertex octagonal prism (10-vertex outlines) fails at construction, naming n_max;
    a 12-vertex hexagonal prism (outlines ≤ 8) is accepted and evaluates in every direction."""
    def prism(n: int) -> ConvexPolytope:
        t = np.arange(n) * 2 * np.pi / n
        ring = np.c_[np.cos(t), np.sin(t)] * 0.1
        caps = np.c_[ring, np.full(n, -0.05)], np.c_[ring, np.full(n, 0.05)]
        return ConvexPolytope.from_points(np.r_[caps])

    octagon, hexagon = prism(8), prism(6)
    assert (octagon.n_vertices, octagon.max_outline_vertices()) == (16, 10)
    with pytest.raises(TooManyVerticesError, match="n_max"):
        make(lib, octagon, CUBE)
    cbf = make(lib, hexagon, CUBE)
    rng = np.random.default_rng(15)
    for _ in range(200):
        ev = cbf.evaluate(**state_args(random_state(rng)))
        assert max(cbf.last_hull_sizes) <= lib.n_max and not math.isnan(ev.h)
