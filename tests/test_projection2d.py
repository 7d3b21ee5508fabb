"""Symbolic 2D directional projection α (eq. 42): values, gradients, smoothing, padding, C parity."""

from __future__ import annotations

import math
import shutil
import subprocess

import casadi as cs
import numpy as np
import pytest
import shapely

from codegen.config import CodegenConfig
from codegen.projection2d import functions, segment_alpha
from runtime.geometry.polygon2d import pad_vertices, rectangle, world_vertices

CFG = CodegenConfig(n_max=8)
FN = segment_alpha(CFG)
EPS = 1e-3


def random_convex(rng: np.random.Generator, n_max: int = 8) -> np.ndarray:
    """CCW convex polygon with 3 … n_max vertices, centred near the origin, size ~1–3 m."""
    while True:
        pts = rng.normal(size=(rng.integers(3, 3 * n_max), 2)) * rng.uniform(0.5, 1.5, size=2)
        hull = shapely.MultiPoint(pts).convex_hull
        v = np.asarray(hull.exterior.coords)[:-1]
        if 3 <= len(v) <= n_max and hull.area > 0.2:
            v = v - np.asarray(hull.centroid.coords[0])
            return v if shapely.LinearRing(v).is_ccw else v[::-1].copy()


def mask(v: np.ndarray, n_max: int = CFG.n_max) -> np.ndarray:
    return (np.arange(n_max) < v.shape[0]).astype(float)


def call(
    fn: cs.Function, state: dict, va: np.ndarray, vb: np.ndarray, eps: float = EPS, masked: bool = True
) -> list[np.ndarray]:
    ma, mb = (mask(va), mask(vb)) if masked else (np.ones(CFG.n_max), np.ones(CFG.n_max))
    args = [
        pad_vertices(va, CFG.n_max).T, ma, state["pa"], state["tha"], state["wa"],
        pad_vertices(vb, CFG.n_max).T, mb, state["pb"], state["thb"], state["wb"], eps,
    ]  # fmt: skip
    return [np.asarray(o, dtype=float).ravel() for o in fn(*args)]


def reference_alpha(state: dict, va: np.ndarray, vb: np.ndarray, eps: float | None) -> tuple[float, ...]:
    """Independent NumPy eq. 42: (α, c_A, L_A, c_B, L_B); eps=None gives the unsmoothed |Δc|."""
    vrel = state["wb"] - state["wa"]
    n = np.array([-vrel[1], vrel[0]]) / np.linalg.norm(vrel)
    sa = world_vertices(va, state["pa"], state["tha"]) @ n
    sb = world_vertices(vb, state["pb"], state["thb"]) @ n
    ca, la = (sa.max() + sa.min()) / 2, sa.max() - sa.min()
    cb, lb = (sb.max() + sb.min()) / 2, sb.max() - sb.min()
    dc = abs(cb - ca)
    d = dc if eps is None else math.sqrt(dc**2 + eps**2) - eps
    return 2 * d / (la + lb), ca, la, cb, lb


def random_state(rng: np.random.Generator) -> dict:
    return {
        "pa": rng.uniform(-3, 3, 2), "tha": rng.uniform(-np.pi, np.pi), "wa": rng.uniform(-2, 2, 2),
        "pb": rng.uniform(-3, 3, 2), "thb": rng.uniform(-np.pi, np.pi), "wb": rng.uniform(-2, 2, 2),
    }  # fmt: skip


def switch_margin(state: dict, va: np.ndarray, vb: np.ndarray) -> float:
    """Smallest gap between the extreme projection and the runner-up, over both polygons and both ends."""
    vrel = state["wb"] - state["wa"]
    n = np.array([-vrel[1], vrel[0]]) / np.linalg.norm(vrel)
    gaps = []
    for v, p, th in ((va, state["pa"], state["tha"]), (vb, state["pb"], state["thb"])):
        s = np.sort(world_vertices(v, p, th) @ n)
        gaps += [s[-1] - s[-2], s[1] - s[0]]
    return min(gaps)


KEYS = (("pa", 2), ("tha", 1), ("wa", 2), ("pb", 2), ("thb", 1), ("wb", 2))


def fd_gradient(state: dict, va: np.ndarray, vb: np.ndarray, step: float = 1e-6) -> np.ndarray:
    g = []
    for key, size in KEYS:
        for i in range(size):
            up, dn = {k: np.array(v, dtype=float) for k, v in state.items()}, None
            dn = {k: np.array(v, dtype=float) for k, v in state.items()}
            if size == 1:
                up[key] = up[key] + step
                dn[key] = dn[key] - step
            else:
                up[key][i] += step
                dn[key][i] -= step
            g.append((call(FN, up, va, vb)[0][0] - call(FN, dn, va, vb)[0][0]) / (2 * step))
    return np.array(g)


