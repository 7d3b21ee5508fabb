"""Baseline (c) of issue 11 (runtime/barriers/baselines/min_scaling_hocbf.py): α̃ against independent
solvers, the containment bounds, ψ's gradient, the one-step prediction of the CBF-QP row, typed errors and the
scenario/eval wiring."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from runtime.barriers.barrier import lie_derivatives
from runtime.barriers.baselines.min_scaling_hocbf import MinScalingHocbf2D, inradius
from runtime.errors import (
    DpcbfError,
    GeometryError,
    InvalidParameterError,
    NonFiniteInputError,
    TooManyVerticesError,
)
from runtime.geometry.polygon2d import rectangle

ROBOT, OBST = rectangle(3.0, 2.0), rectangle(4.0, 1.5)


def _world(shape, p, th):
    c, s = math.cos(th), math.sin(th)
    return shape @ np.array(((c, s), (-s, c))) + np.asarray(p, dtype=float)


def _halfplanes(v):
    """a_i, c with v's polygon = {z : a_i·(z − c) ≤ 1 ∀i} (eqs. 14, 17), v CCW."""
    w = np.roll(v, -1, axis=0)
    cr = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
    c = ((v + w) * cr[:, None]).sum(axis=0) / (3.0 * cr.sum())
    n = np.column_stack((w[:, 1] - v[:, 1], v[:, 0] - w[:, 0]))  # outward normals of a CCW polygon
    return n / np.einsum("ij,ij->i", n, v - c)[:, None], c


def _lp_alpha(va, vb):
    """α*_S of the polygons themselves: min α s.t. a_i·(z − c) ≤ α for both (a linear program)."""
    rows, rhs = [], []
    for v in (va, vb):
        a, c = _halfplanes(v)
        rows += [[ai[0], ai[1], -1.0] for ai in a]
        rhs += list(a @ c)
    res = linprog([0.0, 0.0, 1.0], A_ub=rows, b_ub=rhs, bounds=[(None, None)] * 3, method="highs")
    assert res.status == 0
    return float(res.x[2])


def _lse(z, v, kappa):
    a, c = _halfplanes(v)
    s = a @ (z - c)
    m = s.max()
    return m + math.log(np.exp(kappa * (s - m)).sum()) / kappa


def _state(rng, lo=4.5, hi=9.0):
    pa = rng.uniform(-1, 1, 2)
    ang = rng.uniform(-math.pi, math.pi)
    pb = pa + rng.uniform(lo, hi) * np.array((math.cos(ang), math.sin(ang)))
    return np.concatenate((pa, [rng.uniform(-3, 3)], rng.uniform(-1, 1, 2), pb, [rng.uniform(-3, 3)],
                           rng.uniform(-1, 1, 2)))


def _ev(bar, x, wa, wb):
    return bar.evaluate(x[0:2], float(x[2]), x[3:5], x[5:7], float(x[7]), x[8:10], heading_rate_a=wa,
                        heading_rate_b=wb)


def _flat(ev):
    a, b = ev.grad_a, ev.grad_b
    return np.concatenate((a.position, a.orientation, a.velocity, b.position, b.orientation, b.velocity))


def test_value_matches_the_ipopt_reference(rng):
    from codegen.reference import ipopt_min_scaling

    bar = MinScalingHocbf2D(ROBOT, OBST, dt=0.01, kappa=20.0)
    assert bar.offset == pytest.approx(math.log(4) / 20.0)
    for _ in range(8):
        x = _state(rng, 3.0, 9.0)
        alpha, _ = bar.scaling(x[0:2], float(x[2]), x[5:7], float(x[7]))
        ref = ipopt_min_scaling(_world(ROBOT, x[0:2], x[2]), _world(OBST, x[5:7], x[7]), 20.0)
        assert ref.success
        assert alpha + bar.offset == pytest.approx(ref.alpha, abs=1e-7)


