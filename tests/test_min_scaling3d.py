"""The NumPy 3D α* of two LogSumExp-padded polytopes (runtime/solver/min_scaling3d.py) against scipy on the
same smooth problem, the containment bounds against the LP α*_S of the boxes, the envelope gradient by
central differences, warm starts and typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog, minimize
from scipy.spatial.transform import Rotation

from runtime.barriers.baselines.min_scaling_hocbf3d import MinScalingHocbf3D, _turn
from runtime.errors import InvalidParameterError, NonFiniteInputError, NotConvergedError
from runtime.geometry.polytope import ConvexPolytope
from runtime.solver.min_scaling3d import MinScaling3D, face_rows, lse_offset3d


def _scene(rng: np.random.Generator, spread: float = 0.2):
    a = ConvexPolytope.box(*rng.uniform(0.03, 0.3, 3))
    b = ConvexPolytope.box(*rng.uniform(0.03, 0.3, 3))
    ra = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    rb = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    return a, ra, rng.normal(0, spread, 3), b, rb, rng.normal(0, spread, 3)


def _rows(shape: ConvexPolytope, rot: np.ndarray) -> np.ndarray:
    return face_rows(shape.normals, shape.offsets) @ rot.T


def _lse(w, c, z, k):
    s = k * (w @ (z - c))
    m = s.max()
    return (m + math.log(np.exp(s - m).sum())) / k


def _lse_grad(w, c, z, k):
    s = k * (w @ (z - c))
    p = np.exp(s - s.max())
    return (p / p.sum()) @ w


def _scipy_alpha(wa, pa, wb, pb, k, z0):
    """min α s.t. F_A(z) ≤ α, F_B(z) ≤ α by SLSQP (an independent solver of the same smooth problem)."""
    x0 = np.r_[z0, max(_lse(wa, pa, z0, k), _lse(wb, pb, z0, k)) + 0.01]
    cons = [{"type": "ineq", "fun": lambda x, w=w, c=c: x[3] - _lse(w, c, x[:3], k),
             "jac": lambda x, w=w, c=c: np.r_[-_lse_grad(w, c, x[:3], k), 1.0]}
            for w, c in ((wa, pa), (wb, pb))]
    res = minimize(lambda x: x[3], x0, jac=lambda x: np.r_[0.0, 0.0, 0.0, 1.0], method="SLSQP",
                   constraints=cons, options={"ftol": 1e-13, "maxiter": 1000})
    x = res.x
    feas = max(_lse(wa, pa, x[:3], k), _lse(wb, pb, x[:3], k)) - x[3]
    assert res.success or feas < 1e-9, res.message  # SLSQP may stop in rounding at a feasible optimum
    return max(float(x[3]), float(x[3]) + feas)


def _lp_alpha(wa, pa, wb, pb):
    """α*_S of the boxes themselves: min α s.t. w_i·(z − p) ≤ α for both (the hard LP)."""
    rows = np.vstack([np.c_[wa, -np.ones(len(wa))], np.c_[wb, -np.ones(len(wb))]])
    rhs = np.r_[wa @ pa, wb @ pb]
    res = linprog([0, 0, 0, 1.0], A_ub=rows, b_ub=rhs, bounds=[(None, None)] * 4, method="highs")
    assert res.status == 0
    return float(res.x[3])


@pytest.mark.parametrize("seed", range(40))
def test_alpha_against_scipy_and_lp(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, ra, pa, b, rb, pb = _scene(rng)
    k = float(rng.choice([5.0, 20.0, 100.0]))
    wa, wb = _rows(a, ra), _rows(b, rb)
    r = MinScaling3D().solve(wa, pa, wb, pb, k)
    # the KKT point: both constraints active, stationarity, λ ∈ [0, 1]
    assert 0.0 <= r.lam <= 1.0
    assert r.alpha == pytest.approx(max(_lse(wa, pa, r.z, k), _lse(wb, pb, r.z, k)), abs=1e-10)
    ref = _scipy_alpha(wa, pa, wb, pb, k, r.z + 0.01)
    assert r.alpha == pytest.approx(ref, abs=1e-7)
    # containment: α*_S − δ ≤ α̃ ≤ α*_S
    lp, delta = _lp_alpha(wa, pa, wb, pb), lse_offset3d(6, k)
    assert lp - delta - 1e-9 <= r.alpha - delta <= lp + 1e-9


def _assert_containment(seed: int, k: float, spread: float) -> None:
    """α*_S − δ ≤ α̃ ≤ α*_S on the seeded random pair (the LP gives α*_S of the boxes themselves)."""
    rng = np.random.default_rng(seed)
    a, ra, pa, b, rb, pb = _scene(rng, spread)
    wa, wb = _rows(a, ra), _rows(b, rb)
    alpha = MinScaling3D().solve(wa, pa, wb, pb, k).alpha - lse_offset3d(6, k)
    lp = _lp_alpha(wa, pa, wb, pb)
    assert lp - lse_offset3d(6, k) - 1e-9 <= alpha <= lp + 1e-9


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([5.0, 20.0, 60.0]), st.floats(0.02, 1.0))
def test_containment_hypothesis(seed: int, k: float, spread: float) -> None:
    _assert_containment(seed, k, spread)


@pytest.mark.parametrize("seed, k, spread", [(0, 60.0, 1.0), (82587740, 200.0, 0.42570362560718533),
                                             (276156266, 200.0, 0.3929882012171011),
                                             (1715841680, 200.0, 0.8806546772894797)])
def test_singular_outer_hessian_bisects_instead_of_raising(seed: int, k: float, spread: float) -> None:
    """Pairs on which the bracketed outer step met a singular ∇²G_λ (numpy's LinAlgError escaped before):
    the step bisects λ and the solve meets the containment bound (the first case is hypothesis's find)."""
    _assert_containment(seed, k, spread)


@pytest.mark.parametrize("seed", range(15))
def test_envelope_gradient_by_central_differences(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    a, ra, pa, b, rb, pb = _scene(rng)
    k, s, e = 20.0, MinScaling3D(), 1e-6
    r = s.solve(_rows(a, ra), pa, _rows(b, rb), pb, k)
    grad = np.r_[r.grad_pa, r.grad_wa, r.grad_pb, r.grad_wb]
    fd = np.zeros(12)
    for i in range(12):
        d = np.zeros(12)
        d[i] = e

        def at(sign: float, d=d):
            x = sign * d
            return s.solve(_rows(a, _turn(ra, x[3:6])), pa + x[:3], _rows(b, _turn(rb, x[9:12])), pb + x[6:9],
                           k, r).alpha

        fd[i] = (at(1.0) - at(-1.0)) / (2 * e)
    assert np.allclose(grad, fd, atol=1e-5 * (1 + np.abs(fd).max()))
    # translating both bodies together leaves α* unchanged
    assert np.allclose(r.grad_pa + r.grad_pb, 0.0, atol=1e-9)


def test_warm_start_agrees_and_is_cheaper() -> None:
    rng = np.random.default_rng(7)
    a, ra, pa, b, rb, pb = _scene(rng)
    s = MinScaling3D()
    cold = s.solve(_rows(a, ra), pa, _rows(b, rb), pb, 20.0)
    moved = pa + 1e-3
    warm = s.solve(_rows(a, ra), moved, _rows(b, rb), pb, 20.0, cold)
    again = s.solve(_rows(a, ra), moved, _rows(b, rb), pb, 20.0)
    assert warm.alpha == pytest.approx(again.alpha, abs=1e-12)
    assert warm.iterations < again.iterations
    # a warm start from a far-away solution still converges (cold retry)
    far = s.solve(_rows(a, ra), pa + 5.0, _rows(b, rb), pb, 20.0, cold)
    fresh = s.solve(_rows(a, ra), pa + 5.0, _rows(b, rb), pb, 20.0)
    assert far.alpha == pytest.approx(fresh.alpha, abs=1e-10)


def test_concentric_boxes() -> None:
    """A small box at the centre of a large one: z* is the common centre, α* = min F = ln 6/κ, and by
    symmetry every gradient vanishes."""
    a, b = ConvexPolytope.box(0.01, 0.02, 0.03), ConvexPolytope.box(1.0, 1.0, 1.0)
    r = MinScaling3D().solve(_rows(a, np.eye(3)), np.zeros(3), _rows(b, np.eye(3)), np.zeros(3), 20.0)
    assert 0.0 <= r.lam <= 1.0
    assert r.alpha == pytest.approx(math.log(6) / 20.0, abs=1e-12)
    assert np.allclose(np.r_[r.grad_pa, r.grad_wa, r.grad_pb, r.grad_wb], 0.0, atol=1e-9)


def test_typed_errors() -> None:
    box = ConvexPolytope.box(0.1, 0.1, 0.1)
    w = _rows(box, np.eye(3))
    s = MinScaling3D()
    with pytest.raises(NonFiniteInputError):
        s.solve(w, np.array([np.nan, 0, 0]), w, np.ones(3), 20.0)
    with pytest.raises(InvalidParameterError):
        s.solve(w, np.zeros(3), w, np.ones(3), -1.0)
    with pytest.raises(InvalidParameterError):
        face_rows(box.normals, -box.offsets)
    with pytest.raises(InvalidParameterError):
        MinScaling3D(xtol=0.0)
    with pytest.raises(InvalidParameterError):
        lse_offset3d(3, 20.0)
    with pytest.raises(NotConvergedError):  # tolerances below rounding: never met, warm nor cold
        MinScaling3D(xtol=1e-300, ftol=1e-300, gtol=1e-300).solve(w, np.zeros(3), 2 * w, np.r_[1.0, 0.3, 0.1],
                                                                  20.0)
    with pytest.raises(InvalidParameterError):
        MinScalingHocbf3D(box, box, alpha0=0.99)
    with pytest.raises(InvalidParameterError):
        MinScalingHocbf3D(box, np.zeros((8, 3)))  # type: ignore[arg-type]
    with pytest.raises(NonFiniteInputError):
        MinScalingHocbf3D(box, box).evaluate(np.zeros(3), np.eye(3), np.zeros(3), np.ones(3),
                                             np.full((3, 3), np.inf), np.zeros(3))
    with pytest.raises(InvalidParameterError):
        MinScalingHocbf3D(box, box).evaluate(np.zeros(3), np.eye(2), np.zeros(3), np.ones(3), np.eye(3),
                                             np.zeros(3))
