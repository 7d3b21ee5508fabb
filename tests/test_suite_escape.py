"""sims.suite.escape: avoidability by simple input programs, independent of the controller under test."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from sims.config import build
from sims.mobile.scenario import Scenario
from sims.mobile.simulate import simulate
from sims.mobile.unicycle import rk4_step
from sims.suite import escape as E
from sims.suite.scenes import base_data, nominal_trajectory, rectangle_polygon

D45 = np.array((math.cos(math.pi / 4), math.sin(math.pi / 4)))
N45 = np.array((-D45[1], D45[0]))


def _scene(position, velocity, length=3.0, width=2.0) -> Scenario:
    data = copy.deepcopy(base_data())
    data["obstacles"] = [{"name": "x", "length": length, "width": width,
                          "position": list(map(float, position)), "velocity": list(map(float, velocity)),
                          "omega": 0.0}]
    return build(Scenario, data)


def test_separation_is_exact_for_intersection_and_a_distance_lower_bound(rng):
    for _ in range(500):
        a = np.array([*rng.uniform(-4, 4, 2), rng.uniform(-4, 4)])
        b = np.array([*rng.uniform(-4, 4, 2), rng.uniform(-4, 4)])
        size_b = tuple(rng.uniform(1, 4, 2))
        g = float(E.separation(a, b, (3.0, 2.0), size_b))
        d = rectangle_polygon(a[:2], a[2], 3.0, 2.0).distance(rectangle_polygon(b[:2], b[2], *size_b))
        assert (g > 0) == (d > 0)
        assert g <= d + 1e-12


def test_batched_integrator_matches_the_scalar_rk4(rng):
    s = np.column_stack((rng.normal(size=(50, 2)), rng.uniform(-3, 3, 50), rng.uniform(-1, 1.5, 50)))
    u = rng.uniform(-2, 2, (50, 2))
    got = E._rk4_batch(s, u[:, 0], u[:, 1], 0.01)
    want = np.array([rk4_step(si, ui, 0.01) for si, ui in zip(s, u, strict=True)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def test_rollout_matches_the_scalar_replay():
    sc = _scene(20 * D45 + 8 * N45, -0.8 * N45)
    nom, p = nominal_trajectory(), E.programs("other")
    idx = [0, 7, 400, p.t_switch.size - 1]
    sub = E.Programs(p.t_switch[idx], p.turn_rate[idx], p.turn_time[idx], p.v_target[idx],
                     family=tuple(p.family[i] for i in idx))
    poses = E.rollout(sc, nom, sub)
    for m in range(len(idx)):
        np.testing.assert_allclose(poses[:, m], E.replay(sc, nom, sub, m), atol=1e-9)


def test_stopping_avoids_a_crossing_the_nominal_run_hits():
    sc = _scene(10 * D45 + 8 * N45, -0.8 * N45)
    assert sum(simulate(sc, use_cbf=False).contact_episodes) > 0
    res = E.check_avoidable(sc, nominal_trajectory())
    assert res.avoidable and res.family == "stop"
    assert res.witness is not None and res.witness["clearance"] >= E.MARGIN
    assert res.tried == len(E.T_SWITCH)


def test_an_oncoming_obstacle_needs_more_than_stopping():
    sc = _scene(14 * D45, -0.4 * D45)  # stopped, the robot is hit at about t = 27 s
    assert sum(simulate(sc, use_cbf=False).contact_episodes) > 0
    res = E.check_avoidable(sc, nominal_trajectory())
    assert res.avoidable and res.family in ("turn", "reverse", "straight")
    w = res.witness
    assert w is not None and w["family"] != "stop" and w["clearance"] >= E.MARGIN
    # the witness is a real escape: replayed and refereed again here
    p = E.programs("other")
    i = next(k for k in range(p.t_switch.size) if p.describe(k) == {x: w[x] for x in p.describe(0)})
    d, hit = E.referee(sc, E.replay(sc, nominal_trajectory(), p, i), E.obstacle_poses(sc))
    assert d == pytest.approx(w["clearance"]) and not hit


def test_a_grazing_escape_does_not_count():
    # the obstacle stops short of the stopped robot by less than MARGIN (0.02 m)
    sc = _scene(12.02 * D45, -0.3 * D45)
    res = E.check_avoidable(sc, nominal_trajectory())
    assert res.family != "stop"


def test_a_wall_faster_than_the_robot_can_flee_is_unavoidable():
    # 30 m wide, 5 m/s, 4.5 m ahead: from rest at |u2| <= 2 m/s² the robot covers t² m, the wall 5t m
    sc = _scene(8 * D45, -5.0 * D45, length=4.0, width=30.0)
    res = E.check_avoidable(sc, nominal_trajectory())
    assert not res.avoidable and res.witness is None and res.family is None
    assert res.tried == len(E.T_SWITCH) + E.programs("other").t_switch.size


def test_programs_stay_within_the_input_box():
    sc = _scene(10 * D45 + 8 * N45, -0.8 * N45)
    p = E.programs("other")
    for t in (0.0, 3.0, 30.0):
        u1, u2 = E.program_inputs(p, t, np.full(p.t_switch.size, 5.0), sc.qp.u_min, sc.qp.u_max)
        assert np.all((u1 >= sc.qp.u_min[0]) & (u1 <= sc.qp.u_max[0]))
        assert np.all((u2 >= sc.qp.u_min[1]) & (u2 <= sc.qp.u_max[1]))
