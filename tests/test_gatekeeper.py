"""sims.mobile.backup / gatekeeper: backup rollouts, their certificate, and the gatekeeper's choices."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import shapely

from sims.config import ScenarioError, build
from sims.mobile import backup as B
from sims.mobile.gatekeeper import STATUS_BACKUP, STATUS_PLAN, STATUS_QP, Gatekeeper, ObstacleNow
from sims.mobile.obstacles import CircularArcMotion
from sims.mobile.scenario import PAPER_SCENARIO, Scenario
from sims.mobile.simulate import simulate
from sims.mobile.unicycle import rk4_step
from sims.suite.scenes import base_data

U_MIN, U_MAX = np.array((-2.0, -1.0)), np.array((2.0, 1.0))
HALF = np.array((1.5, 1.0))
DT = 0.01
D45 = np.array((math.cos(math.pi / 4), math.sin(math.pi / 4)))
N45 = np.array((-D45[1], D45[0]))


def _rect(pose, half) -> shapely.Polygon:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    corners = [(sx * half[0], sy * half[1]) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return shapely.Polygon([(pose[0] + c * x - s * y, pose[1] + s * x + c * y) for x, y in corners])


def test_policies_reach_their_speed_exactly_within_the_box(rng):
    pol = B.family(2.0)
    v0 = rng.uniform(-2.5, 2.5, pol.shape[0])
    u1, u2 = B.policy_inputs(v0, pol, 600, DT, U_MIN, U_MAX)
    assert np.all((u1 >= U_MIN[0]) & (u1 <= U_MAX[0]) & (u2 >= U_MIN[1] - 1e-12) & (u2 <= U_MAX[1] + 1e-12))
    v_end = v0 + DT * u2.sum(axis=1)
    np.testing.assert_allclose(v_end, pol[:, 2], atol=1e-12)
    turning = np.abs(u1).sum(axis=1) * DT
    np.testing.assert_allclose(turning, np.abs(pol[:, 0]) * pol[:, 1], atol=1e-9)


def test_rollout_matches_the_simulated_rk4_replay(rng):
    pol = B.family(2.0)
    s0 = np.array((1.0, -2.0, 0.7, 0.8))
    u1, u2 = B.policy_inputs(np.full(pol.shape[0], s0[3]), pol, 800, DT, U_MIN, U_MAX)
    poses = B.rollout(s0, u1, u2, DT)
    for i in rng.choice(pol.shape[0], 6, replace=False):
        s = s0.copy()
        for k in range(800):
            s = rk4_step(s, np.array((u1[i, k], u2[i, k])), DT)
        np.testing.assert_allclose(poses[i, -1], s[:3], atol=1e-7)


def test_prediction_is_the_arc_motion_of_the_scenes():
    m = CircularArcMotion(p0=(3.0, -1.0), v0=(0.4, 0.7), omega=-0.07)
    now = m.at(2.5)
    times = np.array((0.0, 1.0, 7.3, 20.0))
    pr = B.predict(now.position[None], np.array([now.heading]), now.velocity[None],
                   np.array([now.heading_rate]), HALF[None], times)
    for j, tau in enumerate(times):
        ref = m.at(2.5 + tau)
        np.testing.assert_allclose(pr.pose[0, j, :2], ref.position, atol=1e-12)
        assert pr.pose[0, j, 2] == pytest.approx(ref.heading)


def test_separating_gap_is_a_distance_lower_bound_and_exact_on_overlap(rng):
    for _ in range(400):
        pa = np.r_[rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi)]
        pb = np.r_[rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi)]
        hb = rng.uniform(0.3, 2.0, 2)
        gap = float(B.sat_gap(pa, HALF, pb, hb))
        a, b = _rect(pa, HALF), _rect(pb, hb)
        if a.intersects(b):
            assert gap <= 1e-12
        else:
            assert 0.0 < gap <= a.distance(b) + 1e-12


def _now(position, velocity, omega=0.0, half=HALF) -> ObstacleNow:
    v = np.asarray(velocity, dtype=float)
    return ObstacleNow(np.asarray(position, dtype=float), math.atan2(v[1], v[0]), v, omega, half)


def test_an_unsafe_qp_input_is_overridden_and_a_safe_one_kept():
    gk = Gatekeeper(HALF, DT, U_MIN, U_MAX, horizon=8.0, margin=0.05)
    s = np.array((0.0, 0.0, 0.0, 1.0))  # east at 1 m/s
    wall = [_now((9.0, 0.0), (-1.0, 0.0), half=np.array((1.0, 4.0)))]  # oncoming at 1 m/s
    u, status = gk.filter(s, np.array((0.0, 1.0)), wall)  # full throttle into it
    assert status == STATUS_QP  # 6.5 m gap: throttle now, then reversing is still certified
    assert gk.policies[gk.preferred, 2] < 0  # the plan behind it reverses
    near = [_now((4.6, 0.0), (-1.0, 0.0), half=np.array((1.0, 4.0)))]  # 2.1 m gap, closing at 2 m/s
    u, status = gk.filter(s, np.array((0.0, 1.0)), near)
    assert status in (STATUS_BACKUP, STATUS_PLAN) and u[1] < 0
    far = [_now((60.0, 30.0), (0.0, 1.0))]
    u, status = gk.filter(s, np.array((0.3, 0.5)), far)
    assert status == STATUS_QP and np.array_equal(u, (0.3, 0.5))


def test_a_committed_plan_is_followed_when_nothing_new_certifies():
    gk = Gatekeeper(HALF, DT, U_MIN, U_MAX, horizon=4.0, margin=0.05)
    s = np.array((0.0, 0.0, 0.0, 0.0))
    u, status = gk.filter(s, np.zeros(2), [_now((30.0, 0.0), (-1.0, 0.0))])
    assert status == STATUS_QP and gk.plan is not None
    trap = [_now((2.6, 0.0), (-1.0, 0.0)), _now((-2.6, 0.0), (1.0, 0.0))]  # pinched from both sides
    planned = gk.plan[0].copy()
    u, status = gk.filter(s, np.zeros(2), trap)
    assert status == STATUS_PLAN and np.array_equal(u, planned)


def _scenario(**sections) -> Scenario:
    data = copy.deepcopy(base_data(str(PAPER_SCENARIO)))  # the paper's method: no backup
    data["obstacles"] = [{"name": "x", "length": 3.0, "width": 2.0, "position": list(14 * D45),
                          "velocity": list(-0.4 * D45), "omega": 0.0}]
    data.update(duration=30.0, **sections)
    return build(Scenario, data)


def test_backup_section_is_validated():
    assert _scenario().backup.mode == "off"
    with pytest.raises(ScenarioError, match="backup"):
        _scenario(backup={"mode": "sometimes"})
    with pytest.raises(ScenarioError, match="horizon"):
        _scenario(backup={"mode": "gatekeeper", "horizon": 0.0})
    with pytest.raises(ScenarioError, match="backup"):
        _scenario(backup={"mode": "gatekeeper", "horizon_s": 3.0})


def test_the_gatekeeper_avoids_a_head_on_obstacle_the_cbf_alone_hits():
    off = simulate(_scenario())
    on = simulate(_scenario(backup={"mode": "gatekeeper"}))
    assert sum(off.contact_episodes) > 0  # on a collision course from rest: the QP brakes and is hit
    assert sum(on.contact_episodes) == 0 and on.d_min.min() >= 0.05 - 1e-6
    assert on.guard.count(STATUS_BACKUP) + on.guard.count(STATUS_PLAN) > 0
    assert set(off.guard) == {"off"}


@pytest.mark.parametrize("kwargs", [{"horizon": 0.001}, {"horizon": math.inf}, {"margin": -0.1},
                                    {"stride": 0}, {"stride": 1.5}, {"dt": 0.0}])
def test_bad_gatekeeper_parameters_are_typed_errors(kwargs):
    from runtime.errors import InvalidParameterError
    args = {"half": HALF, "dt": DT, "u_min": U_MIN, "u_max": U_MAX, **kwargs}
    with pytest.raises(InvalidParameterError):
        Gatekeeper(**args)
    with pytest.raises(InvalidParameterError, match="contain u = 0"):
        Gatekeeper(HALF, DT, np.array((0.1, -1.0)), U_MAX)


def test_no_obstacle_passes_the_qp_input():
    gk = Gatekeeper(HALF, DT, U_MIN, U_MAX)
    u, status = gk.filter(np.array((0.0, 0.0, 0.0, 1.0)), np.array((0.2, 0.4)), [])
    assert status == STATUS_QP and np.array_equal(u, (0.2, 0.4))


def test_velocity_window_averages_the_perceived_velocities():
    gk = Gatekeeper(HALF, DT, U_MIN, U_MAX, velocity_window=0.03)  # 3 steps
    seq = [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (4.0, 4.0)]
    got = [gk._estimate([_now((30.0, 0.0), v)])[0] for v in seq]
    np.testing.assert_allclose(got[0], (1.0, 0.0))
    np.testing.assert_allclose(got[2], (2 / 3, 2 / 3))
    np.testing.assert_allclose(got[3], (5 / 3, 2.0))  # the oldest dropped
    with pytest.raises(Exception, match="velocity_window"):
        Gatekeeper(HALF, DT, U_MIN, U_MAX, velocity_window=-1.0)


def test_velocity_uncertainty_requires_clearance_growing_with_time_ahead():
    s = np.array((0.0, 0.0, 0.0, 0.0))
    side = [_now((0.0, 3.5), (1.0, 0.0))]  # passes 1.5 m beside the stopped robot
    exact = Gatekeeper(HALF, DT, U_MIN, U_MAX, horizon=4.0)
    _, status = exact.filter(s, np.zeros(2), side)
    assert status == STATUS_QP
    wary = Gatekeeper(HALF, DT, U_MIN, U_MAX, horizon=4.0, velocity_uncertainty=0.5)  # 2 m after 4 s
    pol_before = wary.policies.copy()
    _, status = wary.filter(s, np.zeros(2), side)
    assert np.array_equal(wary.policies, pol_before)
    assert status != STATUS_QP or wary.policies[wary.preferred, 2] != 0.0  # not staying put
