"""Property-based fuzz test of every public entry point (issue 10, "Also").

Random and hostile inputs (NaN/inf, huge and tiny magnitudes, wrong shapes and dtypes, strings, empty arrays,
clockwise, non-convex and degenerate polygons, zero and huge velocities, improper rotations) go to each entry
point of tests/bad_inputs.py. Each call must either raise a :class:`~runtime.errors.DpcbfError` subclass or
return finite results that pass a correctness check: α* attained by its own z* (primal certificate
max(F_A, F_B)(z*) = α*, eq. 8), symmetric in A and B and translation invariant; h = α − α0 with α0 of eq. 37;
QP inputs inside the box that satisfy every active row when the status says so. Examples are derandomised
(the same inputs every run) and bounded (``max_examples`` per entry point below).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from bad_input_kit import Fixtures
from fuzz_strategies import (
    convex_polygon,
    hostile_polygon,
    nasty_float,
    nasty_scalar,
    point_cloud,
    positive,
    rotation,
    vector,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import runtime as rt
from runtime.control import STATUSES
from runtime.errors import DpcbfError

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
RTOL = 1e-6

def attempt(call: Any) -> Any:
    """The call's result, or None if it raised a DpcbfError; any other exception fails the test."""
    try:
        return call()
    except DpcbfError:
        return None


@pytest.fixture(scope="module")
def fx() -> Fixtures:
    return Fixtures()


# --- α* solver ---------------------------------------------------------------------------------------------
def _check_alpha(r: Any, a: Any, b: Any, kappa: float) -> None:
    """A converged α* is finite, positive and attained at its own z* (primal certificate of problem 8)."""
    from codegen.reference import upper_bound

    assert math.isfinite(r.alpha) and np.all(np.isfinite(r.z)), r
    if r.converged:
        assert r.alpha > 0 and 0 < r.lam < 1
        assert np.all(np.isfinite(r.grad_a)) and np.all(np.isfinite(r.grad_b))
        ub = upper_bound(np.asarray(a, float), np.asarray(b, float), kappa, r.z)
        if math.isfinite(ub):  # the CasADi reference itself under/overflows for shapes of ~1e-150 m
            assert abs(ub - r.alpha) <= 1e-6 * r.alpha + 1e-12, (ub, r.alpha)


@FUZZ
@given(a=hostile_polygon(), b=hostile_polygon(), kappa=st.one_of(st.floats(1.0, 1e3), nasty_scalar),
       warm=st.one_of(st.none(), st.none(), vector(3)))
def test_min_scaling_fuzz(a: Any, b: Any, kappa: Any, warm: Any) -> None:
    r = attempt(lambda: rt.min_scaling(a, b, kappa, warm_start=warm))
    if r is None:
        return
    _check_alpha(r, a, b, float(kappa))
    s = attempt(lambda: rt.min_scaling(b, a, kappa))  # α* is symmetric in A and B
    assert s is not None
    if r.converged and s.converged:
        assert abs(s.alpha - r.alpha) <= RTOL * r.alpha + 1e-12  # absolute part: α* ~ 1e-16 is rounding


@FUZZ
@given(a=convex_polygon(), b=convex_polygon(), kappa=st.floats(1.0, 500.0),
       shift=st.tuples(st.floats(-100, 100), st.floats(-100, 100)))
def test_min_scaling_translation_invariant(fx: Fixtures, a: Any, b: Any, kappa: float, shift: Any) -> None:
    r = fx.solver.polygons(a, b, kappa)
    s = fx.solver.polygons(a + shift, b + shift, kappa)
    _check_alpha(r, a, b, kappa)
    if r.converged and s.converged:
        assert abs(s.alpha - r.alpha) <= 1e-5 * r.alpha


@FUZZ
@given(pairs=st.lists(st.tuples(hostile_polygon(), hostile_polygon()), max_size=4),
       kappa=st.one_of(st.floats(1.0, 500.0), nasty_scalar))
