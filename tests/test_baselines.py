"""Baseline barriers of issue 11 (runtime/barriers/baselines): exact gradients, containment, the time
derivative the CBF-QP predicts (eq. 40) against the realized one, and typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.barriers.barrier import lie_derivatives
from runtime.barriers.baselines.circles import bounding_circle, covering_circles
from runtime.barriers.baselines.collision_cone import CollisionConeCbf2D
from runtime.barriers.baselines.distance_hocbf import DistanceHocbf2D
from runtime.errors import GeometryError, InvalidParameterError, NonFiniteInputError
from runtime.geometry.polygon2d import rectangle

ROBOT, OBST = rectangle(3.0, 2.0), rectangle(4.0, 1.5)


def _flat(ev):
    a, b = ev.grad_a, ev.grad_b
    return np.concatenate((a.position, a.orientation, a.velocity, b.position, b.orientation, b.velocity))


def _h(bar, x, wb):
    return bar.evaluate(x[0:2], float(x[2]), x[3:5], x[5:7], float(x[7]), x[8:10], heading_rate_b=wb).h


def _fd(bar, x, wb, step=1e-6):
    g = np.empty(10)
    for i in range(10):
        e = np.zeros(10)
        e[i] = step
        g[i] = (_h(bar, x + e, wb) - _h(bar, x - e, wb)) / (2 * step)
    return g


def _state(rng):
    pa = rng.uniform(-1, 1, 2)
    ang = rng.uniform(-math.pi, math.pi)
    pb = pa + rng.uniform(5.0, 9.0) * np.array((math.cos(ang), math.sin(ang)))
    return np.concatenate((pa, [rng.uniform(-3, 3)], rng.uniform(-1, 1, 2), pb, [rng.uniform(-3, 3)],
                           rng.uniform(-1, 1, 2)))


@pytest.mark.parametrize("circles", [1, 3])
def test_distance_hocbf_gradient_matches_central_differences(rng, circles):
    bar = DistanceHocbf2D(ROBOT, OBST, gamma1=0.8, circles=circles)
    for _ in range(50):
        x, wb = _state(rng), float(rng.uniform(-0.2, 0.2))
        ev = bar.evaluate(x[0:2], float(x[2]), x[3:5], x[5:7], float(x[7]), x[8:10], heading_rate_b=wb)
        g = _fd(bar, x, wb)
        assert np.allclose(_flat(ev), g, atol=1e-6, rtol=1e-5), (x, _flat(ev), g)
        assert ev.grad_a.orientation[0] == 0.0 and ev.active


def test_c3bf_gradient_matches_central_differences(rng):
    bar = CollisionConeCbf2D(ROBOT, OBST)
    for _ in range(50):
        x = _state(rng)
        ev = bar.evaluate(x[0:2], float(x[2]), x[3:5], x[5:7], float(x[7]), x[8:10])
        assert np.allclose(_flat(ev), _fd(bar, x, 0.0), atol=1e-6, rtol=1e-5)


def test_c3bf_sign_is_the_collision_cone():
    """Head-on closing inside the cone: h < 0; moving past outside it, or apart: h > 0 (Thontepu eq. 7)."""
    bar = CollisionConeCbf2D(ROBOT, OBST)
    r = bar.radius
    z = np.zeros(2)
    closing = bar.evaluate(z, 0.0, np.array((1.0, 0.0)), np.array((10.0, 0.0)), 0.0, z)
    past = bar.evaluate(z, 0.0, np.array((1.0, 0.0)), np.array((10.0, 1.2 * r)), 0.0, z)
    apart = bar.evaluate(z, 0.0, np.array((-1.0, 0.0)), np.array((10.0, 0.0)), 0.0, z)
    assert closing.h < 0 < past.h and apart.h > 0
    # on the cone's edge h = 0: relative velocity tangent to the disc of radius r
    p = np.array((10.0, 0.0))
    phi = math.asin(r / 10.0)
    v = -np.array((math.cos(phi), math.sin(phi)))
    edge = bar.evaluate(z, 0.0, -v, p, 0.0, z, heading_rate_b=0.0)
    assert abs(edge.h) < 2e-2  # |v|_ε = |v| − O(ε)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.5, 4.0), st.floats(0.5, 4.0), st.integers(1, 5))
def test_covering_circles_contain_the_rectangle(length, width, n):
    rect = rectangle(length, width)
    cover = covering_circles(rect, n)
    g = np.random.default_rng(0).uniform(-0.5, 0.5, (400, 2)) * (length, width)
    pts = np.vstack((g, rect))
    d = np.linalg.norm(pts[:, None, :] - cover.offsets[None], axis=2).min(axis=1)
    assert np.all(d <= cover.radius + 1e-12)
    assert bounding_circle(rect).radius == pytest.approx(0.5 * math.hypot(length, width))


def test_more_circles_are_tighter():
    assert covering_circles(OBST, 3).radius < covering_circles(OBST, 1).radius


def test_distance_hocbf_clearance_bounds_the_polygon_distance(rng):
    bar = DistanceHocbf2D(ROBOT, OBST, circles=2)
    for _ in range(100):
        x = _state(rng)
        d = bar.distance(x[0:2], float(x[2]), x[5:7], float(x[7])).distance
        assert bar.clearance(x[0:2], x[5:7], float(x[7])) <= d + 1e-12


@pytest.mark.parametrize("make", [lambda: DistanceHocbf2D(ROBOT, OBST, 1.0, circles=3),
                                  lambda: CollisionConeCbf2D(ROBOT, OBST)])
def test_lie_derivatives_predict_the_realized_rate(make):
    """Unicycle (sims.mobile.unicycle) against an obstacle on an arc: L_f h + L_g h u (eq. 40) equals the
    finite-difference rate of h along the exact motion."""
    from sims.mobile.obstacles import CircularArcMotion
    from sims.mobile.unicycle import barrier_rates, body_state, rk4_step

    bar = make()
    motion = CircularArcMotion((7.0, 3.0), (-0.6, -0.3), omega=0.08)
    s, u, dt = np.array((0.0, 0.0, 0.4, 0.7)), np.array((0.3, -0.5)), 1e-5

    def h_at(s_, t):
        o, e = motion.at(t), body_state(s_)
        return bar.evaluate(e.position, e.orientation, e.velocity, o.position, o.heading, o.velocity,
                            heading_rate_b=o.heading_rate)

    ev, o = h_at(s, 0.0), motion.at(0.0)
    drift, inp = barrier_rates(s)
    lf, lg = lie_derivatives(ev, drift, o.rates(), inp)
    realized = (h_at(rk4_step(s, u, dt), dt).h - h_at(rk4_step(s, u, -dt), -dt).h) / (2 * dt)
    assert lf + lg @ u == pytest.approx(realized, rel=1e-5, abs=1e-7)
    assert np.linalg.norm(lg) > 0


def test_typed_errors():
    with pytest.raises(InvalidParameterError, match="gamma1"):
        DistanceHocbf2D(ROBOT, OBST, gamma1=0.0)
    with pytest.raises(InvalidParameterError, match="circles"):
        DistanceHocbf2D(ROBOT, OBST, circles=0)
    with pytest.raises(InvalidParameterError, match="margin"):
        CollisionConeCbf2D(ROBOT, OBST, margin=-1.0)
    with pytest.raises(InvalidParameterError, match="smoothing"):
        CollisionConeCbf2D(ROBOT, OBST, smoothing=0.0)
    with pytest.raises(GeometryError):
        CollisionConeCbf2D([[0, 0], [1, 1]], OBST)
    z = np.zeros(2)
    for bar in (DistanceHocbf2D(ROBOT, OBST), CollisionConeCbf2D(ROBOT, OBST)):
        with pytest.raises(InvalidParameterError, match="pos_b"):
            bar.evaluate(z, 0.0, z, np.zeros(3), 0.0, z)
        with pytest.raises(InvalidParameterError, match="heading_b"):
            bar.evaluate(z, 0.0, z, z, "x", z)
        with pytest.raises(NonFiniteInputError):
            bar.evaluate(z, 0.0, np.array((math.nan, 0.0)), np.ones(2) * 9, 0.0, z)


def test_scenario_selects_the_barrier_by_name():
    from sims.config import ScenarioError
    from sims.mobile.simulate import default_barrier
    from sims.suite.scenes import generate_scene

    scene = generate_scene(1)
    kinds = {"dp": "LatchedBarrier", "distance_hocbf": "DistanceHocbf2D", "c3bf": "CollisionConeCbf2D"}
    for kind, cls in kinds.items():
        sc = scene.scenario({"barrier": {"kind": kind, "circles": 2}})
        assert type(default_barrier(sc, 0)).__name__ == cls
    assert default_barrier(scene.scenario({"barrier": {"kind": "distance_hocbf", "circles": 3}}),
                           0).cover_b.offsets.shape == (3, 2)
    with pytest.raises(ScenarioError, match="barrier.kind"):
        scene.scenario({"barrier": {"kind": "nope"}})
    with pytest.raises(ScenarioError, match="barrier.circles"):
        scene.scenario({"barrier": {"kind": "distance_hocbf", "circles": 0}})


def test_baseline_runs_in_the_closed_loop_without_contact():
    """Seed 2 of the suite (3 obstacles met within 10 s), 12 s: the nominal run hits all three; each
    baseline keeps the referee's bodies apart."""
    from sims.mobile.simulate import simulate
    from sims.suite.scenes import generate_scene

    assert sum(simulate(generate_scene(2).scenario({"duration": 12.0}), use_cbf=False).contact_episodes) == 3
    for kind in ("distance_hocbf", "c3bf"):
        sc = generate_scene(2).scenario({"barrier": {"kind": kind}, "backup": {"mode": "off"},
                                         "duration": 12.0})
        r = simulate(sc)
        assert sum(r.contact_episodes) == 0 and r.controller_stats["brake"] == 0
        assert np.all(r.active)
