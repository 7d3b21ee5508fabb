"""The symbolic scaling function of eq. 23: stability, strict convexity (Theorem 2) and the δ offset."""

from __future__ import annotations

import math

import casadi as cs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapes import random_convex_polygon

from codegen.polygon import lse_offset as sym_lse_offset
from codegen.polygon import polygon_scaling, signed_area_and_centroid, weighted_polygon_scaling
from runtime.solver.min_scaling import lse_offset

Z = cs.SX.sym("z", 2)


def _scaling_fn(n: int, n_max: int | None = None) -> cs.Function:
    n_max = n_max or n
    v = cs.SX.sym("v", 2, n_max)
    m = cs.SX.sym("m", n_max)
    k = cs.SX.sym("k")
    f = polygon_scaling(Z, v, m, k)
    return cs.Function("F", [Z, v, m, k], [f, cs.hessian(f, Z)[0]])


def _pad(v: np.ndarray, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    n = len(v)
    vp = np.vstack([v, np.repeat(v[-1:], n_max - n, axis=0)])
    mask = np.array([1.0 if (q < n - 1 or q == n_max - 1) else 0.0 for q in range(n_max)])
    return vp.T, mask


def test_padding_is_exact() -> None:
    """A polygon padded to n_max with masked edges has the same F as the unpadded one."""
    rng = np.random.default_rng(0)
    f8, f5 = _scaling_fn(8), _scaling_fn(5)
    for _ in range(50):
        v = random_convex_polygon(rng, 5)
        vp, m = _pad(v, 8)
        z = rng.uniform(-3, 3, 2)
        a = float(f8(z, vp, m, 20.0)[0])
        b = float(f5(z, v.T, np.ones(5), 20.0)[0])
        assert abs(a - b) <= 1e-13 * max(1, abs(b))


def test_centroid_matches_eq16() -> None:
    rng = np.random.default_rng(1)
    v = cs.SX.sym("v", 2, 6)
    area, c = signed_area_and_centroid(v)
    f = cs.Function("c", [v], [area, c])
    for _ in range(20):
        p = random_convex_polygon(rng, 6) + rng.uniform(-100, 100, 2)
        x, y = p[:, 0], p[:, 1]
        x1, y1 = np.roll(x, -1), np.roll(y, -1)
        cr = x * y1 - x1 * y
        a = cr.sum() / 2
        cx = ((x + x1) * cr).sum() / (6 * a)
        cy = ((y + y1) * cr).sum() / (6 * a)
        got_a, got_c = f(p.T)
        assert abs(float(got_a) - a) <= 1e-9 * abs(a)
        np.testing.assert_allclose(np.array(got_c).ravel(), [cx, cy], rtol=1e-10)


def _pairwise_hessian_terms(v: np.ndarray, z: np.ndarray, kappa: float) -> np.ndarray:
    """Rank-one terms u_ij with H = Σ u_ij u_ijᵀ (eqs. 24–29 in pairwise form).

    H = κ/U² · Σ_{i<j} w_i w_j (a_i − a_j)(a_i − a_j)ᵀ with a_i = F_i/b_i, w_i = exp(κ a_i·(z − c)).
    """
    n = len(v)
    x, y = v[:, 0], v[:, 1]
    cr = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cr.sum() / 2
    c = np.array([((x + np.roll(x, -1)) * cr).sum(), ((y + np.roll(y, -1)) * cr).sum()]) / (6 * area)
    vt = v - c
    nxt = np.roll(vt, -1, axis=0)
    f = np.column_stack([nxt[:, 1] - vt[:, 1], vt[:, 0] - nxt[:, 0]])
    b = vt[:, 0] * nxt[:, 1] - nxt[:, 0] * vt[:, 1]
    a = f / b[:, None]
    s = a @ (z - c)
    w = np.exp(kappa * (s - s.max()))
    u = w.sum()
    terms = [np.sqrt(kappa * w[i] * w[j]) / u * (a[i] - a[j]) for i in range(n) for j in range(i + 1, n)]
    return np.array(terms)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 8), kappa=st.floats(1.0, 100.0))