def test_batch_fuzz(fx: Fixtures, pairs: Any, kappa: Any) -> None:
    va, vb = [p[0] for p in pairs], [p[1] for p in pairs]
    r = attempt(lambda: fx.solver.batch(va, vb, kappa))
    if r is None:
        return
    assert np.all(np.isfinite(r.alpha)) and np.all(np.isfinite(r.z))
    for i in range(len(pairs)):  # the batch is the same cold solve as one pair at a time
        one = fx.solver.polygons(va[i], vb[i], kappa)
        assert bool(r.converged[i]) == one.converged
        if one.converged:
            assert abs(r.alpha[i] - one.alpha) <= 1e-9 * one.alpha


@FUZZ
@given(a=hostile_polygon(), c=vector(2),
       p=st.one_of(vector(3), st.tuples(positive, st.floats(-1, 1), positive)),
       kappa=st.one_of(st.floats(1.0, 500.0), nasty_scalar))
def test_polygon_ellipse_fuzz(fx: Fixtures, a: Any, c: Any, p: Any, kappa: Any) -> None:
    ell = [*c, *p] if isinstance(c, list) and isinstance(p, (list, tuple)) else c
    r = attempt(lambda: fx.solver.polygon_ellipse(a, ell, kappa))
    if r is None:
        return
    assert math.isfinite(r.alpha) and np.all(np.isfinite(r.z))
    if r.converged:
        assert r.alpha > 0 and np.all(np.isfinite(r.grad_a)) and np.all(np.isfinite(r.grad_b))
        # α* ≥ F_B(z*) = (z − c)ᵀP(z − c) for the ellipse (the scaled ellipse must contain z*)
        d = r.z - np.asarray(ell[:2], float)
        P = np.array([[ell[2], ell[3]], [ell[3], ell[4]]], float)
        assert d @ P @ d <= r.alpha * (1 + 1e-6) + 1e-12


@FUZZ
@given(a=hostile_polygon(), b=hostile_polygon(), kappa=st.one_of(st.floats(1.0, 500.0), nasty_scalar),
       z=vector(2), lam=st.one_of(st.floats(0, 1), nasty_scalar))
def test_kkt_sensitivity_fuzz(fx: Fixtures, a: Any, b: Any, kappa: Any, z: Any, lam: Any) -> None:
    out = attempt(lambda: fx.solver.kkt_sensitivity(a, b, kappa, z, lam))
    if out is not None:
        ga, gb, dza, dzb = out
        na, nb = len(a), len(b)
        assert ga.shape == (na, 2) and gb.shape == (nb, 2)
        assert dza.shape == (2, na, 2) and dzb.shape == (2, nb, 2)
        assert all(np.all(np.isfinite(x)) for x in out)


@FUZZ
@given(max_iter=st.one_of(st.integers(-5, 2**33), nasty_scalar), tol=st.one_of(st.floats(0, 1), nasty_scalar))
def test_solver_construction_fuzz(fx: Fixtures, max_iter: Any, tol: Any) -> None:
    s = attempt(lambda: rt.MinScalingSolver(max_iter, tol, library=fx.solver.lib))
    if s is not None:
        assert 1 <= s.max_iter <= 10_000 and 0 < s.tol < 1


# --- α0 schedule and the barriers ------------------------------------------------------------------------
@FUZZ
@given(tau=nasty_scalar, delta=nasty_scalar, constant=st.one_of(st.none(), nasty_scalar),
       d=st.floats(0, 1e6), d_dot=st.floats(-1e6, 1e6))
def test_alpha0_schedule_fuzz(tau: Any, delta: Any, constant: Any, d: float, d_dot: float) -> None:
    s = attempt(lambda: rt.Alpha0Schedule(tau, delta, constant))
    if s is None:
        return
    a0 = s.value(d)
    if constant is None:
        assert s.delta <= a0 <= 1 + s.delta and math.isfinite(s.rate(d, d_dot))  # eq. 37
    else:
        assert a0 == s.constant > 0 and s.rate(d, d_dot) == 0.0


