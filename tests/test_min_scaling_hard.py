"""Hard but valid α* inputs (issue 10 items 6–7): far-apart pairs, sharp κ, thin and sliver shapes, extreme
scales. Every answer is checked against a reference independent of the generated solver:

* far or sharp pairs (κα ≫ 1): the hard-max problem min α s.t. a_i·(z − c) ≤ α is a linear program (scipy
  HiGHS here), and since max ≤ LSE ≤ max + ln(N)/κ (eq. 22) its optimum brackets the padded one:
  α_LP ≤ α* ≤ α_LP + ln(N_max)/κ — a relative width of ~1e-9 at these κα;
* near pairs: the duality certificate of :mod:`codegen.reference` (CasADi/IPOPT),
  g(λ) ≤ α* ≤ max(F_A, F_B)(z), evaluated at the solver's (z, λ).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from shapes import random_pair

from codegen.reference import dual_lower_bound, upper_bound
from runtime.solver.min_scaling import MinScaling, MinScalingSolver

TRI = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
OCTAGON = np.column_stack([np.cos(np.arange(8) * np.pi / 4 + 0.1), np.sin(np.arange(8) * np.pi / 4 + 0.1)])


def _thin_triangle() -> np.ndarray:
    """A 1.63 m long triangle with a 4e-4 m edge next to the octagon (failed at every κ in 20..500 before)."""
    p0, th, length, w = np.array([-2.13504232, 2.69189668]), 5.971939531762716, 1.6331005491607187, 0.3118
    u = np.array([np.cos(th), np.sin(th)])
    n = np.array([-u[1], u[0]])
    return np.array([p0, p0 + 4e-4 * n, p0 + length * u + w * 4e-4 * n])


THIN = _thin_triangle()
SLIVER = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1e-7], [0.0, 1e-7]])  # 10 × 1e-7 m


def _halfplanes(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a_i (eq. 14, 17 normalised: a_i·(z − c) ≤ 1 inside) and the centroid c of a CCW polygon."""
    x, y = v[:, 0] - v[0, 0], v[:, 1] - v[0, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    c = np.array([((x + x1) * cr).sum(), ((y + y1) * cr).sum()]) / (3 * cr.sum()) + v[0]
    w = v - c
    w1 = np.roll(w, -1, axis=0)
    f = np.column_stack([w1[:, 1] - w[:, 1], w[:, 0] - w1[:, 0]])
    b = w[:, 0] * w1[:, 1] - w1[:, 0] * w[:, 1]
    return f / b[:, None], c


def _ccw(v: np.ndarray) -> np.ndarray:
    x, y = v[:, 0], v[:, 1]
    return v if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0 else v[::-1]


def lp_alpha(va: np.ndarray, vb: np.ndarray) -> float:
    """min α s.t. max_i a_i·(z − c_A) ≤ α, max_j b_j·(z − c_B) ≤ α (κ → ∞), in a frame scaled to O(1).

    HiGHS finds the optimal vertex; α is then solved exactly from its three active constraints (the LP's
    own tolerances are absolute, too loose for α ~ 1e8).
    """
    va, vb = _ccw(np.asarray(va, float)), _ccw(np.asarray(vb, float))
    o = 0.5 * (va.mean(0) + vb.mean(0))
    s = np.abs(np.vstack([va, vb]) - o).max()
    rows, rhs = [], []
    for v in (va, vb):
        a, c = _halfplanes((v - o) / s)
        rows.append(np.column_stack([a, -np.ones(len(a))]))
        rhs.append(a @ c)
    g, h = np.vstack(rows), np.concatenate(rhs)
    res = linprog([0, 0, 1], A_ub=g, b_ub=h, bounds=[(None, None)] * 3, method="highs")
    assert res.status == 0, res.message
    act = np.argsort(h - g @ res.x)[:3]
    x = np.linalg.solve(g[act], h[act])
    assert np.all(g @ x - h <= 1e-12 * max(1.0, abs(x[2]))), "the refined vertex is not feasible"
    return float(x[2])


def assert_in_lp_bracket(r: MinScaling, va: np.ndarray, vb: np.ndarray, kappa: float) -> None:
    assert r.converged, (r.status, r.iterations, r.flags)
    lo = lp_alpha(va, vb)
    hi = lo + math.log(max(len(va), len(vb))) / kappa
    # Shapes far from the pair's midpoint are known there to one ulp of the distance only: α is then as
    # accurate as ε·(distance / size), the conditioning of the input (4e-7 for 0.15 m at 5e6 m), not better.
    pts = np.vstack([va, vb])
    size = min(np.ptp(va, axis=0).max(), np.ptp(vb, axis=0).max())
    cond = np.abs(pts - 0.5 * (va.mean(0) + vb.mean(0))).max() / size
    eps = (1e-9 + 64 * np.finfo(float).eps * cond) * max(1.0, lo)
    assert lo - eps <= r.alpha <= hi + eps, (r.alpha, lo, hi)


def assert_certified(r: MinScaling, va: np.ndarray, vb: np.ndarray, kappa: float, rel: float = 1e-9) -> None:
    """Weak duality at the solver's own (z, λ): g(λ) ≤ α* ≤ max(F_A, F_B)(z) = reported α, gap ≤ rel."""
    assert r.converged, (r.status, r.iterations, r.flags)
    hi = upper_bound(va, vb, kappa, r.z)
    lo = dual_lower_bound(va, vb, kappa, r.lam, r.z)
    scale = max(1.0, abs(r.alpha))
    assert abs(hi - r.alpha) <= 1e-12 * scale, (hi, r.alpha)
    assert hi - lo <= rel * scale, (r.alpha, lo, hi)


def test_triangle_vs_unit_square_1e6_m_apart_at_kappa_1e4(solver: MinScalingSolver) -> None:
    b = SQUARE + [1e6, 0.0]
    r = solver.polygons(TRI, b, 1e4)
    assert_in_lp_bracket(r, TRI, b, 1e4)
    assert r.grad_a is not None and np.all(np.isfinite(r.grad_a)) and np.all(np.isfinite(r.grad_b))


@pytest.mark.parametrize("dist, kappa", [(1e5, 1e4), (1e6, 1e4), (1e7, 200.0), (1e8, 20.0)])
def test_far_random_pairs_converge_to_the_lp_bracket(solver: MinScalingSolver, dist: float,
                                                     kappa: float) -> None:
    rng = np.random.default_rng(int(dist) % 1000 + int(kappa))
    for _ in range(25):
        a, b = random_pair(rng)
        th = rng.uniform(0, 2 * np.pi)
        b = b - b.mean(0) + a.mean(0) + dist * np.array([np.cos(th), np.sin(th)])
        assert_in_lp_bracket(solver.polygons(a, b, kappa), a, b, kappa)


def test_thin_triangle_near_octagon_every_kappa_20_to_500(solver: MinScalingSolver) -> None:
    """Converges at every integer κ in [20, 500]; certified by duality at every 20th."""
    for k in range(20, 501):
        r = solver.polygons(OCTAGON, THIN, float(k))
        assert r.converged, (k, r.status, r.iterations, r.flags)
        if k % 20 == 0:
            assert_certified(r, OCTAGON, THIN, float(k))


@pytest.mark.parametrize("offset", [(3.0, 1.0), (12.0, 0.0), (4.0, -0.5), (-2.0, 3.0)])
def test_sliver_never_claims_false_accuracy(solver: MinScalingSolver, offset: tuple[float, float]) -> None:
    """10 × 1e-7 m against a unit square at κ = 1e4: converged means certified to 1e-9 (tol 1e-11 on α up to
    roundoff), otherwise it must say not converged and hand out no gradients."""
    b = SQUARE + offset
    r = solver.polygons(SLIVER, b, 1e4)
    if r.converged:
        assert_certified(r, SLIVER, b, 1e4)
    else:
        assert r.status != "converged" and r.grad_a is None
        with pytest.raises(Exception, match="did not converge"):
            r.check()


@pytest.mark.parametrize("scale", [2.0**-400, 1e-150, 1e-6, 1e6, 1e90])
def test_extreme_scales_give_the_same_alpha(solver: MinScalingSolver, scale: float) -> None:
    """α* is invariant under a common scaling; dα*/dθ scales by 1/s, dz*/dθ not at all (normalised solve).

    (Above ~1e100 m the polygon check's centroid, a cubic in the raw coordinates, overflows first.)"""
    rng = np.random.default_rng(17)
    for _ in range(10):
        a, b = random_pair(rng)
        r = solver.polygons(a, b, 20.0, dz=True)
        rs = solver.polygons(a * scale, b * scale, 20.0, dz=True)
        assert rs.converged and rs.alpha == pytest.approx(r.alpha, rel=1e-9)
        np.testing.assert_allclose(rs.z / scale, r.z, rtol=1e-9, atol=1e-9 * np.abs(r.z).max())
        np.testing.assert_allclose(rs.grad_a * scale, r.grad_a, rtol=1e-7, atol=1e-9 * np.abs(r.grad_a).max())
        np.testing.assert_allclose(rs.dz_b, r.dz_b, rtol=1e-6, atol=1e-8 * np.abs(r.dz_b).max())


def test_ellipse_gradients_follow_the_normalisation(solver: MinScalingSolver) -> None:
    """Polygon–ellipse and ellipse–ellipse far from the origin and at a large scale: dα/dc scales by 1/s,
    dα/dP by s² (P ~ 1/s²), checked against central differences."""
    a = OCTAGON * 3.0 + [1e4, -2e4]
    e = np.array([1e4 + 9.0, -2e4 + 1.0, 0.5, 0.1, 0.2])
    r = solver.polygon_ellipse(a, e, 30.0)
    assert r.converged
    for k in range(5):
        h = 1e-6 * (max(abs(e[k]), 0.1) if k >= 2 else 1.0)
        ep, em = e.copy(), e.copy()
        ep[k] += h
        em[k] -= h
        fd = (solver.polygon_ellipse(a, ep, 30.0).alpha - solver.polygon_ellipse(a, em, 30.0).alpha) / (2 * h)
        assert r.grad_b[k] == pytest.approx(fd, rel=1e-5, abs=1e-8 * np.abs(r.grad_b).max())
    ea = np.array([1e4, -2e4, 0.25, 0.0, 1.0])
    re = solver.ellipses(ea, e)
    assert re.converged
    for k in range(5):
        h = 1e-6 * (max(abs(ea[k]), 0.1) if k >= 2 else 1.0)
        ep, em = ea.copy(), ea.copy()
        ep[k] += h
        em[k] -= h
        fd = (solver.ellipses(ep, e).alpha - solver.ellipses(em, e).alpha) / (2 * h)
        assert re.grad_a[k] == pytest.approx(fd, rel=1e-5, abs=1e-8 * np.abs(re.grad_a).max())