def test_theorem2_hessian_positive_definite(seed: int, n: int, kappa: float) -> None:
    """The generated Hessian equals Σ u uᵀ, whose determinant Σ_{k<l} (u_k × u_l)² (Cauchy–Binet) is > 0.

    Computing det this way keeps every term positive, so strict convexity is checked even where
    λ_min/λ_max ~ exp(−κ·gap) is below double precision (near vertices, where two edges dominate).
    """
    rng = np.random.default_rng(seed)
    v = random_convex_polygon(rng, n, float(rng.uniform(0.2, 5)))
    f = _scaling_fn(8)
    vp, m = _pad(v, 8)
    c = v.mean(axis=0)
    for _ in range(10):
        # within 1.5× the polygon: farther out the weights' ratios (∝ exp(−κ·gap)) underflow when squared
        z = c + rng.uniform(0, 1.5) * (v[rng.integers(n)] - c) + rng.uniform(-0.05, 0.05, 2) * np.ptp(v)
        _, h = f(z, vp, m, kappa)
        h = np.array(h)
        u = _pairwise_hessian_terms(v, z, kappa)
        h_pairs = u.T @ u
        np.testing.assert_allclose(h, h_pairs, rtol=1e-8, atol=1e-10 * np.abs(h_pairs).max())
        u = u / np.abs(u).max()
        cross = u[:, None, 0] * u[None, :, 1] - u[:, None, 1] * u[None, :, 0]
        det = 0.5 * np.sum(cross**2)
        assert np.trace(h_pairs) > 0 and det > 0, (z, kappa)


def test_stable_for_large_kappa_and_coordinates() -> None:
    rng = np.random.default_rng(2)
    f = _scaling_fn(8)
    for kappa in (200.0, 500.0):
        v = random_convex_polygon(rng, 6, 1.0) + 1e3
        vp, m = _pad(v, 8)
        for z in ([1e3, 1e3], [-1e3, 3e3], [0.0, 0.0]):
            val, h = f(np.array(z), vp, m, kappa)
            assert np.isfinite(float(val)) and np.all(np.isfinite(np.array(h)))


@pytest.mark.parametrize("offset", [lse_offset, sym_lse_offset], ids=["runtime", "codegen"])
def test_lse_offset_pinned_values(offset) -> None:
    """δ = ln(N)/κ (eq. 22) itself, not only the agreement of the runtime and codegen copies."""
    assert offset(4, 20.0) == math.log(4) / 20.0
    assert offset(3, 1.0) == math.log(3)
    assert offset(8, 20.0) == pytest.approx(0.10397207708399179, rel=1e-15)
    assert offset(6, 50.0) == pytest.approx(0.035835189384561100, rel=1e-15)
    assert offset(16, 0.5) == pytest.approx(5.545177444479562, rel=1e-15)


def test_delta_containment_on_random_polygons() -> None:
    """S ⊂ S_s* = {F ≤ 1 + δ} with δ = ln(N)/κ (eq. 22), and S_s = {F ≤ 1} ⊂ S (LSE ≥ max)."""
    rng = np.random.default_rng(3)
    f = _scaling_fn(8)
    for _ in range(200):
        n = int(rng.integers(3, 9))
        v = random_convex_polygon(rng, n, float(rng.uniform(0.2, 5)))
        kappa = float(rng.uniform(2, 100))
        delta = lse_offset(n, kappa)
        assert delta == sym_lse_offset(n, kappa)
        vp, m = _pad(v, 8)
        # points on the boundary of S: F ∈ [1, 1 + δ]
        i = rng.integers(0, n, 20)
        t = rng.uniform(0, 1, 20)[:, None]
        pts = v[i] * (1 - t) + v[(i + 1) % n] * t
        for p in pts:
            val = float(f(p, vp, m, kappa)[0])
            assert 1 - 1e-12 <= val <= 1 + delta + 1e-12
        # the bound is tight at vertices for large κ within a factor: F(vertex) > 1 (LSE > max)
        assert float(f(v[0], vp, m, kappa)[0]) > 1