def _check_evaluation(ev: Any, v_floor: float) -> None:
    """h = α − α0, α0 and d_min finite, gradients finite; below the speed floor α = h = +inf, inactive."""
    assert math.isfinite(ev.alpha0) and math.isfinite(ev.alpha0_dot)
    assert ev.alpha0 >= 0  # e^{−τ d_min} may underflow: α0 = δ
    assert math.isfinite(ev.d_min) and ev.d_min >= 0
    grads = [ev.grad_a.position, ev.grad_a.orientation, ev.grad_a.velocity, ev.grad_b.position,
             ev.grad_b.orientation, ev.grad_b.velocity]
    assert all(np.all(np.isfinite(g)) for g in grads)
    if math.isinf(ev.alpha):
        assert ev.alpha > 0 and ev.h == math.inf and not ev.active
        assert all(not np.any(g) for g in grads)
    else:
        assert math.isfinite(ev.alpha) and ev.alpha >= 0 and ev.h == ev.alpha - ev.alpha0


@FUZZ
@given(pa=vector(2), ha=nasty_scalar, va=vector(2), pb=vector(2), hb=nasty_scalar,
       vb=st.one_of(vector(2), st.lists(st.floats(-1e-3, 1e-3), min_size=2, max_size=2)))
def test_cbf2d_evaluate_fuzz(fx: Fixtures, pa: Any, ha: Any, va: Any, pb: Any, hb: Any, vb: Any) -> None:
    ev = attempt(lambda: fx.cbf2d.evaluate(pa, ha, va, pb, hb, vb))
    if ev is None:
        return
    _check_evaluation(ev, fx.cbf2d.v_floor)
    x_rel = np.subtract(pb, pa, dtype=float)
    v_rel = np.subtract(vb, va, dtype=float)
    speed = float(np.hypot(*v_rel))
    assert ev.active == (speed >= fx.cbf2d.v_floor and float(x_rel @ v_rel) <= 0.0)  # eq. 36
    if max(map(abs, [*pa, *pb])) < 1e12:  # the NumPy distance2d returns NaN at ~4.5e15 m (see report)
        assert abs(ev.d_min - fx.cbf2d.distance(pa, ha, pb, hb).distance) <= 1e-9 * (1 + ev.d_min)


@FUZZ
@given(a=hostile_polygon(), b=hostile_polygon(), kappa=nasty_scalar, tau=nasty_scalar,
       options=st.dictionaries(st.sampled_from(["v_floor", "smoothing", "fd_step", "gradients", "bogus",
                                                "record_timings", "alpha0_rate"]), nasty_scalar, max_size=2))
def test_cbf2d_construction_fuzz(a: Any, b: Any, kappa: Any, tau: Any, options: dict[str, Any]) -> None:
    cbf = attempt(lambda: rt.DirectionalProjectionCbf(a, b, kappa=kappa, tau=tau, **options))
    if cbf is not None:
        assert cbf.dim == 2
        ev = cbf.evaluate([0.0, 0.0], 0.0, [1.0, 0.0], [1e4, 0.0], 0.0, [0.0, 0.0])
        _check_evaluation(ev, cbf.impl.v_floor)


@FUZZ
@given(pa=vector(3), ra=rotation(), va=vector(3, st.one_of(nasty_float, st.just(0.0))), pb=vector(3),
       rb=rotation(), vb=vector(3), wa=st.one_of(st.none(), vector(3)))
def test_cbf3d_evaluate_fuzz(fx: Fixtures, pa: Any, ra: Any, va: Any, pb: Any, rb: Any, vb: Any,
                             wa: Any) -> None:
    ev = attempt(lambda: fx.cbf3d.evaluate(pa, ra, va, pb, rb, vb, omega_a=wa))
    if ev is None:
        return
    _check_evaluation(ev, fx.cbf3d.v_floor)
    for r in (ra, rb):  # an accepted orientation is a proper rotation
        r = np.asarray(r, float)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-5) and abs(np.linalg.det(r) - 1) < 1e-5


@FUZZ
@given(points=point_cloud())
def test_polytope_from_points_fuzz(points: Any) -> None:
    poly = attempt(lambda: rt.ConvexPolytope.from_points(points))
    if poly is None:
        return
    p = np.asarray(points, float)
    diag = float(np.linalg.norm(np.ptp(p, axis=0)))
    assert poly.volume > 0 and math.isfinite(poly.volume)
    assert np.all(poly.offsets > 0)  # the centroid is inside
    assert np.all(poly.contains(p - poly.origin_in_input, tol=1e-7 * diag))  # the hull holds every point


