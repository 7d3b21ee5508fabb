"""α* solver: agreement with IPOPT, gradients by finite differences, invariances, warm start, bad input."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapes import random_convex_polygon, random_pair

from codegen.reference import dual_lower_bound, ipopt_min_scaling, ipopt_min_scaling_epigraph, upper_bound
from runtime import min_scaling
from runtime.errors import (
    DegeneratePolygonError,
    InvalidParameterError,
    NonConvexPolygonError,
    NonFiniteInputError,
    TooManyVerticesError,
)

N_IPOPT = int(os.environ.get("DPCBF_N_IPOPT_PAIRS", "10000"))


def _kappa(rng: np.random.Generator, lo: float = 5.0, hi: float = 100.0) -> float:
    return float(10 ** rng.uniform(np.log10(lo), np.log10(hi)))


def _check_against_reference(solver, seed: int, kappa_range: tuple[float, float], reference) -> None:
    """N_IPOPT random pairs: every pair converges; α* matches ``reference`` (IPOPT) to 1e-8 where it succeeds
    (≥ 98 % of pairs), else the duality certificate g(λ*) ≤ α* ≤ max(F_A, F_B)(z*) to 1e-8."""
    rng = np.random.default_rng(seed)
    n_ipopt_fail, n_overlap, worst = 0, 0, 0.0
    failures = []
    for k in range(N_IPOPT):
        a, b = random_pair(rng)
        kappa = _kappa(rng, *kappa_range)
        r = solver.polygons(a, b, kappa, gradients=False)
        if not r.converged:
            failures.append((k, r.status))
            continue
        n_overlap += r.alpha < 1
        ref = reference(a, b, kappa)
        if ref.success:
            err = abs(r.alpha - ref.alpha) / max(1.0, abs(ref.alpha))
        else:
            n_ipopt_fail += 1
            lo = dual_lower_bound(a, b, kappa, r.lam, r.z)
            hi = upper_bound(a, b, kappa, r.z)
            err = max(abs(hi - r.alpha), abs(r.alpha - lo)) / max(1.0, abs(r.alpha))
        worst = max(worst, err)
        assert err <= 1e-8, (k, r.alpha, ref.alpha, ref.success, kappa)
    assert not failures, f"solver failed on {len(failures)} pairs: {failures[:5]}"
    assert n_ipopt_fail <= 0.02 * N_IPOPT, f"IPOPT failed on {n_ipopt_fail} pairs"
    assert 0.1 * N_IPOPT < n_overlap < 0.9 * N_IPOPT  # both regimes are exercised
    print(f"\nκ {kappa_range[0]:g}–{kappa_range[1]:g}: worst relative α* error {worst:.2e}; "
          f"IPOPT failures certified by duality {n_ipopt_fail}/{N_IPOPT}; overlapping {n_overlap}/{N_IPOPT}")


@pytest.mark.slow
def test_matches_ipopt_on_random_pairs(solver) -> None:
    """≥ 10,000 random pairs (3–8 vertices, sizes over two decades, poses, overlap and not, κ 5–100).

    Every pair must converge. Where IPOPT succeeds (≥ 98 % of pairs) α* must match it to 1e-8; where it
    stops at its iteration limit, α* is certified instead by weak duality: g(λ*) ≤ α* ≤ max(F_A, F_B)(z*),
    both bounds evaluated by CasADi/IPOPT independently of the generated solver, must agree to 1e-8.
    """
    _check_against_reference(solver, 2026, (5.0, 100.0), ipopt_min_scaling)


@pytest.mark.slow
def test_matches_ipopt_at_high_kappa(solver) -> None:
    """The same suite at κ log-uniform in [100, 3000] (issue 9 item 6), against the epigraph reference.

    The reference of the test above fails at these κ (measured on 300 pairs: all three of its IPOPT attempts
    stop at the iteration limit on 15 %, ending infeasible with α → 0; :mod:`codegen.reference`), which
    would break the 2 % bound (and took 79 s for those 300 pairs), so the reference is
    :func:`~codegen.reference.ipopt_min_scaling_epigraph`: the same problem with κ moved out of the
    exponent, same IPOPT tol 1e-11. Tolerance 1e-8 relative, as above, i.e. the same agreement: measured at
    N = 10,000 (seed 2027), worst 6.6e-11 (IPOPT's tol and the solver's are 1e-11), 14 IPOPT failures
    certified by duality, 25 % overlapping pairs, 149 s wall on the 2-core CI-like machine.
    """
    _check_against_reference(solver, 2027, (100.0, 3000.0), ipopt_min_scaling_epigraph)


def _fd_grad(fun, v: np.ndarray, h: float) -> np.ndarray:
    g = np.zeros_like(v)
    for idx in np.ndindex(v.shape):
        vp, vm = v.copy(), v.copy()
        vp[idx] += h
        vm[idx] -= h
        g[idx] = (fun(vp) - fun(vm)) / (2 * h)
    return g


def test_gradients_match_finite_differences(solver) -> None:
    rng = np.random.default_rng(7)
    for _ in range(60):
        a, b = random_pair(rng)
        kappa = float(rng.uniform(5, 40))
        r = solver.polygons(a, b, kappa, dz=True)
        scale = np.ptp(np.vstack([a, b]))
        h = 1e-6 * scale
        ga = _fd_grad(lambda v: solver.polygons(v, b, kappa, gradients=False).alpha, a, h)
        gb = _fd_grad(lambda v: solver.polygons(a, v, kappa, gradients=False).alpha, b, h)
        for got, fd in ((r.grad_a, ga), (r.grad_b, gb)):
            np.testing.assert_allclose(got, fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))
        # dz*/dθ as well (the KKT system, eq. 12)
        dza = np.stack([_fd_grad(lambda v, k=k: solver.polygons(v, b, kappa, gradients=False).z[k], a, h)
                        for k in range(2)])
        # z* itself is converged to ~1e-10, so its central difference is good to ~1e-4 only
        np.testing.assert_allclose(r.dz_a, dza, rtol=2e-3, atol=1e-3 * max(1.0, np.max(np.abs(dza))))


def test_envelope_equals_kkt_sensitivity(solver) -> None:
    """dα*/dθ from eq. 11–13 equals the envelope form λ∂F_A/∂θ + (1−λ)∂F_B/∂θ at the optimum."""
    rng = np.random.default_rng(8)
    for _ in range(200):
        a, b = random_pair(rng)
        kappa = float(rng.uniform(5, 60))
        r = solver.polygons(a, b, kappa)
        ka, kb, _, _ = solver.kkt_sensitivity(a, b, kappa, r.z, r.lam)
        s = max(np.max(np.abs(r.grad_a)), np.max(np.abs(r.grad_b)))
        np.testing.assert_allclose(ka, r.grad_a, rtol=1e-6, atol=1e-7 * s)
        np.testing.assert_allclose(kb, r.grad_b, rtol=1e-6, atol=1e-7 * s)


polygon_strategy = st.builds(
    lambda seed, n, size: random_convex_polygon(np.random.default_rng(seed), n, size),
    st.integers(0, 2**32 - 1), st.integers(3, 8), st.floats(0.1, 10.0),
)


@settings(max_examples=200, deadline=None)
@given(a=polygon_strategy, b=polygon_strategy, dx=st.floats(-20, 20), dy=st.floats(-20, 20),
       kappa=st.floats(5, 100), theta=st.floats(0, 2 * np.pi), shift=st.floats(-50, 50))
def test_symmetry_and_rigid_motion_invariance(solver, a, b, dx, dy, kappa, theta, shift) -> None:
    b = b + [dx, dy]
    if np.allclose(a.mean(0), b.mean(0), atol=1e-6):
        return
    r = solver.polygons(a, b, kappa)
    assert r.converged
    swapped = solver.polygons(b, a, kappa)
    assert swapped.alpha == pytest.approx(r.alpha, rel=1e-9, abs=1e-12)
    gscale = max(np.abs(r.grad_a).max(), np.abs(r.grad_b).max())
    np.testing.assert_allclose(swapped.grad_a, r.grad_b, rtol=1e-6, atol=1e-8 * gscale)
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    moved = solver.polygons(a @ rot.T + shift, b @ rot.T + shift, kappa)
    assert moved.alpha == pytest.approx(r.alpha, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(moved.z, r.z @ rot.T + shift, atol=1e-6 * (1 + np.abs(r.z).max()))
    # gradients rotate with the shapes
    np.testing.assert_allclose(moved.grad_a, r.grad_a @ rot.T, rtol=1e-5, atol=1e-7 * np.abs(r.grad_a).max())


def test_warm_start_same_answer_fewer_iterations(solver) -> None:
    rng = np.random.default_rng(3)
    a, b = random_pair(rng, overlap=False)
    cold = solver.polygons(a, b, 20.0)
    moved = b + 1e-3
    warm = solver.polygons(a, moved, 20.0, warm_start=cold)
    ref = solver.polygons(a, moved, 20.0)
    assert warm.alpha == pytest.approx(ref.alpha, rel=1e-12)
    assert warm.flags & 1 and warm.iterations <= ref.iterations
    assert warm.iterations <= 3


def test_bad_warm_start_falls_back_to_cold(solver) -> None:
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    r = solver.polygons(sq, sq + [4.0, 0.3], 20.0, warm_start=[1e6, -1e6, 0.5])
    ref = solver.polygons(sq, sq + [4.0, 0.3], 20.0)
    assert r.converged and r.alpha == pytest.approx(ref.alpha, rel=1e-10)


def test_clockwise_input_is_reordered_and_gradients_follow(solver) -> None:
    rng = np.random.default_rng(4)
    a, b = random_pair(rng)
    r = solver.polygons(a, b, 20.0)
    rc = solver.polygons(a[::-1], b[::-1], 20.0)
    assert rc.alpha == pytest.approx(r.alpha, rel=1e-12)
    np.testing.assert_allclose(rc.grad_a, r.grad_a[::-1], rtol=1e-9, atol=1e-12)


def test_variable_vertex_count_one_artifact(solver) -> None:
    """3 … n_max vertices through the same compiled function; a square given with 4 or as 4 of 8."""
    rng = np.random.default_rng(5)
    for n in range(3, solver.n_max + 1):
        a = random_convex_polygon(rng, n)
        r = solver.polygons(a, a + 5.0, 10.0)
        assert r.converged and r.grad_a.shape == (n, 2)


@pytest.mark.parametrize(
    "verts, err, msg",
    [
        ([[0, 0], [1, 0]], DegeneratePolygonError, "fewer than 3"),
        ([[0, 0], [1, 0], [2, 0]], DegeneratePolygonError, "collinear"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], DegeneratePolygonError, "duplicate"),
        ([[0, 0], [2, 0], [0.5, 0.5], [0, 2]], NonConvexPolygonError, "convex"),
        ([[0, 0], [1, np.nan], [0, 1]], NonFiniteInputError, "NaN"),
        ([[0, 0], [0.5, 0.0], [1, 0], [1, 1], [0, 1]], DegeneratePolygonError, "collinear"),
        ([[0, 0], [1, 0], [0.5, 0.0], [1, 1], [0, 1]], NonConvexPolygonError, "convex"),  # folds back
        (np.column_stack([np.cos(np.arange(5) * 4 * np.pi / 5), np.sin(np.arange(5) * 4 * np.pi / 5)]),
         NonConvexPolygonError, "convex"),  # a pentagram: left turns only, but winds twice
        (np.column_stack([np.cos(np.linspace(0, 6, 12)), np.sin(np.linspace(0, 6, 12))]),
         TooManyVerticesError, "n_max"),
    ],
)
def test_bad_polygons_raise_typed_errors(verts, err, msg) -> None:
    good = np.array([[5.0, 0.0], [6.0, 0.0], [6.0, 1.0]])
    with pytest.raises(err, match=msg):
        min_scaling(np.asarray(verts, dtype=float), good)
    if err is not TooManyVerticesError:
        with pytest.raises(err, match="shape B"):
            min_scaling(good, np.asarray(verts, dtype=float))


def test_bad_kappa() -> None:
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    for k in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(InvalidParameterError):
            min_scaling(sq, sq + 3, kappa=k)


def test_balls_closed_form(solver) -> None:
    """Two balls F = |z − c|²/r²: α* = (d / (r_A + r_B))², z on the segment between centres."""
    rng = np.random.default_rng(9)
    for _ in range(50):
        ra, rb = rng.uniform(0.1, 3, 2)
        ca, cb = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        d = np.linalg.norm(cb - ca)
        r = solver.ellipses([*ca, 1 / ra**2, 0, 1 / ra**2], [*cb, 1 / rb**2, 0, 1 / rb**2])
        assert r.converged
        assert r.alpha == pytest.approx((d / (ra + rb)) ** 2, rel=1e-10)
        np.testing.assert_allclose(r.z, ca + ra / (ra + rb) * (cb - ca), atol=1e-8 * (1 + d))


def test_polygon_ellipse_gradients(solver) -> None:
    rng = np.random.default_rng(10)
    for _ in range(30):
        a = random_convex_polygon(rng, int(rng.integers(3, 9)), 1.0)
        e = np.array([*rng.uniform(-4, 4, 2), 2.0, 0.3, 1.0])
        r = solver.polygon_ellipse(a, e, 15.0)
        assert r.converged
        g = _fd_grad(lambda v: solver.polygon_ellipse(v, e, 15.0).alpha, a, 1e-6)
        np.testing.assert_allclose(r.grad_a, g, rtol=1e-5, atol=1e-6 * np.abs(g).max())
        ge = _fd_grad(lambda v: solver.polygon_ellipse(a, v, 15.0).alpha, e, 1e-6)
        np.testing.assert_allclose(r.grad_b, ge, rtol=1e-5, atol=1e-6 * np.abs(ge).max())


def test_never_nan_on_extreme_but_valid_input(solver) -> None:
    """κ up to 200 and coordinates up to 1e3: finite α* and gradients."""
    rng = np.random.default_rng(11)
    for kappa in (5.0, 50.0, 200.0):
        for _ in range(50):
            a, b = random_pair(rng)
            off = rng.uniform(-1e3, 1e3, 2)
            r = solver.polygons(a + off, b + off, kappa)
            assert r.converged and np.isfinite(r.alpha)
            assert np.all(np.isfinite(r.grad_a)) and np.all(np.isfinite(r.grad_b))


def test_batch_equals_single_calls(solver) -> None:
    rng = np.random.default_rng(12)
    pairs = [random_pair(rng) for _ in range(40)]
    res = solver.batch([a for a, _ in pairs], [b for _, b in pairs], 15.0)
    assert res.converged.all()
    for i, (a, b) in enumerate(pairs):
        one = solver.polygons(a, b, 15.0)
        assert res.alpha[i] == one.alpha and res.iterations[i] == one.iterations
        np.testing.assert_array_equal(res.grad_a[i], one.grad_a)
        np.testing.assert_array_equal(res.grad_b[i], one.grad_b)


def test_batch_names_the_bad_pair(solver) -> None:
    good = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    bad = np.array([[0.0, 0.0], [2.0, 0.0], [0.5, 0.5], [0.0, 2.0]])
    with pytest.raises(NonConvexPolygonError, match="pair 1, shape B"):
        solver.batch([good, good], [good + 3, bad + 3])


def test_check_raises_on_non_convergence(solver) -> None:
    """An iteration cap too small for a cold start is reported (converged False) and check() raises."""
    from runtime.errors import NotConvergedError
    from runtime.solver.min_scaling import MinScalingSolver

    capped = MinScalingSolver(max_iter=1, library=solver.lib)
    rng = np.random.default_rng(13)
    a, b = random_pair(rng, overlap=False)
    r = capped.polygons(a, b, 60.0)
    if r.converged:  # a lucky pair: find one that needs more than one step per phase
        for _ in range(50):
            a, b = random_pair(rng, overlap=False)
            r = capped.polygons(a, b, 60.0)
            if not r.converged:
                break
    assert not r.converged and r.grad_a is None and np.isfinite(r.alpha)
    with pytest.raises(NotConvergedError, match="did not converge"):
        r.check()
    assert solver.polygons(a, b, 60.0).check().converged