# Centres at least 1 µm apart: with exactly coinciding centres of two point-symmetric shapes the α* solver's
# KKT system is singular at the solution (both gradients vanish there, the multiplier is undetermined) and
# it raises NotConvergedError in ~1 % of such pairs (README, Known limitations).
@settings(max_examples=80, deadline=None)
@given(st.floats(0.5, 4.0), st.floats(0.5, 4.0), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi),
       st.floats(1e-6, 8.0), st.floats(-math.pi, math.pi), st.sampled_from([5.0, 20.0, 100.0]))
def test_containment_and_disjointness(length, width, tha, thb, dist, ang, kappa):
    """S ⊂ {F̃ ≤ 1}; α*_S − δ ≤ α̃ ≤ α*_S (LP); α̃ > α0 ≥ 1 ⇒ disjoint; d_min ≤ the exact distance."""
    shape_b = rectangle(length, width)
    bar = MinScalingHocbf2D(ROBOT, shape_b, dt=0.01, kappa=kappa, alpha0=1.0)
    pb = dist * np.array((math.cos(ang), math.sin(ang)))
    wa, wb = _world(ROBOT, (0.0, 0.0), tha), _world(shape_b, pb, thb)
    g = np.random.default_rng(0).uniform(0, 1, (50, 4))
    for v in (wa, wb):  # containment of the true polygon (vertices and interior points) in {F − δ ≤ 1}
        pts = np.vstack((v, (g / g.sum(axis=1, keepdims=True)) @ v))
        assert max(_lse(z, v, kappa) for z in pts) - bar.offset <= 1.0 + 1e-12
    alpha, _ = bar.scaling((0.0, 0.0), tha, pb, thb)
    exact = _lp_alpha(wa, wb)
    assert exact - bar.offset - 1e-8 <= alpha <= exact + 1e-8
    d = bar.distance((0.0, 0.0), tha, pb, thb).distance
    if alpha > bar.alpha0:
        assert d > 0.0
    ev = bar.evaluate((0.0, 0.0), tha, (0.0, 0.0), pb, thb, (0.0, 0.0))
    assert ev.alpha == pytest.approx(alpha, abs=1e-12) and 0.0 <= ev.d_min <= d + 1e-9


def test_inradius_of_a_rectangle():
    assert inradius(rectangle(3.0, 2.0)) == pytest.approx(1.0)
    assert inradius(rectangle(4.0, 1.5) + (0.3, -0.2)) == pytest.approx(0.75)


def test_psi_gradient_matches_central_differences(rng):
    bar = MinScalingHocbf2D(ROBOT, OBST, gamma1=0.8, dt=0.01)
    step = 1e-4
    for _ in range(30):
        x, wa, wb = _state(rng), float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.2, 0.2))
        ev = _ev(bar, x, wa, wb)
        fd = np.empty(10)
        for i in range(10):
            e = np.zeros(10)
            e[i] = step
            fd[i] = (_ev(bar, x + e, wa, wb).h - _ev(bar, x - e, wa, wb).h) / (2 * step)
        assert np.allclose(_flat(ev), fd, atol=1e-5, rtol=1e-4), (x, _flat(ev), fd)
        # ∂ψ/∂ω_A = ∂α̃/∂θ_A, carried as −alpha0_dot_omega_a·dt
        dw = (_ev(bar, x, wa + step, wb).h - _ev(bar, x, wa - step, wb).h) / (2 * step)
        assert -ev.alpha0_dot_omega_a * bar.dt == pytest.approx(dw, rel=1e-6, abs=1e-9)
        assert ev.omega_a == wa and ev.alpha0_dot == 0.0 and ev.active


