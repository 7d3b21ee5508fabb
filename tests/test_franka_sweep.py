"""The Simulation 2 parameter sweep (issue 9 item 5): grids, one tiny sweep end to end, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from runtime.errors import InvalidParameterError
from sims.franka.scenario import DEFAULT_SCENARIO
from sims.franka.sweep import GridPoint, grid, main, run_point, run_sweep
from sims.franka.sweep_report import COLUMNS, best, shallowest, summary

RECORD_KEYS = {
    "padding", "trigger", "kappa", "gamma", "tau", "name", "delta", "h_margin", "hull_tol", "duration",
    "collided", "collided_block", "bodies_in_contact", "closest_body", "min_distance", "min_distance_block",
    "body_min_distance", "min_h_imposed", "negative_activations", "negative_h_active_steps",
    "cbf_imposed_steps", "cbf_violations", "cbf_min_realized", "relaxed_steps", "qp_failures",
    "final_tracking_error", "tracking_rms", "step_p50_us", "wall_time_s",
    "use_cbf", "saturated_steps", "step_p99_us", "guard",  # the shared run record (metrics.run_record)
}


def test_grids_cover_the_issue_and_the_split_policy() -> None:
    full = grid("full")
    assert len(full) == 180 and len({p.name for p in full}) == 180
    assert {p.kappa for p in full} == {50.0, 100.0, 300.0, 1000.0, 3000.0}
    assert {p.gamma for p in full} == {0.5, 1.0, 5.0} and {p.tau for p in full} == {5.0, 10.0, 20.0}
    split = grid("split")
    whole = [p for p in split if (p.padding, p.trigger) == ("weighted", "latched")]
    assert len(whole) == 45 and len(split) == 45 + 3 * 4
    for p in split:
        assert p in full
        if (p.padding, p.trigger) != ("weighted", "latched"):
            assert p.kappa in (100.0, 1000.0) and p.gamma in (1.0, 5.0) and p.tau == 10.0
    o = full[0].overrides()
    assert o["cbf"]["delta"] is None and set(o) == {"cbf", "trigger", "qp"}  # no margin, nothing else set


def test_tiny_sweep_writes_its_outputs(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    rc = main(["--out", str(out), "--workers", "0", "--duration", "0.2", "--padding", "uniform", "weighted",
               "--trigger", "latched", "--kappa", "100", "--gamma", "5", "--tau", "10"])
    assert rc == 0
    recs = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    recs.sort(key=lambda r: r["padding"])
    assert [r["padding"] for r in recs] == ["uniform", "weighted"]
    shipped = json.loads(DEFAULT_SCENARIO.read_text())["cbf"]
    for r in recs:
        assert "error" not in r, r.get("error")
        assert set(r) == RECORD_KEYS
        assert r["duration"] == 0.2 and r["h_margin"] == shipped["h_margin"]
        assert r["hull_tol"] == shipped["hull_tol"]
        assert r["guard"] == {"off": 200}  # no backup in the sweep: 0.2 s at 1 kHz
        assert set(r["body_min_distance"]) >= {"block", "panda_hand"}
        assert r["min_distance"] == min(r["body_min_distance"].values())
        assert r["collided"] == (r["min_distance"] <= 0.0)
        assert r["cbf_imposed_steps"] >= r["cbf_violations"] >= 0
    assert recs[0]["delta"] == pytest.approx(math.log(6) / 100) and recs[1]["delta"] == 0.0
    md = (out / "summary.md").read_text()
    table = [line for line in md.splitlines() if line.startswith("| ")]
    assert table[0] == "| " + " | ".join(COLUMNS) + " |" and len(table) == 1 + len(recs)
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "sweep_meta.json").read_text())["workers"] == 0
    (out / "summary.md").unlink()
    assert main(["--out", str(out), "--report-only"]) == 0 and (out / "summary.md").read_text() == md


def test_resume_runs_only_the_missing_points(tmp_path: Path) -> None:
    """--resume keeps DIR's successful records, runs the rest (a failed one again), adds the wall times."""
    out = tmp_path / "sweep"
    args = ["--out", str(out), "--workers", "0", "--duration", "0.05", "--trigger", "latched",
            "--kappa", "100", "--gamma", "5", "--tau", "10"]
    assert main([*args, "--padding", "uniform"]) == 0
    kept = json.loads((out / "records.jsonl").read_text())
    failed = {"name": "weighted-latched-k100-g5-t10", "error": "boom"}
    (out / "records.jsonl").write_text(json.dumps(kept) + "\n" + json.dumps(failed) + "\n")
    (out / "sweep_meta.json").write_text(json.dumps({"grid": "full", "wall_time_s": 100.0, "workers": 2}))
    assert main([*args, "--resume", "--padding", "uniform", "weighted"]) == 0
    recs = {r["name"]: r for r in map(json.loads, (out / "records.jsonl").read_text().splitlines())}
    assert recs["uniform-latched-k100-g5-t10"] == kept  # not run again
    rerun = recs["weighted-latched-k100-g5-t10"]
    assert "error" not in rerun and rerun["duration"] == 0.05
    assert json.loads((out / "sweep_meta.json").read_text())["wall_time_s"] > 100.0
    assert main([*args, "--resume", "--padding", "weighted"]) == 0  # restricted: nothing to run
    names = [json.loads(line)["name"] for line in (out / "records.jsonl").read_text().splitlines()]
    assert names == ["weighted-latched-k100-g5-t10", "uniform-latched-k100-g5-t10"]  # the other one kept


