"""Unicycle model and its coupling to the DP-CBF (section VI-A, eq. 40): RK4 accuracy, the input entering
dh/dt through both the velocity and the heading, obstacle motions and the nominal tracker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.barriers.barrier import Alpha0Schedule, BodyGradient, CbfEvaluation, lie_derivatives
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.geometry.polygon2d import rectangle
from sims.mobile.nominal import LineTracker, wrap_angle
from sims.mobile.obstacles import CircularArcMotion
from sims.mobile.unicycle import barrier_rates, body_state, rk4_step, velocity

BOX = rectangle(3.0, 2.0)


def test_rk4_matches_closed_form_arc() -> None:
    # Constant turn rate and speed (u2 = 0): a circle of radius v/ω.
    s0, u, dt = np.array([1.0, -2.0, 0.3, 1.5]), np.array([0.4, 0.0]), 0.01
    s = s0.copy()
    for _ in range(1000):
        s = rk4_step(s, u, dt)
    t, v, w, th0 = 10.0, s0[3], u[0], s0[2]
    x = s0[0] + v / w * (math.sin(th0 + w * t) - math.sin(th0))
    y = s0[1] - v / w * (math.cos(th0 + w * t) - math.cos(th0))
    np.testing.assert_allclose(s, [x, y, th0 + w * t, v], atol=1e-9)


def test_rk4_constant_acceleration_straight() -> None:
    s0, u = np.array([0.0, 0.0, math.pi / 4, 0.0]), np.array([0.0, 0.8])
    s = s0.copy()
    for _ in range(500):
        s = rk4_step(s, u, 0.01)
    d = 0.5 * 0.8 * 5.0**2
    np.testing.assert_allclose(s, [d / math.sqrt(2), d / math.sqrt(2), math.pi / 4, 4.0], atol=1e-10)


def smooth_h(ra, tha, va, rb, thb, vb) -> float:
    """An arbitrary smooth function of both bodies' barrier states (stand-in for α − α0)."""
    return float(np.sin(ra[0] - 0.3 * rb[1]) * np.cos(tha) + 0.7 * va @ np.array([math.cos(tha), 0.4])
                 + 0.2 * np.sin(thb) * (vb[0] - va[1]) + 0.1 * (ra[1] - rb[0]) ** 2)


def numeric_gradient(f, x, eps=1e-6) -> np.ndarray:
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        g[i] = (f(x + e) - f(x - e)) / (2 * eps)
    return g


def test_lie_derivatives_of_unicycle_match_finite_difference_of_h(rng) -> None:
    """L_f h + L_g h u (eq. 40 with barrier_rates) equals dh/dt along simulated motion, for a smooth h."""
    obs = CircularArcMotion(p0=(4.0, 1.0), v0=(-0.1, -0.2), omega=-0.07)
    for _ in range(10):
        s = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5)])
        u = rng.uniform(-1, 1, 2)
        t0 = rng.uniform(0, 10)
        ob = obs.at(t0)

        def h_of(s_, ob_):
            return smooth_h(s_[:2], s_[2], velocity(s_), ob_.position, ob_.heading, ob_.velocity)

        def flat(x):  # x = (ra, tha, va, rb, thb, vb) flattened
            return smooth_h(x[0:2], x[2], x[3:5], x[5:7], x[7], x[8:10])

        x0 = np.concatenate([s[:2], [s[2]], velocity(s), ob.position, [ob.heading], ob.velocity])
        g = numeric_gradient(flat, x0)
        ev = CbfEvaluation(h=h_of(s, ob), alpha=0.0, alpha0=0.0, alpha0_dot=0.0, d_min=1.0, active=True,
                           grad_a=BodyGradient(g[0:2], g[2:3], g[3:5]),
                           grad_b=BodyGradient(g[5:7], g[7:8], g[8:10]))
        drift, inp = barrier_rates(s)
        lf, lg = lie_derivatives(ev, drift, ob.rates(), inp)
        dt = 1e-4
        h_fwd = h_of(rk4_step(s, u, dt), obs.at(t0 + dt))
        h_bwd = h_of(rk4_step(s, u, -dt), obs.at(t0 - dt))
        assert lf + lg @ u == pytest.approx((h_fwd - h_bwd) / (2 * dt), rel=1e-5, abs=1e-6)