@FUZZ
@given(sides=st.tuples(nasty_scalar, nasty_scalar, nasty_scalar))
def test_polytope_box_fuzz(sides: Any) -> None:
    box = attempt(lambda: rt.ConvexPolytope.box(*sides))
    if box is not None:
        assert box.n_vertices == 8 and math.isfinite(box.volume)
        assert math.isclose(box.volume, math.prod(map(float, sides)), rel_tol=1e-9)


@settings(FUZZ, max_examples=60)
@given(a=point_cloud(), kappa=st.one_of(st.floats(1.0, 200.0), nasty_scalar),
       delta=st.one_of(st.none(), nasty_scalar), gradients=st.sampled_from(["when_active", "always", "x"]))
def test_cbf3d_construction_fuzz(fx: Fixtures, a: Any, kappa: Any, delta: Any, gradients: str) -> None:
    cbf = attempt(lambda: rt.DirectionalProjectionCbf(a, fx.box.vertices, kappa=kappa, delta=delta,
                                                      gradients=gradients))
    if cbf is not None:
        assert cbf.dim == 3
        ev = cbf.evaluate(np.zeros(3), np.eye(3), [1.0, 0.0, 0.0], [1e4, 0.0, 0.0], np.eye(3), np.zeros(3))
        _check_evaluation(ev, cbf.impl.v_floor)
        latch = attempt(lambda: rt.LatchedBarrier(cbf, cbf.alpha0, 0.5, 0.0))
        assert (latch is not None) == (gradients == "always")


@FUZZ
@given(release=st.tuples(nasty_scalar, nasty_scalar), mode=st.sampled_from(["latched", "centroid", "x"]),
       states=st.lists(st.tuples(vector(2), vector(2)), min_size=1, max_size=4))
def test_latched_barrier_fuzz(fx: Fixtures, release: Any, mode: str, states: Any) -> None:
    inner = fx.latch.barrier
    latch = attempt(lambda: rt.LatchedBarrier(inner, fx.schedule, *release, mode=mode))
    if latch is None:
        return
    for pos, vel in states:
        ev = attempt(lambda: latch.evaluate([0.0, 0.0], 0.0, [0.0, 0.0], pos, 0.0, vel))
        if ev is None:
            continue
        _check_evaluation(ev, inner.impl.v_floor)
        plain = inner.evaluate([0.0, 0.0], 0.0, [0.0, 0.0], pos, 0.0, vel)
        assert ev.active >= plain.active  # the latch only adds rows to eq. 36
        if ev.active:
            assert math.isfinite(ev.h)  # never a non-finite row


# --- CBF-QP controller -----------------------------------------------------------------------------------
@FUZZ
@given(lo=vector(2), hi=vector(2), weights=st.one_of(st.none(), vector(2)), gamma=nasty_scalar,
       k=nasty_scalar, rho=st.tuples(nasty_scalar, nasty_scalar), tol=nasty_scalar)
def test_controller_construction_fuzz(lo: Any, hi: Any, weights: Any, gamma: Any, k: Any, rho: Any,
                                      tol: Any) -> None:
    ctl = attempt(lambda: rt.CbfQpController(lo, hi, weights=weights, gamma=gamma, max_constraints=k,
                                             slack_linear=rho[0], slack_quadratic=rho[1], accept_tol=tol))
    if ctl is not None:
        assert np.all(ctl.u_min <= ctl.u_max) and np.all(np.isfinite(ctl.u_min)) and ctl.k_max >= 1


