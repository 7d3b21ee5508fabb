"""Issue 15 item 1: every Panda body as a box barrier, its kinematics and the Lie derivatives of its CBF row
(docs/franka_bodies.md), checked by finite differences along the motion."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from runtime.errors import RobotDescriptionError
from runtime.robots.bodies import collision_boxes, read_stl
from runtime.robots.franka import FrankaModel
from sims.config import ScenarioError
from sims.franka.bodies import ALL_BODIES, EE_RIGID, ArmBodies
from sims.franka.controller import Controller
from sims.franka.scenario import DEFAULT_SCENARIO, load_scenario
from sims.franka.world import PandaPlant

LINKS = {f"panda_link{i}" for i in range(8)} | {"panda_hand", "panda_leftfinger", "panda_rightfinger"}


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


@pytest.fixture(scope="module")
def model():
    return FrankaModel()


@pytest.fixture(scope="module")
def arm(scenario):
    return ArmBodies(ALL_BODIES, scenario.block.size)


def test_boxes_contain_every_collision_point() -> None:
    boxes = collision_boxes()
    assert set(boxes) == LINKS
    for b in boxes.values():
        assert b.contains_points()
        assert abs(np.linalg.det(b.axes) - 1.0) < 1e-9
        # Tight: never more than twice the hull's volume (measured 1.24–2.0).
        assert b.volume <= 2.05 * ConvexHull(b.points).volume
    # The finger's four URDF boxes give 32 corners; the meshes ~100 vertices.
    assert len(boxes["panda_leftfinger"].points) == 32 and len(boxes["panda_hand"].points) > 50


def test_stl_reader_rejects_a_non_binary_file(tmp_path) -> None:
    bad = tmp_path / "x.stl"
    bad.write_bytes(b"solid ascii\n" * 10)
    with pytest.raises(RobotDescriptionError, match="binary STL"):
        read_stl(bad)


def _kin(arm, model, q, dq):
    return arm.kinematics(model.evaluate(q, dq), q, dq, list(range(len(arm.bodies))))


def test_body_kinematics_by_finite_differences(scenario, model, arm) -> None:
    """v_b = J_b q̇ is the rate of r_b and J_b q̈ + J̇_b q̇ the rate of v_b, along q(t) = q + q̇t + q̈t²/2,
    for the bodies rigid to E (eq. 46) and the Pinocchio links alike."""
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, dq, ddq = scenario.q0 + rng.normal(0, 0.3, 7), rng.normal(0, 1, 7), rng.normal(0, 1, 7)
        s = 1e-6

        def at(t, q=q, dq=dq, ddq=ddq):
            return _kin(arm, model, q + dq * t + 0.5 * ddq * t * t, dq + ddq * t)

        k0, kp, km = _kin(arm, model, q, dq), at(s), at(-s)
        for i, b in enumerate(arm.bodies):
            vel = (kp[i].pos - km[i].pos) / (2 * s)
            np.testing.assert_allclose(vel, k0[i].vel, atol=1e-8, err_msg=b.name)
            acc = k0[i].jac[:3] @ ddq + k0[i].bias
            np.testing.assert_allclose((kp[i].vel - km[i].vel) / (2 * s), acc, atol=1e-7, err_msg=b.name)
            w = (kp[i].rot @ km[i].rot.T - km[i].rot @ kp[i].rot.T) / (4 * s)  # skew part of Ṙ Rᵀ
            np.testing.assert_allclose([w[2, 1], w[0, 2], w[1, 0]], k0[i].omega, atol=1e-7, err_msg=b.name)
    assert {b.name for b in arm.bodies if b.frame is None} == {"block", *EE_RIGID}


def test_rows_predict_hdot_along_the_plant_motion(scenario, model) -> None:
    """L_f h + L_g h F (eq. 5 of docs/franka_bodies.md) equals the finite-difference ḣ of every imposed
    pair when the plant runs τ* = Jᵀ F + N τ for a short time (all pairs evaluated: no pre-filter)."""
    sc = replace(scenario, arm=replace(scenario.arm, prefilter_distance=10.0))
    ctrl = Controller(sc, model, use_cbf=False)
    rng = np.random.default_rng(4)
    checked = set()
    for trial in range(6):
        q = sc.q0 + rng.normal(0, 0.15, 7)
        dq = rng.normal(0, 0.6, 7)
        plant = PandaPlant(q)
        plant.dq = dq.copy()
        zero = np.zeros(7)
        st = ctrl.step(q, dq, q, zero, zero, t=0.0)  # nominal τ; the rows are still built
        f = st.wrench_ref + rng.normal(0, 5.0, 6)
        tau_star = st.terms.jac.T @ f + st.terms.null @ st.tau_nominal
        dt = 1e-5
        plant.step(tau_star, dt)
        for p in range(len(ctrl.barriers)):
            ctrl.barriers[p].imposed = False
        after = Controller(sc, model, use_cbf=False)
        st2 = after.step(plant.q, plant.dq, plant.q, zero, zero, t=dt)
        for p, (r0, r1) in enumerate(zip(st.rows, st2.rows, strict=True)):
            if not (r0.active and np.isfinite(r1.h)):
                continue
            pred = r0.lf + r0.lg @ f
            real = (r1.h - r0.h) / dt
            assert real == pytest.approx(pred, rel=2e-2, abs=2e-2 * (1 + abs(pred))), (trial, ctrl.pairs[p])
            checked.add(ctrl.pairs[p])
    assert {"block/cube", "panda_hand/cube", "panda_link6/cube"} <= checked


def test_obstacle_section_rejects_unknown_keys_and_accepts_a_velocity(tmp_path, scenario) -> None:
    base = str(DEFAULT_SCENARIO)
    bad = tmp_path / "bad.json"
    bad.write_text(f'{{"extends": "{base}", "obstacle": {{"speed": [0.1, 0, 0]}}}}')
    with pytest.raises(ScenarioError, match="obstacle.speed: unknown key"):
        load_scenario(bad)
    good = tmp_path / "moving.json"
    good.write_text(f'{{"extends": "{base}", "obstacle": {{"velocity": [0.0, -0.05, 0.0]}}}}')
    sc = load_scenario(good)
    np.testing.assert_array_equal(sc.obstacle.velocity, [0.0, -0.05, 0.0])
    np.testing.assert_array_equal(scenario.obstacle.velocity, np.zeros(3))
    two = tmp_path / "two.json"
    two.write_text(f'{{"extends": "{base}", "more_obstacles": [{{"size": [0.1, 0.1, 0.1], '
                   '"position": [0.4, 0.0, 0.3]}]}')
    with pytest.raises(ScenarioError, match="names must be unique"):
        load_scenario(two)