def test_input_enters_through_heading_at_rest() -> None:
    # v = 0: ẋ2 does not depend on u1, but the polygon still rotates: L_g h[0] = ∂h/∂θ_A.
    s = np.array([0.0, 0.0, 0.4, 0.0])
    drift, inp = barrier_rates(s)
    z = np.zeros(2)
    ev = CbfEvaluation(0.5, 1.0, 0.5, 0.0, 1.0, True, BodyGradient(z, np.array([0.7]), np.array([0.2, -0.1])),
                       BodyGradient(z, np.zeros(1), z))
    _, lg = lie_derivatives(ev, drift, drift, inp)
    assert lg[0] == pytest.approx(0.7)
    assert lg[1] == pytest.approx(0.2 * math.cos(0.4) - 0.1 * math.sin(0.4))


def test_real_barrier_dh_dt_matches_finite_difference(rng) -> None:
    """Same check with the generated DP-CBF (eqs. 36, 37, 42), α̇0 from the actual heading rate u1."""
    cbf = DirectionalProjectionCbf2D(BOX, BOX, Alpha0Schedule(tau=0.5, delta=0.05))
    obs = CircularArcMotion(p0=(6.0, 5.0), v0=(-0.3, -0.2), omega=-0.07)
    checked = 0
    for _ in range(5000):
        if checked == 8:
            break
        s = np.array([*rng.uniform(-1, 1, 2), rng.uniform(0, math.pi / 2), rng.uniform(0.3, 1.2)])
        u, t0 = rng.uniform(-0.8, 0.8, 2), rng.uniform(0, 5)

        def ev_at(s_, t_):
            ob = obs.at(t_)
            b = body_state(s_)
            return cbf.evaluate(b.position, b.orientation, b.velocity, ob.position, ob.heading, ob.velocity,
                                heading_rate_a=u[0], heading_rate_b=ob.heading_rate)

        ev = ev_at(s, t0)
        if not ev.active or ev.d_min < 0.2:
            continue
        dt = 1e-5
        h_f, h_b = ev_at(rk4_step(s, u, dt), t0 + dt).h, ev_at(rk4_step(s, u, -dt), t0 - dt).h
        fwd, bwd = (h_f - ev.h) / dt, (ev.h - h_b) / dt
        if abs(fwd - bwd) > 1e-3 * (1 + abs(fwd)):
            continue  # an extreme-vertex switch (kink of eq. 42) lies within dt: no derivative here
        drift, inp = barrier_rates(s)
        lf, lg = lie_derivatives(ev, drift, obs.at(t0).rates(), inp)
        assert lf + lg @ u == pytest.approx(0.5 * (fwd + bwd), rel=1e-4, abs=1e-5)
        checked += 1
    assert checked == 8, "too few smooth, active states drawn"


def test_arc_motion_derivatives() -> None:
    m = CircularArcMotion(p0=(13.5, 12.36), v0=(-0.1, -0.2), omega=-0.07)
    for t in (0.0, 3.0, 17.5):
        a, dt = m.at(t), 1e-6
        p, q = m.at(t + dt), m.at(t - dt)
        np.testing.assert_allclose((p.position - q.position) / (2 * dt), a.velocity, atol=1e-8)
        np.testing.assert_allclose((p.velocity - q.velocity) / (2 * dt), a.acceleration, atol=1e-8)
        assert (p.heading - q.heading) / (2 * dt) == pytest.approx(-0.07)
        assert np.linalg.norm(a.velocity) == pytest.approx(math.hypot(0.1, 0.2))
        assert abs(wrap_angle(a.heading - math.atan2(a.velocity[1], a.velocity[0]))) < 1e-12  # long side ∥ v
    c = CircularArcMotion(p0=(0.75, 5.65), v0=(0.5, -0.2))
    np.testing.assert_allclose(c.at(4.0).position, [2.75, 4.85], atol=1e-12)
    np.testing.assert_allclose(c.at(4.0).acceleration, [0.0, 0.0])
    with pytest.raises(ValueError):
        CircularArcMotion(p0=(0, 0), v0=(0.0, 0.0))


def test_tracker() -> None:
    tr = LineTracker(origin=(0.0, 0.0), line_heading=math.pi / 4, v_des=1.0)
    np.testing.assert_allclose(tr(np.array([2.0, 2.0, math.pi / 4, 1.0])), [0.0, 0.0], atol=1e-12)
    assert tr.cross_track_error(np.array([0.0, 1.0])) == pytest.approx(1 / math.sqrt(2))  # left: positive
    u = tr(np.array([0.0, 1.0, math.pi / 4, 0.5]))
    assert u[0] < 0 and u[1] == pytest.approx(0.5)  # turn right towards the line, speed up
    np.testing.assert_allclose(tr.brake(np.array([0.0, 0.0, 0.0, 0.8])), [0.0, -1.6])
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