def _check_solution(ctl: Any, sol: Any, h: Any, lf: Any, lg: Any, active: Any, u_brake: Any) -> None:
    u = sol.u
    assert sol.status in STATUSES and u.shape == (ctl.m,) and np.all(np.isfinite(u))
    assert np.all(ctl.u_min <= u) and np.all(u <= ctl.u_max)
    assert math.isfinite(sol.violation) and sol.violation >= 0 and np.all(sol.slack >= 0)
    if sol.status in ("reference_feasible", "optimal", "feasible_inexact"):
        for j, on in enumerate(active):
            g = np.asarray(lg[j], float)
            n = float(np.linalg.norm(g))
            if on and n >= ctl.lg_floor:  # L_f h + L_g h u ≥ −γ h to the accept tolerance (normalised rows)
                rhs = -ctl.gamma(float(h[j])) - float(lf[j])
                assert g @ u - rhs >= -(ctl.accept_tol + 1e-9) * n - 1e-9 * abs(rhs)
    if sol.status == "brake":
        assert np.allclose(u, np.clip(np.asarray(u_brake, float), ctl.u_min, ctl.u_max))


row_float = st.one_of(st.floats(-10, 10), st.floats(-1e12, 1e12), nasty_float)


@FUZZ
@given(u_ref=vector(2), k=st.integers(0, 5), data=st.data(),
       u_brake=st.one_of(st.none(), st.lists(st.floats(-5, 5), min_size=2, max_size=2), vector(2)))
def test_solve_fuzz(fx: Fixtures, u_ref: Any, k: int, data: Any, u_brake: Any) -> None:
    h = data.draw(st.one_of(st.lists(row_float, min_size=k, max_size=k), vector(k)))
    lf = data.draw(st.lists(row_float, min_size=k, max_size=k))
    lg = data.draw(st.lists(st.lists(row_float, min_size=2, max_size=2), min_size=k, max_size=k))
    active = data.draw(st.lists(st.booleans(), min_size=k, max_size=k))
    sol = attempt(lambda: fx.ctl.solve(u_ref, h, lf, lg, active, u_brake=u_brake))
    if sol is not None:
        _check_solution(fx.ctl, sol, h, lf, lg, active, u_brake)
        problem = fx.ctl.build_problem(u_ref, h, lf, lg, active)  # accepted by solve: accepted here too
        assert all(math.isfinite(b) for b in problem.b) and len(problem.rows) <= fx.ctl.k_max


@settings(FUZZ, max_examples=100)
@given(obstacles=st.lists(st.tuples(vector(2), vector(2)), max_size=3), u_ref=vector(2),
       vel=st.lists(st.floats(-5, 5), min_size=2, max_size=2))
def test_step_fuzz(fx: Fixtures, obstacles: Any, u_ref: Any, vel: Any) -> None:
    terms = [rt.ObstacleTerm(fx.cbf2d, rt.BodyState(p, 0.0, v), fx.drift()) for p, v in obstacles]
    ego = rt.BodyState(np.zeros(2), 0.0, np.asarray(vel))
    rec = attempt(lambda: fx.ctl.step(u_ref, ego, fx.drift(), fx.inputs(), terms, u_brake=[0.0, 0.0]))
    if rec is not None:
        sol = rt.QpSolution(rec.u, rec.status, rec.iterations, rec.slack, rec.max_violation)
        _check_solution(fx.ctl, sol, rec.h, rec.lf, rec.lg, rec.active, [0.0, 0.0])
        assert np.all(np.isfinite(rec.h[rec.active]))


@settings(FUZZ, max_examples=50)
@given(artifact=st.one_of(st.sampled_from(["core", "franka", "CORE", "../core", ""]), nasty_scalar))
def test_load_library_fuzz(artifact: Any) -> None:
    lib = attempt(lambda: rt.load_library(artifact))
    if lib is not None:
        assert artifact in ("core", "franka") and lib.n_max >= 3


def test_latch_far_obstacle_has_no_distance_rate(fx: Fixtures) -> None:
    """Found by the fuzz test: 747 m away e^{−τ d_min} underflows and ḋ_min = −α̇0/(τ e^{−τ d_min}) divided
    by zero (ZeroDivisionError from LatchedBarrier.evaluate); the rate is now 0 there, the row not imposed."""
    ev = fx.latch.evaluate([0.0, 0.0], 0.0, [0.0, 0.0], [0.0, 747.0], 0.0, [0.0, 1.0])
    assert ev.alpha0 == 0.0 and not ev.active and not fx.latch.latched_only
