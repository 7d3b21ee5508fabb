"""sims.suite.scenes: deterministic random scenes in the shipped format, labelled by encounter type."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.mobile.scenario import load_scenario
from sims.mobile.simulate import simulate
from sims.suite import scenes as S


def test_same_seed_same_scene_other_seed_other_scene():
    a, b, c = S.generate_scene(11), S.generate_scene(11), S.generate_scene(12)
    assert json.dumps(a.data, sort_keys=True) == json.dumps(b.data, sort_keys=True)
    assert a.encounters == b.encounters
    assert json.dumps(a.data, sort_keys=True) != json.dumps(c.data, sort_keys=True)


@pytest.mark.parametrize(("phi", "kind"), [
    (0.0, "overtaking"), (-15.0, "overtaking"), (15.1, "converging"), (-60.0, "converging"),
    (60.1, "crossing"), (-150.0, "crossing"), (150.1, "head-on"), (180.0, "head-on"), (-179.0, "head-on"),
    (350.0, "overtaking"), (190.0, "head-on"), (-300.0, "converging"),
])
def test_encounter_type_of_relative_heading(phi, kind):
    assert S.encounter_type(phi) == kind


def test_encounter_type_rejects_non_finite():
    with pytest.raises(InvalidParameterError, match="phi_deg"):
        S.encounter_type(math.nan)


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_bad_seed_is_a_typed_error(seed):
    with pytest.raises(InvalidParameterError, match="seed"):
        S.generate_scene(seed)


def test_scenes_are_in_range_aimed_at_the_nominal_robot_and_labelled():
    nominal = S.nominal_trajectory()
    kinds, motions, counts = set(), set(), set()
    for seed in range(60):
        scene = S.generate_scene(seed)
        sc = scene.scenario()
        counts.add(len(sc.obstacles))
        robot0 = S.rectangle_polygon(sc.robot.position, math.radians(sc.robot.heading_deg),
                                     sc.robot.length, sc.robot.width)
        for o, e in zip(sc.obstacles, scene.encounters, strict=True):
            kinds.add(e.kind)
            motions.add(e.motion)
            assert e.name == o.name and e.name.endswith(e.kind)
            assert e.kind == S.encounter_type(e.phi_deg)
            lo, hi = S.PHI_RANGES[e.kind]
            assert lo <= abs(e.phi_deg) <= hi
            assert 1.0 <= o.length <= 4.0 and 1.0 <= o.width <= 3.0
            assert 0.1 <= float(np.hypot(*o.velocity)) <= 1.0 and o.omega == e.omega
            assert 4.0 <= e.t_meet <= 24.0
            # at t_meet the obstacle centroid is within MAX_OFFSET of the nominal robot's centroid
            smp = o.motion.at(e.t_meet)
            k = int(round(e.t_meet / sc.dt))
            assert np.hypot(*(smp.position - nominal[k, :2])) <= S.MAX_OFFSET + 0.02  # one step of travel
            # and the obstacle's velocity makes the labelled angle with the robot's heading there
            rel = math.degrees(math.atan2(smp.velocity[1], smp.velocity[0]) - nominal[k, 2])
            assert S.encounter_type(rel) == e.kind
            start = S.rectangle_polygon(o.position, math.atan2(o.velocity[1], o.velocity[0]), o.length,
                                        o.width)
            assert robot0.distance(start) >= S.INITIAL_CLEARANCE
    assert kinds == set(S.KINDS) and motions == {"constant", "arc"} and counts == {1, 2, 3}


def test_scene_file_loads_through_the_scenario_schema(tmp_path):
    scene = S.generate_scene(3)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene.data))
    sc = load_scenario(path)
    assert [o.name for o in sc.obstacles] == [e.name for e in scene.encounters]
    shipped = load_scenario()  # a scene file runs with the shipped controller settings
    assert (sc.trigger, sc.backup, sc.cbf) == (shipped.trigger, shipped.backup, shipped.cbf)
    assert sc.dt == 0.01 and sc.duration == 30.0
    paper = scene.scenario({"trigger": {"mode": "centroid"}})  # a variant overrides, the data stay
    assert paper.trigger.mode == "centroid" and scene.data["trigger"]["mode"] == "latched"


def test_nominal_run_collides_with_a_generated_scene():
    sc = S.generate_scene(5).scenario()
    r = simulate(sc, use_cbf=False)
    assert sum(r.contact_episodes) > 0
    np.testing.assert_allclose(r.state, S.nominal_trajectory(), atol=1e-12)
