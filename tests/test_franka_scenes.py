"""Issue 15 item 5: the scene files of Simulation 2 (moving, arc, two obstacles, tight pass), the closed-form
obstacle motion (sims/franka/motion.py) in the controller's rows and in the referee, and the figures and
animation the CLI writes."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from runtime.robots.franka import FrankaModel
from sims.franka.__main__ import main
from sims.franka.animation import frame_indices
from sims.franka.controller import Controller
from sims.franka.motion import obstacle_state
from sims.franka.scenario import DEFAULT_SCENARIO, load_scenario
from sims.franka.simulate import simulate
from sims.franka.world import PandaPlant, Referee

HERE = DEFAULT_SCENARIO.parent
SCENES = ("moving", "arc", "two_cubes", "tight")


@pytest.fixture(scope="module")
def shipped():
    return load_scenario()


@pytest.fixture(scope="module")
def model():
    return FrankaModel()


@pytest.mark.parametrize("name", SCENES)
def test_scene_files_load_and_change_only_the_obstacles(shipped, name) -> None:
    path = HERE / f"{name}.json"
    raw = json.loads(path.read_text())
    assert raw["extends"] == "scenario.json"
    assert set(raw) - {"extends", "description"} <= {"obstacle", "more_obstacles"}  # controller untouched
    sc = load_scenario(path)
    for section in ("robot", "block", "task", "cbf", "qp", "trigger", "arm"):
        assert _plain(getattr(sc, section)) == _plain(getattr(shipped, section)), section
    assert (sc.dt, sc.duration) == (shipped.dt, shipped.duration)
    assert [_plain(o) for o in sc.obstacle_list] != [_plain(o) for o in shipped.obstacle_list]


def _plain(section) -> str:
    return json.dumps(asdict(section), default=lambda a: np.asarray(a).tolist(), sort_keys=True)


def test_scene_contents(shipped) -> None:
    moving = load_scenario(HERE / "moving.json").obstacle
    np.testing.assert_array_equal(moving.velocity, [0.05, 0.05, 0.0])
    assert moving.omega == 0.0
    arc = load_scenario(HERE / "arc.json").obstacle
    assert arc.omega == 0.5 and np.linalg.norm(arc.velocity) == pytest.approx(0.08)
    # the arc passes within 1 cm of the shipped cube's centre at t = 1.5 s (its description)
    assert np.linalg.norm(arc.state(1.5).position - shipped.obstacle.position) < 0.01
    two = load_scenario(HERE / "two_cubes.json").obstacle_list
    assert [o.name for o in two] == ["cube", "cube2"]
    tight = load_scenario(HERE / "tight.json").obstacle
    assert tight.position[2] > shipped.obstacle.position[2] + 0.09  # up at the hand


def test_obstacle_motion_closed_form() -> None:
    p0, v0 = np.array([0.1, 0.2, 0.3]), np.array([0.08, -0.03, 0.01])
    for t in (0.0, 0.7, 3.0):  # ω = 0: constant velocity, exactly
        s = obstacle_state(p0, v0, 0.0, t)
        np.testing.assert_array_equal(s.position, p0 + t * v0)
        np.testing.assert_array_equal(s.velocity, v0)
        np.testing.assert_array_equal(s.acceleration, np.zeros(3))
    w, h = 0.8, 1e-5
    centre = p0[:2] + np.array([-v0[1], v0[0]]) / w  # centre of the horizontal circle
    for t in (0.0, 1e-10, 0.9, 4.0):
        s, a, b = (obstacle_state(p0, v0, w, t + d) for d in (0.0, h, -h))
        np.testing.assert_allclose((a.position - b.position) / (2 * h), s.velocity, atol=1e-8)
        np.testing.assert_allclose((a.velocity - b.velocity) / (2 * h), s.acceleration, atol=1e-8)
        assert np.linalg.norm(s.velocity[:2]) == pytest.approx(np.linalg.norm(v0[:2]), rel=1e-12)
        assert np.linalg.norm(s.position[:2] - centre) == pytest.approx(np.linalg.norm(v0[:2]) / w, rel=1e-9)
        assert s.position[2] == pytest.approx(p0[2] + t * v0[2])


def test_rows_predict_hdot_with_an_obstacle_on_an_arc(shipped, model) -> None:
    """L_f h + L_g h F equals the finite-difference ḣ with the obstacle turning fast (its acceleration
    enters through ∂α*/∂v_o, eq. 40); without that term the prediction would be off."""
    turning = replace(shipped.obstacle, velocity=np.array([0.4, 0.0, 0.0]), omega=6.0)
    sc = replace(shipped, obstacle=turning, arm=replace(shipped.arm, prefilter_distance=10.0))
    rng = np.random.default_rng(4)
    zero = np.zeros(7)
    checked, sensitive = set(), 0
    t0, dt = 0.0, 1e-5  # at t0 the cube is at the shipped centre, moving along x and accelerating along y
    ctrl, after = Controller(sc, model, use_cbf=False), Controller(sc, model, use_cbf=False)
    for trial in range(6):
        q, dq = sc.q0 + rng.normal(0, 0.15, 7), rng.normal(0, 0.6, 7)
        plant = PandaPlant(q)
        plant.dq = dq.copy()
        for c in (ctrl, after):  # each sample is a fresh activation
            for b in c.barriers:
                b.imposed = False
        st = ctrl.step(q, dq, q, zero, zero, t=t0)
        f = st.wrench_ref + rng.normal(0, 5.0, 6)
        plant.step(st.terms.jac.T @ f + st.terms.null @ st.tau_nominal, dt)
        st2 = after.step(plant.q, plant.dq, plant.q, zero, zero, t=t0 + dt)
        acc = turning.state(t0).acceleration
        for p, (r0, r1) in enumerate(zip(st.rows, st2.rows, strict=True)):
            if not (r0.active and np.isfinite(r1.h)):
                continue
            pred, real = r0.lf + r0.lg @ f, (r1.h - r0.h) / dt
            tol = 2e-2 * (1 + abs(pred))
            assert real == pytest.approx(pred, abs=tol), (trial, ctrl.pairs[p])
            checked.add(ctrl.pairs[p])
            grad_v = _obstacle_velocity_gradient(ctrl, p, st, sc, model, q, dq, t0)
            sensitive += abs(float(grad_v @ acc)) > 2 * tol
    assert "block/cube" in checked
    assert sensitive > 0  # the acceleration term matters in these samples


def _obstacle_velocity_gradient(ctrl, p, st, sc, model, q, dq, t):
    """∂α*/∂v_o of pair p at (q, q̇, t), from a fresh barrier evaluation."""
    i, _ = ctrl.pair_index[p]
    k = ctrl.arm.kinematics(st.terms, q, dq, [i])[0]
    o = sc.obstacle.state(t)
    ev = ctrl.barriers[p].barrier.evaluate(k.pos, k.rot, k.vel, o.position, np.eye(3), o.velocity,
                                           omega_a=k.omega)
    return np.asarray(ev.grad_b.velocity)


def test_moving_scene_moves_the_cube_for_controller_and_referee(model) -> None:
    sc = load_scenario(HERE / "moving.json", duration=0.05)
    o = sc.obstacle
    r = simulate(sc, use_cbf=True, model=model)
    np.testing.assert_allclose(r.obstacle_pos[:, 0], o.position + r.t[:, None] * o.velocity, atol=1e-15)
    np.testing.assert_allclose(np.diff(r.obstacle_pos[:, 0], axis=0) / sc.dt, np.tile(o.velocity, (50, 1)),
                               atol=1e-9)
    # the block referee measured against the moving cube, not against its start
    ref = Referee(sc.block.size, o.size)
    k = len(r.t) - 1
    moved = ref.distance(r.block_pos[k], r.block_rot[k], o.position + r.t[k] * o.velocity, np.eye(3))
    static = ref.distance(r.block_pos[k], r.block_rot[k], o.position, np.eye(3))
    assert r.distance[k] == pytest.approx(moved, abs=1e-12)
    assert abs(moved - static) > 1e-3
    # the body referee too: the block's distance there is the moving cube's
    assert r.bodies.of("block")[k] == pytest.approx(moved, abs=1e-6)


def test_frame_indices() -> None:
    idx = frame_indices(4001, 40)
    assert idx.size == 40 and idx[0] == 0 and idx[-1] == 4000 and np.all(np.diff(idx) > 0)
    assert frame_indices(5, 40).tolist() == [0, 1, 2, 3, 4]
    with pytest.raises(InvalidParameterError, match="at least 2 frames"):
        frame_indices(4001, 1)


def test_cli_writes_the_body_plot_and_the_animation(tmp_path, capsys) -> None:
    out = tmp_path / "moving"
    args = ["--scenario", str(HERE / "moving.json"), "--duration", "0.04", "--gif", "--out", str(out)]
    assert main(args) == 0
    for name in ("metrics.json", "fig5_scene.png", "fig6_barrier.png", "bodies_distance.png", "arm.gif"):
        assert (out / name).stat().st_size > 1000, name
    from PIL import Image

    with Image.open(out / "arm.gif") as gif:
        assert gif.n_frames == 40
    assert "arm.gif" in capsys.readouterr().out
    plain = tmp_path / "plain"
    main(["--scenario", str(HERE / "moving.json"), "--duration", "0.01", "--out", str(plain)])
    assert (plain / "bodies_distance.png").exists() and not (plain / "arm.gif").exists()


def test_arc_scene_file_reaches_controller_and_referee_alike(model) -> None:
    """``omega`` from the file: the controller's obstacle centre and the logged (refereed) one agree."""
    sc = load_scenario(HERE / "arc.json", duration=0.02)
    r = simulate(sc, use_cbf=False, model=model)
    ctrl = Controller(sc, model, use_cbf=False)
    for k in (0, 10, 20):
        np.testing.assert_array_equal(ctrl.obstacles[0].at(float(r.t[k])), r.obstacle_pos[k, 0])
    turn = np.arctan2(*r.obstacle_pos[-1, 0, 1::-1] - r.obstacle_pos[-2, 0, 1::-1])
    assert turn == pytest.approx(0.5 * float(r.t[-2]), abs=1e-3)  # heading of the motion turns at ω