def _one_step(dt, w_prev, u):
    """(realized (ψ1 − ψ0)/dt, predicted L_f ψ + L_g ψ u, g_θA at both ends) over one held-input step."""
    from sims.mobile.obstacles import CircularArcMotion
    from sims.mobile.unicycle import barrier_rates, body_state, rk4_step

    bar = MinScalingHocbf2D(ROBOT, OBST, gamma1=1.0, dt=dt)
    motion = CircularArcMotion((7.0, 3.0), (-0.6, -0.3), omega=0.08)
    s0 = np.array((0.0, 0.0, 0.4, 0.7))

    def ev_at(s, t, w):
        o, e = motion.at(t), body_state(s)
        return bar.evaluate(e.position, e.orientation, e.velocity, o.position, o.heading, o.velocity,
                            heading_rate_a=w, heading_rate_b=o.heading_rate)

    ev0 = ev_at(s0, 0.0, w_prev)
    drift, inp = barrier_rates(s0)
    lf, lg = lie_derivatives(ev0, drift, motion.at(0.0).rates(), inp)
    s1 = rk4_step(s0, u, dt)
    ev1 = ev_at(s1, dt, float(u[0]))
    g0, g1 = -ev0.alpha0_dot_omega_a * dt, -ev1.alpha0_dot_omega_a * dt
    return (ev1.h - ev0.h) / dt, lf + float(lg @ u), g0, g1


def test_qp_row_predicts_the_realized_step():
    """Unicycle against an obstacle on an arc, input held over dt (sims.mobile.unicycle): with the last
    heading rate equal to the new one the prediction is first-order exact (error ∝ dt); with a jump of the
    heading rate the remaining error is the documented (u1 − ω_A)·Δ(∂α̃/∂θ_A)/dt term, to O(dt)."""
    u = np.array((0.3, -0.5))
    errs = []
    for dt in (1e-2, 1e-3):
        real, pred, _, _ = _one_step(dt, float(u[0]), u)
        errs.append(abs(real - pred))
    assert errs[1] < 0.2 * errs[0] and errs[1] < 1e-3, errs
    dt, w_prev = 1e-3, -0.4
    real, pred, g0, g1 = _one_step(dt, w_prev, u)
    jump = (u[0] - w_prev) * (g1 - g0) / dt
    assert abs(pred - real) > 10 * errs[1]  # the jump term is there and is not negligible here
    assert real == pytest.approx(pred + jump, abs=5 * errs[1])
    lg_u1 = _one_step(dt, w_prev, u + (1e-3, 0.0))[1] - pred
    assert lg_u1 / 1e-3 == pytest.approx(g0 / dt, rel=0.05)  # the 1/dt lever of ω̇_A = (u1 − ω_A)/dt


def test_parallel_faces_flip_the_heading_gradient():
    """The documented limitation: head-on with parallel faces, α̃ has a sharp maximum in θ_A (either
    rotation brings a corner closer), so ∂α̃/∂θ_A changes sign within ±1 mrad."""
    bar = MinScalingHocbf2D(ROBOT, ROBOT, dt=0.01)
    gp = bar.scaling((0.0, 0.0), 1e-3, (5.0, 0.0), 0.0)[1][2]
    gm = bar.scaling((0.0, 0.0), -1e-3, (5.0, 0.0), 0.0)[1][2]
    assert gp < -0.3 and gm > 0.3