def test_functions_are_prefixed_and_dense() -> None:
    (f,) = functions(CFG)
    assert f.name() == "dpcbf_seg2d"
    assert f.name_out() == ["alpha", "grad_a", "grad_b", "seg", "normal"]
    for i in range(f.n_in()):
        assert f.sparsity_in(i).is_dense()
    assert f.size_in(0) == (2, CFG.n_max)


def test_values_match_independent_reference() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 0.1:
            continue
        alpha, _, _, seg, normal = call(FN, st, va, vb)
        ref = reference_alpha(st, va, vb, EPS)
        np.testing.assert_allclose(alpha[0], ref[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(seg, ref[1:], rtol=1e-12, atol=1e-12)
        assert abs(np.linalg.norm(normal) - 1) < 1e-14
        assert abs(normal @ (st["wb"] - st["wa"])) < 1e-12  # the projection line is normal to v_rel


def test_every_gradient_matches_finite_differences() -> None:
    rng = np.random.default_rng(2)
    checked = 0
    while checked < 60:
        va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 0.3 or switch_margin(st, va, vb) < 1e-3:
            continue  # stay away from |v_rel| → 0 and from min/max vertex switches
        _, ga, gb, _, _ = call(FN, st, va, vb)
        g = np.concatenate([ga, gb])
        fd = fd_gradient(st, va, vb)
        np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-7)
        checked += 1


def test_gradient_invariances() -> None:
    """α depends on p_B − p_A and v_B − v_A only, and on v_rel only through its direction."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 0.3:
            continue
        a1, ga, gb, _, _ = call(FN, st, va, vb)
        np.testing.assert_allclose(ga[[0, 1, 3, 4]], -gb[[0, 1, 3, 4]], atol=1e-12)
        scaled = dict(st, wa=3 * st["wa"], wb=3 * st["wb"])
        a3, ga3, _, _, _ = call(FN, scaled, va, vb)
        assert a3[0] == pytest.approx(a1[0], rel=1e-12, abs=1e-14)
        np.testing.assert_allclose(ga3[3:], ga[3:] / 3, rtol=1e-9, atol=1e-12)  # ∂α/∂v ∝ 1/|v_rel|
        np.testing.assert_allclose(ga3[:3], ga[:3], rtol=1e-9, atol=1e-12)


def test_padding_and_mask_change_nothing_off_ties() -> None:
    """n_max = 8 vs n_max = 5 functions, masked or not (padding repeats the last vertex): same outputs."""
    rng = np.random.default_rng(4)
    small = segment_alpha(CodegenConfig(n_max=5))
    for _ in range(20):
        va, vb, st = random_convex(rng, 5), random_convex(rng, 5), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 0.3 or switch_margin(st, va, vb) < 1e-6:
            continue
        base = call(FN, st, va, vb)
        args = [pad_vertices(va, 5).T, mask(va, 5), st["pa"], st["tha"], st["wa"],
                pad_vertices(vb, 5).T, mask(vb, 5), st["pb"], st["thb"], st["wb"], EPS]  # fmt: skip
        other = [np.asarray(o).ravel() for o in small(*args)]
        for x, y, z in zip(base, other, call(FN, st, va, vb, masked=False), strict=True):
            np.testing.assert_allclose(y, x, rtol=1e-13, atol=1e-14)
            np.testing.assert_allclose(z, x, rtol=1e-13, atol=1e-14)


def test_smoothing_is_conservative_and_bounded() -> None:
    """α_ε ≤ α ≤ α_ε + 2ε/(L_A + L_B): α_ε > 1 still proves disjointness."""
    rng = np.random.default_rng(5)
    for eps in (1e-4, 1e-2, 0.3):
        for _ in range(100):
            va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
            if np.linalg.norm(st["wb"] - st["wa"]) < 0.1:
                continue
            a_eps = call(FN, st, va, vb, eps)[0][0]
            a, _, la, _, lb = reference_alpha(st, va, vb, None)
            assert a_eps <= a + 1e-14
            assert a - a_eps <= 2 * eps / (la + lb) + 1e-14


def test_head_on_has_finite_continuous_gradient() -> None:
    """Δc = 0 exactly (symmetric head-on approach): no NaN, and the gradient is continuous across it."""
    box = rectangle(3.0, 2.0)
    st = {"pa": np.zeros(2), "tha": 0.0, "wa": np.array([1.0, 0.0]),
          "pb": np.array([6.0, 0.0]), "thb": 0.0, "wb": np.array([-0.5, 0.0])}  # fmt: skip
    alpha, ga, gb, seg, _ = call(FN, st, box, box)
    assert seg[0] == seg[2] and alpha[0] == 0.0
    assert np.all(np.isfinite(ga)) and np.all(np.isfinite(gb))
    np.testing.assert_allclose(ga, 0.0, atol=1e-15)  # d_ε has zero slope at Δc = 0
    for off in (1e-9, -1e-9):
        _, ga_off, _, _, _ = call(FN, dict(st, pb=np.array([6.0, off])), box, box)
        np.testing.assert_allclose(ga_off, ga, atol=1e-5)
    # Far from the kink the slope of d_ε is ±1 up to O((ε/Δc)²): the unsmoothed gradient.
    st_off = dict(st, pb=np.array([6.0, 0.5]))
    _, ga_far, _, _, _ = call(FN, st_off, box, box)
    assert ga_far[1] == pytest.approx(-2 / (2.0 + 2.0), rel=1e-5)  # ∂α/∂y_A = −2/(L_A + L_B)


def test_tie_gradient_is_average_of_one_sided_gradients() -> None:
    """v_rel parallel to A's long side: two vertices tie for the max and min; ∂α/∂θ_A averages both sides."""
    box = rectangle(3.0, 2.0)
    st = {"pa": np.zeros(2), "tha": 0.0, "wa": np.array([1.0, 0.0]),
          "pb": np.array([6.0, 3.0]), "thb": 0.4, "wb": np.zeros(2)}  # fmt: skip
    _, ga, _, _, _ = call(FN, st, box, box)
    h = 1e-7
    f0 = call(FN, st, box, box)[0][0]
    right = (call(FN, dict(st, tha=h), box, box)[0][0] - f0) / h
    left = (f0 - call(FN, dict(st, tha=-h), box, box)[0][0]) / h
    assert abs(right - left) > 1e-2  # a genuine kink
    assert ga[2] == pytest.approx((left + right) / 2, rel=1e-5, abs=1e-6)
    # Without the mask the padded copies skew the tie weights: still a convex combination of both sides.
    g_unmasked = call(FN, st, box, box, masked=False)[1][2]
    assert min(left, right) - 1e-6 <= g_unmasked <= max(left, right) + 1e-6
    assert abs(g_unmasked - ga[2]) > 1e-3


def test_alpha_above_one_means_disjoint() -> None:
    """Safety meaning of eq. 42: α > 1 ⇒ the projected segments, hence the polygons, are disjoint."""
    rng = np.random.default_rng(6)
    above = 0
    for _ in range(400):
        va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 1e-3:
            continue
        alpha = call(FN, st, va, vb)[0][0]
        pa = shapely.Polygon(world_vertices(va, st["pa"], st["tha"]))
        pb = shapely.Polygon(world_vertices(vb, st["pb"], st["thb"]))
        if alpha > 1:
            above += 1
            assert not pa.intersects(pb)
        if pa.intersects(pb):
            assert alpha <= 1
    assert above > 50  # the implication was exercised


def _compile(tmp_path, f: cs.Function) -> cs.Function:
    cc = shutil.which("gcc") or shutil.which("cc")
    assert cc is not None, "a C compiler is required (the build step needs one too)"
    cg = cs.CodeGenerator("seg2d_parity.c", {"with_header": True, "casadi_int": CFG.casadi_int})
    cg.add(f)
    cg.generate(str(tmp_path) + "/")
    so = tmp_path / "seg2d_parity.so"
    subprocess.run([cc, *CFG.cflags, "-o", str(so), str(tmp_path / "seg2d_parity.c"), "-lm"], check=True)
    return cs.external(f.name(), str(so))


def test_generated_c_matches_casadi(tmp_path) -> None:
    compiled = _compile(tmp_path, FN)
    rng = np.random.default_rng(7)
    for _ in range(100):
        va, vb, st = random_convex(rng), random_convex(rng), random_state(rng)
        if np.linalg.norm(st["wb"] - st["wa"]) < 0.05:
            continue
        for x, y in zip(call(FN, st, va, vb), call(compiled, st, va, vb), strict=True):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-14)
