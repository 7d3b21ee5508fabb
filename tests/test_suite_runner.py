"""sims.suite.record / runner / summary / CLI: records, CBF condition, causes, Wilson intervals, Dask."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.mobile.scenario import DEFAULT_SCENARIO
from sims.suite import record as R
from sims.suite.runner import Variant, run_seed, run_suite, shipped_variants
from sims.suite.summary import markdown, summarize, wilson

SHORT = {"duration": 12.0}  # shorter runs for the tests (the avoidability check keeps the scene's 30 s)


def _variants() -> list[Variant]:
    v = shipped_variants()
    return [Variant(n, {**v[n].overrides, **SHORT}, v[n].use_cbf) for n in ("paper", "latched", "nocbf")]


def test_shipped_variants_follow_the_files():
    v = shipped_variants()
    assert v["paper"].overrides == {"trigger": {"mode": "centroid"}, "backup": {"mode": "off"}}
    assert v["latched"].overrides["trigger"]["mode"] == "latched" and not v["nocbf"].use_cbf
    assert v["latched"].overrides["backup"] == {"mode": "off"} and v["paper"].use_cbf
    for name in ("paper_gk", "latched_gk"):
        assert v[name].overrides["backup"]["mode"] == "gatekeeper"
    shipped = json.loads(DEFAULT_SCENARIO.read_text())  # latched_gk is what scenario.json adds to paper.json
    assert {k: shipped[k] for k in ("trigger", "backup")} == v["latched_gk"].overrides


def test_wilson_interval_known_values():
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] == pytest.approx(0.27753, abs=1e-5)
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.23659, abs=1e-5) and hi == pytest.approx(0.76341, abs=1e-5)
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(InvalidParameterError):
        wilson(3, 2)


def _fake(h, active, status, lf, lg, u, contact=None, use_cbf=True):
    h = np.asarray(h, dtype=float)[:, None]
    n = h.shape[0]
    c = np.zeros((n + 1, 1), bool) if contact is None else np.asarray(contact, bool)[:, None]
    return SimpleNamespace(h=h, active=np.asarray(active, bool)[:, None], status=list(status),
                           lf=np.asarray(lf, float)[:, None], lg=np.asarray(lg, float)[:, None, :],
                           u=np.asarray(u, float), use_cbf=use_cbf, contact=c, t=np.arange(n + 1) * 0.1)


@pytest.mark.parametrize(("h", "active", "status", "cause"), [
    ([0.5, 0.2, -0.1, -0.3], [1, 1, 1, 1], ["optimal"] * 4, "lost_while_qp_satisfied"),
    ([0.5, 0.2, -0.1, -0.3], [1, 1, 1, 1], ["optimal", "relaxed", "optimal", "optimal"],
     "lost_while_qp_failing"),
    ([0.5, 0.2, -0.1, -0.3], [1, 0, 0, 0], ["optimal"] * 4, "released_by_trigger"),
    ([0.5, 0.2, -0.1, -0.3], [0, 0, 1, 1], ["optimal"] * 4, "armed_below_zero"),
    ([0.5, 0.2, -0.1, -0.3], [0, 0, 0, 0], ["optimal"] * 4, "never_imposed"),
    ([-0.5, -0.2, -0.1, -0.3], [1, 1, 1, 1], ["optimal"] * 4, "h_never_nonnegative"),
    ([0.5, 0.2, 0.1, 0.3], [1, 1, 1, 1], ["optimal"] * 4, "contact_with_h_nonnegative"),
])
def test_contact_cause(h, active, status, cause):
    r = _fake(h, active, status, [0] * 4, [[0, 0]] * 4, [[0, 0]] * 4, contact=[0, 0, 0, 0, 1])
    assert R.contact_cause(r, 0) == cause


def test_no_contact_no_cause_and_nominal_runs_are_labelled():
    r = _fake([0.5] * 4, [1] * 4, ["optimal"] * 4, [0] * 4, [[0, 0]] * 4, [[0, 0]] * 4)
    assert R.contact_cause(r, 0) is None
    r = _fake([0.5] * 4, [1] * 4, ["nominal"] * 4, [0] * 4, [[0, 0]] * 4, [[0, 0]] * 4,
              contact=[0, 0, 1, 1, 0], use_cbf=False)
    assert R.contact_cause(r, 0) == "nominal_controller"


@pytest.fixture(scope="module")
def records():
    return run_suite([0, 1, 2], _variants(), workers=0, subset={"nocbf": 2})


def test_records_of_a_small_suite(records):
    assert [(r["seed"], r["variant"]) for r in records] == [
        (0, "paper"), (0, "latched"), (0, "nocbf"), (1, "paper"), (1, "latched"), (1, "nocbf"),
        (2, "paper"), (2, "latched")]
    for r in records:
        assert r["error"] is None
        assert r["n_obstacles"] == len(r["obstacles"]) and 1 <= r["n_obstacles"] <= 3
        assert r["collided"] == any(o["collided"] for o in r["obstacles"])
        assert (r["first_contact_time"] is None) == (not r["collided"]) == (r["cause"] is None)
        assert isinstance(r["avoidable"], bool) and r["tried"] > 0
        cc = r["cbf_condition"]
        assert cc["violations"] == cc["violations_qp_satisfied"] + cc["violations_qp_failing"]
        assert 0 <= r["time_stopped_s"] <= 12.0 and r["tracking_rms"] >= 0
        assert sum(r["statuses"].values()) == 1200
    nocbf = [r for r in records if r["variant"] == "nocbf"]
    assert all(r["collided"] and r["cause"] == "nominal_controller" for r in nocbf)
    assert all(r["cbf_condition"]["imposed_steps"] == 0 for r in nocbf)
    json.dumps(records, allow_nan=False)  # plain JSON


def test_records_are_deterministic(records):
    again = run_seed(1, _variants()[:1])[0]
    first = next(r for r in records if r["seed"] == 1 and r["variant"] == "paper")
    assert {k: v for k, v in again.items() if k != "wall_time_s"} == \
        {k: v for k, v in first.items() if k != "wall_time_s"}


def test_summary_counts_and_markdown(records):
    s = summarize(records, ["paper", "latched", "nocbf"])
    for name, v in s.items():
        n = sum(1 for r in records if r["variant"] == name)
        assert v["scenes"] == n and v["errors"] == 0 and v["avoidable"] + v["unavoidable"] == n
        c = v["collision"]
        assert c["k"] == sum(r["collided"] for r in records if r["variant"] == name and r["avoidable"])
        assert c["ci95"][0] <= (c["rate"] or 0) <= c["ci95"][1]
        assert sum(x["n"] for x in v["by_obstacles"].values()) == v["avoidable"]
        assert sum(x["n"] for x in v["by_kind"].values()) == v["per_obstacle"]["n"]
        assert sum(v["causes"].values()) == c["k"]
    assert s["nocbf"]["collision"]["rate"] == 1.0
    md = markdown(s)
    assert "| | paper | latched | nocbf |" in md and "collision, avoidable scenes" in md
    assert "obstacle type head-on" in md and "realized-condition violations" in md


def test_a_failing_scene_is_recorded_not_raised():
    bad = Variant("bad", {"qp": {"gamma": -1.0}})
    rec = run_seed(0, [bad, _variants()[0]])
    assert "qp.gamma" in rec[0]["error"] and rec[1]["error"] is None


def test_cli_writes_records_and_summary(tmp_path):
    from sims.suite.__main__ import main

    assert main(["--seeds", "1", "--first-seed", "4", "--variants", "paper", "--workers", "0",
                 "--out", str(tmp_path), "--write-scenes"]) == 0
    lines = (tmp_path / "records.jsonl").read_text().splitlines()
    assert [json.loads(x)["seed"] for x in lines] == [4]
    summ = json.loads((tmp_path / "summary.json").read_text())
    assert summ["variants"]["paper"]["scenes"] == 1
    assert "wall time" in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "scenes" / "seed_00004.json").exists()
    # --resume runs only what is missing; --summary-only runs nothing
    assert main(["--seeds", "2", "--first-seed", "4", "--variants", "paper", "--workers", "0",
                 "--out", str(tmp_path), "--resume"]) == 0
    lines = (tmp_path / "records.jsonl").read_text().splitlines()
    assert [json.loads(x)["seed"] for x in lines] == [4, 5]
    assert main(["--seeds", "1", "--first-seed", "5", "--variants", "paper", "--out", str(tmp_path),
                 "--summary-only"]) == 0
    assert len((tmp_path / "records.jsonl").read_text().splitlines()) == 2
    assert json.loads((tmp_path / "summary.json").read_text())["variants"]["paper"]["scenes"] == 1


def test_cli_rejects_unknown_variants(tmp_path):
    from sims.suite.__main__ import main

    with pytest.raises(SystemExit) as e:
        main(["--variants", "nope", "--out", str(tmp_path)])
    assert e.value.code == 2


@pytest.mark.slow
def test_dask_path_matches_in_process():
    v = _variants()[:1]
    local = run_suite([3, 4], v, workers=0)
    dask = run_suite([3, 4], v, workers=1)
    drop = ("wall_time_s",)
    assert [{k: x for k, x in r.items() if k not in drop} for r in dask] == \
        [{k: x for k, x in r.items() if k not in drop} for r in local]
