"""Simulation 1 (section VI-A) with the paper's method (paper.json) and the shipped settings (scenario.json):
pymunk referee, safety evidence with and without the CBF, regression of metrics.json, the CLI outputs; plus
the referee, metrics and progress helpers."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from runtime.geometry.polygon2d import rectangle
from sims.config import read_scenario
from sims.mobile.__main__ import main
from sims.mobile.bench import bench_controller
from sims.mobile.bench import main as bench_main
from sims.mobile.metrics import compute_metrics
from sims.mobile.progress import ProgressBar
from sims.mobile.scenario import DEFAULT_SCENARIO, PAPER_SCENARIO, load_scenario
from sims.mobile.simulate import simulate
from sims.mobile.world import World
from sims.run_metrics import H_TOL, activations

# Regression values of the paper's method on its scene (sims/mobile/paper.json), with tolerances that allow
# for floating-point and OSQP differences across platforms, not for behaviour changes.
EXPECTED_CBF = {"min_distance": {"blue": 0.4676, "green": 0.1228}, "min_h": {"blue": 0.1867, "green": 0.0724},
                "tracking_rms": 1.8846}
DIST_TOL, H_REG_TOL, RMS_TOL = 5e-3, 2e-3, 1e-2


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(PAPER_SCENARIO)


@pytest.fixture(scope="module")
def with_cbf(scenario):
    return simulate(scenario, use_cbf=True)


@pytest.fixture(scope="module")
def without_cbf(scenario):
    return simulate(scenario, use_cbf=False)


def test_cbf_run_has_no_contact(with_cbf) -> None:
    assert with_cbf.contact_episodes == [0, 0]
    assert not with_cbf.contact.any()


def test_cbf_run_keeps_distance_positive(with_cbf) -> None:
    assert np.all(with_cbf.d_min > 0.05)  # every sample, both obstacles [m]


def test_cbf_run_keeps_h_nonnegative_where_active(with_cbf) -> None:
    assert with_cbf.active[:, 0].any() and with_cbf.active[:, 1].any()
    for j in range(2):
        act = with_cbf.active[:, j]
        # No activation of the shipped scenario begins with h < 0 (metrics.json: negative_activations).
        assert not activations(with_cbf.t[:-1], with_cbf.h[:, j], act)
        assert with_cbf.h[act, j].min() >= -H_TOL
    assert with_cbf.violation.max() <= 1e-5  # eq. 41 held at every step, no relaxation
    assert set(with_cbf.status) <= {"optimal", "reference_feasible"}


def test_cbf_changes_the_input_only_where_constrained(scenario, with_cbf) -> None:
    free = ~with_cbf.active.any(axis=1)
    u_min, u_max = scenario.qp.u_min, scenario.qp.u_max
    clipped = np.clip(with_cbf.u_ref[free], u_min, u_max)  # the box-only QP, W diagonal
    np.testing.assert_allclose(with_cbf.u[free], clipped, atol=1e-5)
    all_clipped = np.clip(with_cbf.u_ref, u_min, u_max)
    moved = np.linalg.norm(with_cbf.u - all_clipped, axis=1) > 1e-3
    assert moved.sum() > 100 and np.all(with_cbf.active[moved].any(axis=1))


def test_nominal_controller_collides_with_both(without_cbf) -> None:
    assert without_cbf.contact_episodes[0] >= 1 and without_cbf.contact_episodes[1] >= 1
    assert np.all(without_cbf.d_min.min(axis=0) == 0.0)
    # pymunk and the exact distance agree on when the bodies touch (up to one step at the edges).
    touching = without_cbf.d_min == 0.0
    assert np.count_nonzero(touching != without_cbf.contact) <= 4


def test_metrics_regression(scenario, with_cbf, without_cbf) -> None:
    m = compute_metrics(scenario, with_cbf)
    assert (m["collided"], m["collisions"], m["qp_failures"], m["steps"]) == (False, 0, 0, 3000)
    for name in ("blue", "green"):
        assert m["min_distance"][name] == pytest.approx(EXPECTED_CBF["min_distance"][name], abs=DIST_TOL)
        assert m["min_h"][name] == pytest.approx(EXPECTED_CBF["min_h"][name], abs=H_REG_TOL)
    assert m["tracking_rms"] == pytest.approx(EXPECTED_CBF["tracking_rms"], abs=RMS_TOL)
    assert m["final_cross_track_error"] == pytest.approx(0.0, abs=0.05)  # back on the line by t = 30 s
    for key in ("barrier", "qp", "total"):
        assert set(m["timing_us"][key]) >= {"p50", "p90", "p99", "max"}
    n = compute_metrics(scenario, without_cbf)
    assert (n["collided"], n["collisions"]) == (True, 2)
    assert n["min_distance"] == {"blue": 0.0, "green": 0.0}
    assert n["tracking_rms"] < 0.05  # the nominal tracker alone follows the line


def _cbf_condition_by_hand(sc, r) -> list[tuple[float, float, float]]:
    """(realized, predicted, h_k) per imposed (step, obstacle), by a plain loop (issue 9 item 4)."""
    rows = []
    for k in range(len(r.status) - 1):
        for j in range(r.h.shape[1]):
            h0, h1 = r.h[k, j], r.h[k + 1, j]
            if r.active[k, j] and math.isfinite(h0) and math.isfinite(h1):
                realized = (h1 - h0) / sc.dt + sc.qp.gamma * h0
                rows.append((realized, r.lf[k, j] + float(r.lg[k, j] @ r.u[k]) + sc.qp.gamma * h0, h0))
    return rows


def test_metrics_report_the_realized_cbf_condition(scenario, with_cbf, without_cbf) -> None:
    c = compute_metrics(scenario, with_cbf)["cbf_condition"]
    rows = _cbf_condition_by_hand(scenario, with_cbf)
    assert c["imposed_steps"] == len(rows) > 1000
    violations = sum(re < -1e-3 * (1 + abs(h)) for re, _, h in rows)
    assert c["violations"] == c["violations_qp_satisfied"] == violations
    assert c["model_shortfalls"] == sum(re < pr - 0.05 for re, pr, _ in rows)
    assert c["min_realized"] == pytest.approx(min(re for re, _, _ in rows), rel=1e-12)
    assert c["min_predicted"] == pytest.approx(min(pr for _, pr, _ in rows), rel=1e-9, abs=1e-12)
    assert c["min_predicted"] >= -1e-5  # the QP held eq. 41 at every imposed step (max_cbf_violation)
    # Measured: the realized condition dips below −1e-3 (1 + |h|) at 25 of 2933 imposed steps, min −0.64 /s.
    assert -1.0 < c["min_realized"] < 0.0
    json.dumps(c, allow_nan=False)
    n = compute_metrics(scenario, without_cbf)["cbf_condition"]
    assert n["imposed_steps"] == 0 and n["min_realized"] is None


def test_cli_writes_outputs(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["--out", str(out), "--duration", "0.6", "--gif"]) == 0
    for f in ("metrics.json", "fig3_scene.png", "fig4_barrier.png", "scene.gif"):
        assert (out / f).stat().st_size > 0, f
    m = json.loads((out / "metrics.json").read_text())
    assert m["steps"] == 60 and m["use_cbf"] is True
    for key in ("collided", "collisions", "min_h", "min_distance", "tracking_rms", "qp_failures",
                "timing_us", "cbf_condition"):
        assert key in m
    assert "\r" not in capsys.readouterr().out  # no progress bar when stdout is not a terminal
    assert main(["--no-cbf", "--out", str(tmp_path / "nocbf"), "--duration", "0.3"]) == 0
    assert json.loads((tmp_path / "nocbf" / "metrics.json").read_text())["use_cbf"] is False


def test_referee_counts_touching_as_contact() -> None:
    box = rectangle(3.0, 2.0)
    w = World(box, [box, box])
    far = (np.array([0.0, 10.0]), 0.0)
    assert w.reset((np.zeros(2), 0.0), [(np.array([4.0, 0.0]), 0.0), far]) == [False, False]
    for k in range(1, 101):  # robot slides right by 1 m: touches obstacle 0 at x = 1
        touching = w.step(0.01, (np.array([0.01 * k, 0.0]), 0.0), [(np.array([4.0, 0.0]), 0.0), far])
    assert touching == [True, False]
    assert w.contact_episodes == [1, 0] and w.first_contact_time[0] == pytest.approx(1.0, abs=0.011)
    assert w.robot.position.x == pytest.approx(1.0)  # pymunk moved the body exactly to the sampled pose


def test_referee_ignores_obstacle_pairs() -> None:
    box = rectangle(3.0, 2.0)
    w = World(box, [box, box])
    same = (np.array([5.0, 0.0]), 0.3)
    assert w.reset((np.zeros(2), math.pi / 2), [same, same]) == [False, False]  # obstacles overlap
    assert w.contact_episodes == [0, 0] and not w.collided


def test_activation_report() -> None:
    t = np.arange(10) * 0.1
    act = np.array([0, 1, 1, 1, 0, 1, 1, 0, 1, 1], bool)
    h = np.array([0, -0.2, -0.1, 0.05, 0, 0.3, 0.2, 0, -0.4, -0.3])
    rep = activations(t, h, act)
    assert [r["t_start"] for r in rep] == [pytest.approx(0.1), pytest.approx(0.8)]
    assert rep[0]["recovered_after_s"] == pytest.approx(0.2) and rep[0]["min_h"] == -0.2
    assert rep[1]["recovered_after_s"] is None


def test_progress_bar_only_on_a_terminal() -> None:
    quiet = io.StringIO()
    ProgressBar("x", stream=quiet)(5, 10)
    assert quiet.getvalue() == ""

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    bar = ProgressBar("sim", stream=tty)
    bar(10, 10)
    assert "100.0%" in tty.getvalue() and tty.getvalue().endswith("\n")


def test_scenario_validation(tmp_path) -> None:
    raw = json.loads(PAPER_SCENARIO.read_text())
    raw["qp"]["u_min"] = [1.0, -2.0]
    raw["qp"]["u_max"] = [0.0, 2.0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="u_min"):
        load_scenario(bad)
    raw["qp"]["u_min"], raw["qp"]["u_max"], raw["dt"] = [-1.0, -2.0], [1.0, 2.0], 0.0
    bad.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="dt"):
        load_scenario(bad)


def test_bench_controller_reports_timing_and_outcome(capsys) -> None:
    r = bench_controller(duration=0.5)
    assert r["steps"] == 50 and r["duration_s"] == 0.5 and r["wall_time_s"] > 0
    for key in ("barrier", "qp", "total"):
        assert set(r["timing_us"][key]) >= {"p50", "p90", "p99", "max", "mean"}
    assert r["collided"] is False and r["qp_failures"] == 0 and sum(r["statuses"].values()) == 50
    assert bench_main(["--duration", "0.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["steps"] == 20


HEADON = DEFAULT_SCENARIO.parent / "headon.json"
HEADON_LATCHED = DEFAULT_SCENARIO.parent / "headon_latched.json"


def test_headon_stress_case_with_the_paper_trigger_collides() -> None:
    """The documented limitation of eq. 36: the constraint switches off while the bodies pass side by side."""
    sc = load_scenario(HEADON)
    m = compute_metrics(sc, simulate(sc, use_cbf=True), scenario_path=str(HEADON))
    assert sc.trigger.mode == "centroid"
    assert m["collided"]
    first = m["obstacles"]["oncoming"]["negative_activations"][0]
    assert first["h_start"] < -0.05 and first["recovered_after_s"] is not None  # h recovers before the pass


def test_headon_stress_case_with_the_latched_trigger_is_safe() -> None:
    sc = load_scenario(HEADON_LATCHED)
    r = simulate(sc, use_cbf=True)
    m = compute_metrics(sc, r, scenario_path=str(HEADON_LATCHED))
    assert sc.trigger.mode == "latched"
    assert not m["collided"] and m["collisions"] == 0
    assert m["min_distance"]["oncoming"] > 0.1
    (act,) = m["obstacles"]["oncoming"]["negative_activations"]  # the head-on start, as without the latch
    assert act["t_start"] == 0.0 and act["recovered_after_s"] == pytest.approx(9.5, abs=0.2)
    j_active = r.active[:, 0]
    recovered = r.t[: len(j_active)] >= act["t_start"] + act["recovered_after_s"]
    assert np.all(r.h[j_active & recovered, 0] >= -H_TOL)  # h ≥ 0 wherever imposed after the recovery


def test_shipped_settings_on_the_paper_scene() -> None:
    """scenario.json = paper.json + the latch + the certified backup: no contact, the backup never needed."""
    sc = load_scenario()
    assert (sc.trigger.mode, sc.backup.mode) == ("latched", "gatekeeper")
    shipped, paper = read_scenario(DEFAULT_SCENARIO), read_scenario(PAPER_SCENARIO)
    for key in ("robot", "task", "obstacles", "cbf", "qp", "dt", "duration"):  # same scene and CBF-QP
        assert shipped[key] == paper[key], key
    r = simulate(sc, use_cbf=True)
    m = compute_metrics(sc, r, scenario_path=str(DEFAULT_SCENARIO))
    assert not m["collided"] and m["guard"] == {"qp": 3000}
    assert m["min_distance"]["blue"] == pytest.approx(0.4676, abs=DIST_TOL)
    assert m["min_distance"]["green"] == pytest.approx(0.1737, abs=DIST_TOL)
    # The latch re-arms against green with h < 0 (6 activations, min h −0.098): measured, not hidden.
    assert len(m["obstacles"]["green"]["negative_activations"]) == 6
    assert m["min_h"]["green"] == pytest.approx(-0.0984, abs=H_REG_TOL)