def _weighted_fn(n_max: int) -> cs.Function:
    v = cs.SX.sym("v", 2, n_max)
    m = cs.SX.sym("m", n_max)
    k = cs.SX.sym("k")
    return cs.Function("Fw", [Z, v, m, k], [weighted_polygon_scaling(Z, v, m, k)])


def _gauge(v: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """max_i s_i (the polygon's exact scaling function about its centroid) and the smallest edge weight."""
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    cr = v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]
    c = np.array([np.sum((v[:, k] + np.roll(v[:, k], -1)) * cr) for k in (0, 1)]) / (6 * area)
    e = np.roll(v, -1, axis=0) - v
    nrm = np.c_[e[:, 1], -e[:, 0]]
    b = np.einsum("kd,kd->k", nrm, v - c)
    lengths = np.linalg.norm(e, axis=1)
    return float(np.max(nrm @ (z - c) / b)), float(lengths.min() / lengths.sum())


def test_weighted_padding_bounds() -> None:
    """max_i s_i + ln(w_min)/κ ≤ F_w ≤ max_i s_i (codegen/polygon.py): containment with δ = 0."""
    rng = np.random.default_rng(7)
    f = _weighted_fn(8)
    for _ in range(200):
        n = int(rng.integers(3, 9))
        v = random_convex_polygon(rng, n, float(rng.uniform(0.2, 5)))
        kappa = float(rng.uniform(2, 300))
        vp, m = _pad(v, 8)
        for z in rng.uniform(-6, 6, size=(5, 2)):
            g, w_min = _gauge(v, z)
            val = float(f(z, vp, m, kappa)[0])
            assert g + math.log(w_min) / kappa - 1e-12 <= val <= g + 1e-12 * max(1.0, abs(g))


def test_weighted_padding_is_continuous_through_vertex_changes() -> None:
    """A vertex inserted on an edge (collinear) leaves F_w unchanged, a vertex split into two by an edge of
    length ε changes it by O(ε); the uniform padding jumps by about ln((N+1)/N)/κ in both cases."""
    rng = np.random.default_rng(8)
    fw, fu = _weighted_fn(8), _scaling_fn(8)
    for _ in range(50):
        v = random_convex_polygon(rng, 5)
        kappa = float(rng.uniform(20, 200))
        t = float(rng.uniform(0.2, 0.8))
        on_edge = np.insert(v, 1, (1 - t) * v[0] + t * v[1], axis=0)
        z = rng.uniform(-2, 2, 2)
        a = float(fw(z, *_pad(v, 8), kappa)[0])
        assert abs(a - float(fw(z, *_pad(on_edge, 8), kappa)[0])) <= 1e-12 * max(1.0, abs(a))
        mid = 0.5 * (v[0] + v[1])  # on the split edge, where its term is the largest: the uniform LSE jumps
        jump = float(fu(mid, *_pad(on_edge, 8), kappa)[0]) - float(fu(mid, *_pad(v, 8), kappa)[0])
        assert jump > 0.1 / kappa
        # cut corner 2 by an edge of length ~ε (a vertex becomes two, as at a face-parallel direction)
        t1, t2 = v[2] - v[1], v[3] - v[2]
        for eps in (1e-4, 1e-6, 1e-8):
            cut = np.insert(v, 3, v[2] + eps * t2 / np.linalg.norm(t2), axis=0)
            cut[2] = v[2] - eps * t1 / np.linalg.norm(t1)
            a, b = float(fw(z, *_pad(v, 8), kappa)[0]), float(fw(z, *_pad(cut, 8), kappa)[0])
            assert abs(a - b) <= 1e3 * eps


@pytest.mark.parametrize("offset", [lse_offset, sym_lse_offset], ids=["runtime", "codegen"])
def test_lse_offset_of_the_weighted_padding_is_zero(offset) -> None:
    assert offset(6, 100.0, "weighted") == 0.0
    assert offset(6, 100.0, "uniform") == offset(6, 100.0) == math.log(6) / 100.0
