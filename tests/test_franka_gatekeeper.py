"""The certified brake-and-hold backup of Simulation 2 (``sims.franka.gatekeeper``): the obstacle prediction
against the scripted motion, the certificate on constructed scenes, the filter's statuses and the scenario
section."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from runtime.robots.franka import FrankaModel
from sims.config import ScenarioError, build, merge, read_scenario
from sims.franka.bodies import ArmBodies
from sims.franka.gatekeeper import ArmGatekeeper, turn_rate
from sims.franka.motion import ObstacleState, obstacle_state
from sims.franka.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from sims.franka.world import PandaPlant

EDGE = 0.1


@pytest.fixture(scope="module")
def setup() -> dict[str, Any]:
    sc = load_scenario(DEFAULT_SCENARIO)
    arm = ArmBodies(sc.arm.body_names, sc.block.size)
    model = FrankaModel()
    plant = PandaPlant(sc.q0)
    q0 = sc.q0
    centres = ArmGatekeeper(arm, np.full((1, 3), EDGE), plant.effort_limit, sc.dt)._centres(q0[None, :])[0]
    return {"sc": sc, "arm": arm, "model": model, "limit": plant.effort_limit, "q0": q0, "centres": centres}


def _gate(setup: dict[str, Any], **kw: Any) -> ArmGatekeeper:
    return ArmGatekeeper(setup["arm"], np.full((1, 3), EDGE), setup["limit"], setup["sc"].dt, **kw)


def _cube(p: Any, v: Any = (0.0, 0.0, 0.0), omega: float = 0.0, t: float = 0.0) -> list[ObstacleState]:
    return [obstacle_state(np.asarray(p, float), np.asarray(v, float), omega, t)]


@pytest.mark.parametrize(("v", "omega"), [((0, 0, 0), 0.0), ((0.05, -0.03, 0.01), 0.0),
                                          ((0.08, 0.02, 0), 0.5), ((0.0, 0.06, 0.0), -0.3)])
def test_prediction_is_the_scripted_motion(setup: dict[str, Any], v: Any, omega: float) -> None:
    """From the state read at t = 0.7 s, the prediction is the scripted motion at 0.7 s + s."""
    gate = _gate(setup)
    p0 = np.array([0.3, 0.2, 0.5])
    now = _cube(p0, v, omega, 0.7)
    assert turn_rate(now[0]) == pytest.approx(omega if any(v[:2]) else 0.0, abs=1e-12)
    s = np.linspace(0.0, 4.0, 41)
    got = gate._predict(now, s)[:, 0]
    truth = np.array([obstacle_state(p0, np.asarray(v, float), omega, 0.7 + x).position for x in s])
    assert np.max(np.abs(got - truth)) < 1e-12


def test_certificate_on_constructed_scenes(setup: dict[str, Any]) -> None:
    gate = _gate(setup, horizon=3.0)
    q0, dq0 = setup["q0"], np.zeros(7)
    hand = setup["centres"][setup["arm"].names.index("panda_hand")]
    far = hand + np.array([0.0, 0.0, 1.0])
    assert gate.certify(q0, dq0, 0.0, _cube(far))  # at rest, the cube 1 m above the hand
    assert not gate.certify(q0, dq0, 0.0, _cube(hand))  # the cube on the hand
    # a cube 0.6 m away coming at 0.3 m/s arrives within the 3 s horizon: not certified; at 0.1 m/s it
    # is still 0.3 m away at the horizon: certified
    start = hand + np.array([0.6, 0.0, 0.0])
    assert not gate.certify(q0, dq0, 0.0, _cube(start, (-0.3, 0.0, 0.0)))
    assert gate.certify(q0, dq0, 0.0, _cube(start, (-0.1, 0.0, 0.0)))
    # turning fast towards a cube that is clear at rest: not certified while it lies within the braking
    # path plus the (direction-blind) inter-sample allowance, certified beyond both
    fast = np.zeros(7)
    fast[0] = 2.0  # joint 1 turns the whole arm about z [rad/s]
    radius = float(np.linalg.norm(hand[:2]))
    tangent = np.array([-hand[1], hand[0], 0.0]) / radius  # the hand's direction of motion
    brake = radius * 2.0 / gate.gain  # arc length the hand covers while braking (≈ 6 cm)
    allowance = 0.5 * gate.sample_dt * float(gate._lever[:, 0].max()) * 2.0  # the first sample's allowance
    ds = np.arange(0.05, 0.6, 0.002)
    d_rest = next(d for d in ds if gate.certify(q0, dq0, 0.0, _cube(hand + tangent * d)))
    assert not gate.certify(q0, fast, 0.0, _cube(hand + tangent * (d_rest + 0.5 * allowance)))
    assert not gate.certify(q0, -fast, 0.0, _cube(hand + tangent * (d_rest + 0.5 * allowance)))
    assert gate.certify(q0, fast, 0.0, _cube(hand + tangent * (d_rest + allowance + 2.0 * brake)))


def test_filter_statuses(setup: dict[str, Any]) -> None:
    gate = _gate(setup, horizon=2.0)
    q0, dq = setup["q0"], np.zeros(7)
    terms = setup["model"].evaluate(q0, dq)
    hand = setup["centres"][setup["arm"].names.index("panda_hand")]
    tau_hold = terms.nle.copy()
    tau, st = gate.filter(q0, dq, terms, tau_hold, _cube(hand + np.array([0.0, 0.0, 1.0])))
    assert st == "qp" and np.array_equal(tau, tau_hold)
    tau, st = gate.filter(q0, dq, terms, tau_hold, _cube(hand))  # nothing certifiable: brake (= hold here)
    assert st == "plan" and np.allclose(tau, terms.nle)  # a plan was committed at the first call
    fresh = _gate(setup, horizon=2.0)
    _, st = fresh.filter(q0, dq, terms, tau_hold, _cube(hand))
    assert st == "uncertified" and fresh.counts["uncertified"] == 1
    with pytest.raises(InvalidParameterError):
        _gate(setup, gain=0.0)
    with pytest.raises(InvalidParameterError):
        _gate(setup, margin=-0.01)


def test_backup_section_of_the_scenario() -> None:
    data = read_scenario(DEFAULT_SCENARIO)
    sc = build(Scenario, merge(data, {"backup": {"mode": "gatekeeper", "horizon": 2.5}}), file="<t>")
    assert sc.backup.mode == "gatekeeper" and sc.backup.horizon == 2.5 and sc.backup.margin == 0.01
    assert load_scenario(DEFAULT_SCENARIO).backup.mode == "off"  # shipped default
    for bad in ({"mode": "always"}, {"horizon": 0.0}, {"margin": -1.0}, {"brake": 3.0}):
        with pytest.raises(ScenarioError):
            build(Scenario, merge(data, {"backup": bad}), file="<t>")
    assert dataclasses.is_dataclass(sc.backup)


def test_suite_seed_where_the_shipped_settings_touch_is_clear_with_the_backup() -> None:
    """Seed 5 (a cube on an arc): the shipped DP-CBF goes 2.8 cm into it (docs/franka_suite); with the
    backup every body stays clear, the backup acts, and the arm stops short of its goal (the price)."""
    from sims.franka.suite.task import run_seed, variants

    (r,) = run_seed(5, [variants()["shipped_gk"]])
    assert "error" not in r, r.get("error")
    assert r["kind"] == "arc" and r["avoidable"]
    assert not r["collided"] and r["bodies_in_contact"] == []
    assert r["min_distance"] == pytest.approx(0.0110, abs=3e-3)  # the suite run of docs/franka_suite_gk
    assert r["guard"]["backup"] > 0 and r["guard"].get("uncertified", 0) == 0
    assert r["final_tracking_error"] > 0.1


def test_tight_backup_scene_is_the_tight_pass_with_the_backup() -> None:
    tight = load_scenario(DEFAULT_SCENARIO.with_name("tight.json"))
    with_backup = load_scenario(DEFAULT_SCENARIO.with_name("tight_backup.json"))
    assert with_backup.backup.mode == "gatekeeper" and tight.backup.mode == "off"
    same = dataclasses.replace(with_backup, backup=tight.backup)
    for f in dataclasses.fields(tight):
        if f.name != "description":
            assert repr(getattr(same, f.name)) == repr(getattr(tight, f.name)), f.name
