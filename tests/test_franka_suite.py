"""The Simulation 2 random suite (issue 15 item 4): scenes, the hold witness, the summary, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.config import build, merge, read_scenario
from sims.franka.motion import obstacle_state
from sims.franka.referee import BodyReferee
from sims.franka.scenario import DEFAULT_SCENARIO, Scenario
from sims.franka.suite import scenes
from sims.franka.suite.avoid import check_avoidable
from sims.franka.suite.scenes import generate_scene
from sims.franka.suite.summary import markdown, summarize_variant


def _scenario(overrides: dict) -> Scenario:
    return build(Scenario, merge(read_scenario(DEFAULT_SCENARIO), overrides), file="<test>")


def test_scenes_are_deterministic_and_cover_every_kind() -> None:
    assert generate_scene(17) == generate_scene(17)
    kinds = {generate_scene(s).kind for s in range(40)}
    assert kinds == set(scenes.KINDS)
    assert generate_scene(3).overrides != generate_scene(4).overrides


@pytest.mark.parametrize("seed", range(60))
def test_scene_ranges(seed: int) -> None:
    sc = generate_scene(seed)
    o = sc.overrides["obstacle"]
    edge = o["size"][0]
    assert o["size"] == [edge] * 3 and scenes.EDGE[0] <= edge <= scenes.EDGE[1]
    v0 = np.asarray(o.get("velocity", [0.0, 0.0, 0.0]))
    at = obstacle_state(np.asarray(o["position"]), v0, o.get("omega", 0.0), scenes.T_ENCOUNTER)
    # the drawn centre is where the cube is at the encounter time
    assert np.all(np.abs(at.position - scenes.CUBE_CENTRE) <= scenes.OFFSET + 1e-12)
    if sc.kind in ("static", "two"):
        assert not v0.any()
    else:
        speed = np.linalg.norm(at.velocity)
        assert scenes.SPEED[0] <= speed <= scenes.SPEED[1] and at.velocity[2] == 0.0
        radial = at.position[:2] - scenes.ARC_CENTRE_XY
        cos = at.velocity[:2] @ radial / (speed * np.linalg.norm(radial))
        assert cos >= math.cos(scenes.HEADING) - 1e-12  # outward across the path
        assert (o["omega"] != 0.0) == (sc.kind == "arc")
        if sc.kind == "arc":
            assert scenes.OMEGA[0] <= abs(o["omega"]) <= scenes.OMEGA[1]
    assert sc.n_obstacles == (2 if sc.kind == "two" else 1)
    if sc.kind == "two":
        o2 = sc.overrides["more_obstacles"][0]
        assert o2["name"] == "cube2" and scenes.CUBE2_EDGE[0] <= o2["size"][0] <= scenes.CUBE2_EDGE[1]
        assert np.all(np.abs(np.asarray(o2["position"]) - scenes.CUBE2_CENTRE) <= scenes.CUBE2_OFFSET)
    _scenario(sc.overrides)  # every scene is a valid scenario
    json.dumps(sc.describe())


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_bad_seed_is_a_typed_error(seed) -> None:
    with pytest.raises(InvalidParameterError, match="seed"):
        generate_scene(seed)


def test_hold_witness_of_a_static_cube_is_the_referee_distance_at_q0() -> None:
    sc = _scenario({})
    a = check_avoidable(sc)
    d = BodyReferee(sc.block.size, sc.obstacle.size).distances(sc.q0, sc.obstacle.position, np.eye(3))
    assert a.avoidable and a.clearance == pytest.approx(d.min(), abs=1e-12) and a.clearance > 0.02
    # a cube placed on the resting block: no witness
    tcp = (0.307, 0.0, 0.487)
    b = check_avoidable(_scenario({"obstacle": {"position": list(tcp)}}))
    assert not b.avoidable and b.clearance < 0 and b.closest_obstacle == "cube"


def test_hold_witness_sees_a_cube_that_runs_into_the_resting_arm() -> None:
    # clear at t = 0, then it moves onto the block at the resting TCP (0.307, 0, 0.487) m
    start = [0.307, 0.4, 0.487]
    sc = _scenario({"obstacle": {"position": start, "velocity": [0.0, -0.12, 0.0]}})
    referee = BodyReferee(sc.block.size, sc.obstacle.size)
    assert referee.distances(sc.q0, np.asarray(start), np.eye(3)).min() > 0
    a = check_avoidable(sc)
    assert not a.avoidable and a.closest_body in ("block", "panda_hand", "panda_leftfinger",
                                                  "panda_rightfinger")
    # away from the arm it is certified, and the coarse bound stays below the finely sampled minimum
    away = _scenario({"obstacle": {"position": [0.307, 0.4, 0.487], "velocity": [0.0, 0.12, 0.0]}})
    coarse, fine = check_avoidable(away, dt_check=0.2), check_avoidable(away, dt_check=0.002)
    assert coarse.avoidable and coarse.clearance <= fine.clearance + 1e-12


def test_bad_check_step_is_a_typed_error() -> None:
    with pytest.raises(InvalidParameterError, match="dt_check"):
        check_avoidable(_scenario({}), dt_check=0.0)


def _rec(seed: int, *, avoidable: bool = True, collided: bool = False, kind: str = "static",
         body_d: float = 0.01, error: bool = False) -> dict:
    if error:
        return {"seed": seed, "variant": "shipped", "error": "boom"}
    return {"seed": seed, "variant": "shipped", "kind": kind, "avoidable": avoidable, "use_cbf": True,
            "collided": collided, "collided_block": False, "min_distance": -0.01 if collided else body_d,
            "bodies_in_contact": ["block"] if collided else [],
            "body_min_distance": {"block": -0.01 if collided else body_d, "panda_hand": 0.05},
            "min_h_imposed": -0.2 if collided else 0.1, "negative_activations": int(collided),
            "cbf_imposed_steps": 100, "cbf_violations": 3, "relaxed_steps": 0,
            "final_tracking_error": 0.02, "tracking_rms": 0.1 + seed, "qp_failures": 4 * int(collided),
            "duration": 4.0, "step_p50_us": 2000.0 + seed}


def test_suite_keeps_the_control_step_of_the_summary() -> None:
    """The summary's per-step rates assume Simulation 2's dt; no scene or variant changes it."""
    from sims.franka.suite.summary import DT
    from sims.franka.suite.task import variants

    assert read_scenario(DEFAULT_SCENARIO)["dt"] == DT
    assert all("dt" not in generate_scene(s).overrides for s in range(20))
    assert all("dt" not in v.overrides for v in variants().values())


def test_summary_counts_only_certified_scenes() -> None:
    recs = [_rec(0), _rec(1, collided=True, kind="moving"), _rec(2, avoidable=False, collided=True),
            _rec(3, error=True), _rec(4, body_d=0.03)]
    s = summarize_variant(recs)
    assert (s["scenes"], s["errors"], s["avoidable"], s["not_certified"]) == (5, 1, 3, 1)
    assert (s["collision"]["k"], s["collision"]["n"]) == (1, 3)
    assert s["collision_block"]["k"] == 1  # the body referee's block, not the first obstacle's flag
    assert (s["collision_not_certified"]["k"], s["collision_not_certified"]["n"]) == (1, 1)
    assert s["by_kind"]["moving"]["k"] == 1 and s["by_kind"]["static"]["n"] == 2
    assert s["bodies"]["block"]["runs_in_contact"] == 1 and s["bodies"]["block"]["min"] == -0.01
    assert s["h"]["negative_activation_runs"] == 1 and s["h"]["negative_imposed_runs"] == 1
    assert s["cbf_condition"]["violations"] == 9
    # issue 11's report.json keys
    assert s["collision_rate"] == pytest.approx(1 / 3) and s["unavoidable"] == 1
    assert s["tracking_rms"] == pytest.approx(1.1) and s["step_us_median"] == pytest.approx(2001.0)
    assert s["qp_fallback_rate"] == pytest.approx(4 / (3 * 4000))
    assert s["min_distance_p5"] == pytest.approx(np.percentile([0.01, -0.01, 0.03], 5))
    md = markdown({"shipped": s})
    assert "1/3 = 33.3 %" in md and "| block | 1: -1.00" in md


def test_cli_runs_a_seed_in_process_and_resumes(tmp_path) -> None:
    from sims.franka.suite.__main__ import main, parse_seeds

    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    out = tmp_path / "s"
    base = ["--out", str(out), "--seeds", "5", "--workers", "0", "--duration", "0.3"]
    assert main([*base, "--variants", "nocbf"]) == 0
    recs = [json.loads(x) for x in (out / "records.jsonl").read_text().splitlines()]
    assert len(recs) == 1 and recs[0]["seed"] == 5 and "error" not in recs[0]
    assert recs[0]["kind"] == generate_scene(5).kind and recs[0]["use_cbf"] is False
    assert recs[0]["duration"] == 0.3
    assert (out / "scenes" / "seed_00005.json").exists() and (out / "summary.md").exists()
    # a resume with another variant keeps the first run's record and reports both variants
    assert main([*base, "--variants", "nocbf", "distance_hocbf", "--resume"]) == 0
    again = [json.loads(x) for x in (out / "records.jsonl").read_text().splitlines()]
    assert again[0] == recs[0] and [r["variant"] for r in again] == ["nocbf", "distance_hocbf"]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["variants"]) == ["nocbf", "distance_hocbf"]
    assert json.loads((out / "meta.json").read_text())["variants"] == ["nocbf", "distance_hocbf"]
    assert main(["--out", str(out), "--report-only"]) == 0  # reads meta.json: same variants, same order
    assert list(json.loads((out / "summary.json").read_text())["variants"]) == ["nocbf", "distance_hocbf"]


def test_eval_report_takes_the_franka_suite(tmp_path) -> None:
    from sims.eval.report import build_report, franka_suite, markdown
    from sims.franka.suite.summary import write_summary

    recs = [_rec(0), _rec(1, collided=True), _rec(2, avoidable=False)]
    meta = {"seeds": "0-2", "variants": ["shipped"], "subset": {}, "workers": 0, "wall_time_s": 1.0}
    written = write_summary(recs, ["shipped"], tmp_path, meta=meta)
    assert [w.name for w in written] == ["summary.json", "summary.md", "min_distance.png"]
    assert (tmp_path / "min_distance.png").stat().st_size > 1000
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    fr = franka_suite(tmp_path)
    assert fr["status"] == "run" and fr["seeds"] == 3
    s = fr["methods"]["shipped"]
    for key in ("collision_rate", "unavoidable", "min_distance_p5", "tracking_rms", "qp_fallback_rate",
                "step_us_median"):  # the schema of issue 11
        assert key in s
    run = {"code_hash": "x", "computed": 0, "cached": 0, "wall_time_s": 0.0, "workers": 0}
    rep = build_report([], [], ["0"], [0], run, fr)
    assert rep["suites"]["franka"] is fr
    md = markdown(rep)
    assert "## Simulation 2 (Franka" in md and "| shipped | 1/2 = 50.0 %" in md
    with pytest.raises(InvalidParameterError, match="not a finished Franka suite"):
        franka_suite(tmp_path / "missing")
    # a noisy variant NAME@LEVEL lands under methods[NAME]["noise"][LEVEL]
    noisy = [{**r, "variant": "shipped@0.2", "noise": "0.2", "collided": True} for r in recs]
    write_summary(recs + noisy, ["shipped", "shipped@0.2"], tmp_path, meta=meta)
    fr = franka_suite(tmp_path)
    assert list(fr["methods"]) == ["shipped"] and list(fr["methods"]["shipped"]["noise"]) == ["0", "0.2"]
    assert fr["methods"]["shipped"]["noise"]["0.2"]["collision_rate"] == 1.0
    assert fr["methods"]["shipped"]["noise"]["0"]["collision_rate"] == 0.5
    md = markdown(build_report([], [], ["0"], [0], run, fr))
    assert "| shipped | 1/2 = 50.0 % [" in md and "| 0 | 0.2 |" in md and "| 2/2 = 100.0 % [" in md
    write_summary(noisy, ["shipped@0.2"], tmp_path, meta=meta)
    with pytest.raises(InvalidParameterError, match="without its noise-free shipped"):
        franka_suite(tmp_path)


def test_summary_compares_variants_on_their_common_seeds(tmp_path) -> None:
    from sims.franka.suite.summary import common_seeds, write_summary

    a = [_rec(s, collided=s == 3) for s in range(4)]
    b = [{**_rec(s, collided=True), "variant": "paper"} for s in (0, 1)]
    assert common_seeds(a + b, ["shipped", "paper"]) == {0, 1}
    write_summary(a + b, ["shipped", "paper"], tmp_path)
    js = json.loads((tmp_path / "summary.json").read_text())
    assert js["variants"]["shipped"]["collision"]["k"] == 1  # seed 3, outside the common seeds
    assert js["common_seeds"]["seeds"] == [0, 1]
    assert js["common_seeds"]["variants"]["shipped"]["collision"]["k"] == 0
    assert "| paper | 2/2 = 100.0 %" in (tmp_path / "summary.md").read_text()