def test_typed_errors(lib):
    for kw, name in (({"gamma1": 0.0}, "gamma1"), ({"dt": 0.0}, "dt"), ({"alpha0": 0.99}, "alpha0"),
                     ({"kappa": -1.0}, "kappa"), ({"kappa": 1e11}, "kappa"), ({"kappa": math.nan}, "kappa"),
                     ({"fd_step": 0.0}, "fd_step")):
        with pytest.raises(InvalidParameterError, match=name):
            MinScalingHocbf2D(ROBOT, OBST, **{"dt": 0.01, **kw})
    with pytest.raises(GeometryError):
        MinScalingHocbf2D([[0, 0], [1, 1]], OBST, dt=0.01)
    n = lib.n_max + 1
    ring = np.column_stack((np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)))
    with pytest.raises(TooManyVerticesError):
        MinScalingHocbf2D(ring, OBST, dt=0.01)
    bar, z, far = MinScalingHocbf2D(ROBOT, OBST, dt=0.01), np.zeros(2), np.array((8.0, 0.0))
    with pytest.raises(InvalidParameterError, match="pos_b"):
        bar.evaluate(z, 0.0, z, np.zeros(3), 0.0, z)
    with pytest.raises(InvalidParameterError, match="heading_rate_a"):
        bar.evaluate(z, 0.0, z, far, 0.0, z, heading_rate_a="x")
    with pytest.raises(InvalidParameterError, match="heading_rate_a"):
        bar.evaluate(z, 0.0, z, far, 0.0, z, heading_rate_a=np.zeros(2))
    with pytest.raises(NonFiniteInputError):
        bar.evaluate(z, 0.0, z, far, 0.0, z, heading_rate_a=math.inf)
    with pytest.raises(NonFiniteInputError):
        bar.evaluate(z, 0.0, np.array((math.nan, 0.0)), far, 0.0, z)
    for big in (1e200, 1e300):  # never a NaN out: a typed error or finite numbers
        try:
            ev = bar.evaluate(z, 0.0, np.array((big, 0.0)), far, 0.0, z)
        except DpcbfError:
            continue
        assert np.isfinite(ev.h) and np.isfinite(_flat(ev)).all()


def test_scenario_key_and_eval_method():
    from sims.config import ScenarioError
    from sims.eval.methods import DEFAULT_METHODS, QUICK_METHODS, known_methods
    from sims.mobile.simulate import default_barrier
    from sims.suite.scenes import generate_scene

    scene = generate_scene(1)
    sc = scene.scenario({"barrier": {"kind": "min_scaling_hocbf", "gamma1": 0.7, "kappa": 30.0,
                                     "alpha0": 1.1}})
    bar = default_barrier(sc, 0)
    assert isinstance(bar, MinScalingHocbf2D)
    assert (bar.dt, bar.gamma1, bar.kappa, bar.alpha0) == (sc.dt, 0.7, 30.0, 1.1)
    for bad, key in (({"alpha0": 0.9}, "barrier.alpha0"), ({"kappa": 0.0}, "barrier.kappa"),
                     ({"kappa": 1e11}, "barrier.kappa")):
        with pytest.raises(ScenarioError, match=key):
            scene.scenario({"barrier": {"kind": "min_scaling_hocbf", **bad}})
    m = known_methods()["min_scaling_hocbf"]
    assert m.overrides["barrier"]["kind"] == "min_scaling_hocbf" and m.overrides["backup"] == {"mode": "off"}
    assert "min_scaling_hocbf" in DEFAULT_METHODS and "min_scaling_hocbf" not in QUICK_METHODS


def test_runs_in_the_closed_loop():
    """Seed 2 of the suite for 6 s: every step imposes one finite ψ row per obstacle, and the ω_A each
    evaluation receives (the simulate loop's heading_rate_a) is the heading rate applied the step before."""
    from sims.mobile.baselines import baseline_barrier
    from sims.mobile.simulate import simulate
    from sims.suite.scenes import generate_scene

    seen: list[tuple[int, float]] = []

    class Recorder(MinScalingHocbf2D):
        def evaluate(self, *args, **kw):
            seen.append((id(self), kw["heading_rate_a"]))
            return super().evaluate(*args, **kw)

    def factory(sc, j):
        b = baseline_barrier(sc, j)
        b.__class__ = Recorder
        return b

    sc = generate_scene(2).scenario({"barrier": {"kind": "min_scaling_hocbf"}, "backup": {"mode": "off"},
                                     "duration": 6.0})
    r = simulate(sc, barrier_factory=factory)
    assert np.all(r.active) and np.isfinite(r.h).all() and np.isfinite(r.lg).all()
    assert np.all(r.alpha0 == 1.02)
    first = seen[0][0]
    rates = np.array([w for i, w in seen if i == first])
    assert rates.shape == (r.u.shape[0],) and rates[0] == 0.0
    assert np.array_equal(rates[1:], r.u[:-1, 0])