def test_a_failing_run_is_recorded_not_raised(tmp_path: Path) -> None:
    rec = run_point(GridPoint("weighted", "latched", 100.0, 5.0, 10.0), str(tmp_path / "missing.json"))
    assert "error" in rec and rec["name"] == "weighted-latched-k100-g5-t10"


def _rec(name: str, collided: bool, min_h: float | None, violations: int, dist: float) -> dict[str, object]:
    return {"name": name, "collided": collided, "min_h_imposed": min_h, "cbf_violations": violations,
            "relaxed_steps": 0, "min_distance": dist}


def test_best_prefers_clear_then_nonnegative_h_then_fewest_violations() -> None:
    recs = [_rec("hit", True, 0.5, 0, 0.1), _rec("neg", False, -0.1, 0, 0.05),
            _rec("pos_many", False, 0.0, 9, 0.02), _rec("pos_few", False, 0.1, 2, 0.01)]
    assert best(recs)["name"] == "pos_few"  # type: ignore[index]
    assert best(recs[:2])["name"] == "neg"  # type: ignore[index]  # no clear run with h >= 0
    assert best(recs[:1]) is None
    assert best([{"name": "x", "error": "boom"}]) is None
    assert shallowest(recs)["name"] == "hit"  # type: ignore[index]


def test_summary_says_when_no_setting_keeps_every_body_clear() -> None:
    base = {"padding": "weighted", "trigger": "latched", "kappa": 100.0, "gamma": 5.0, "tau": 10.0,
            "delta": 0.0, "h_margin": 0.05, "hull_tol": 0.005, "duration": 4.0, "closest_body": "block",
            "min_distance_block": -0.02, "negative_activations": 0, "cbf_imposed_steps": 10,
            "cbf_min_realized": -1.0, "final_tracking_error": 0.0, "step_p50_us": 1000.0}
    recs = [{**base, **_rec("a", True, -0.1, 3, -0.02)}, {**base, **_rec("b", True, -0.2, 1, -0.01)}]
    md = summary(recs, grid="split", wall_time_s=1.0, workers=0)
    assert "No paper-parameter setting keeps every body clear" in md and "Shallowest contact: b" in md
    assert "Every body clear in 0 of 2 runs" in md
    md = summary([{**recs[0], "collided": False}, recs[1]], grid="split", wall_time_s=1.0, workers=0)
    assert "Best honest setting: a" in md and "Every body clear in 1 of 2 runs" in md


@pytest.mark.parametrize("kwargs", [{"padding": "paper"}, {"trigger": "always"}, {"kappa": 0.0},
                                    {"gamma": float("nan")}, {"tau": True}])
def test_bad_grid_points_raise_typed_errors(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {"padding": "weighted", "trigger": "latched", "kappa": 100.0, "gamma": 5.0,
                               "tau": 10.0, **kwargs}
    with pytest.raises(InvalidParameterError, match=next(iter(kwargs))):
        GridPoint(**args)  # type: ignore[arg-type]


def test_bad_sweep_arguments_raise_typed_errors() -> None:
    with pytest.raises(InvalidParameterError, match="grid"):
        grid("everything")
    with pytest.raises(InvalidParameterError, match="workers"):
        run_sweep(grid("split")[:1], workers=-1)
    with pytest.raises(InvalidParameterError, match="points"):
        run_sweep([], workers=0)
