"""sims.eval (issue 11): report schema on a tiny run, the cache, the noise wrapper, and the shipped method
on the quick set."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.eval.__main__ import QUICK, main
from sims.eval.methods import SHIPPED, runs
from sims.eval.noise import VelocityNoise, level, perception

STAT_KEYS = {"collision_rate", "collision_ci95", "unavoidable", "min_distance_p5", "tracking_rms",
             "progress_ratio", "qp_fallback_rate", "negative_activation_runs", "step_us_median",
             "step_us_p99"}


def _run(tmp_path, methods, capsys):
    main(["--seeds", "2", "--methods", methods, "--noise", "0,0.2", "--duration", "5", "--workers", "0",
          "--out", str(tmp_path), "--no-figures"])
    capsys.readouterr()
    return json.loads((tmp_path / "report.json").read_text())


def test_report_schema_and_cache(tmp_path, capsys):
    rep = _run(tmp_path, "latched_gk,c3bf,nocbf", capsys)
    mob = rep["suites"]["mobile"]
    assert mob["seeds"] == 2 and mob["levels"] == ["0", "0.2"] and "franka" in rep["suites"]
    assert set(mob["methods"]) == {"latched_gk", "c3bf", "nocbf"}
    for name, m in mob["methods"].items():
        assert STAT_KEYS <= set(m), name
        assert m["scenes"] == 2 and m["errors"] == 0, m["error_messages"]
        assert 0.0 <= m["collision_rate"] <= 1.0 and m["step_us_median"] > 0
        assert m["step_us_p99"] >= m["step_us_median"]
        assert set(m["noise"]) == ({"0"} if name == "nocbf" else {"0", "0.2"})
        assert STAT_KEYS <= set(m["noise"]["0"])
    assert rep["run"]["computed"] == 10 and rep["run"]["cached"] == 0
    assert (tmp_path / "report.md").read_text().startswith("# Evaluation")
    # a rerun computes nothing; a new method computes only its own runs
    assert _run(tmp_path, "latched_gk,c3bf,nocbf", capsys)["run"]["computed"] == 0
    rep = _run(tmp_path, "c3bf,distance_hocbf", capsys)
    assert rep["run"]["computed"] == 4 and rep["run"]["cached"] == 4


def test_runs_and_levels():
    rs = runs(["paper", "nocbf"], ["0", "0.1", "bias0.2"], duration=3.0)
    assert [r.name for r in rs] == ["paper@0", "paper@0.1", "paper@bias0.2", "nocbf@0"]
    assert all(r.overrides["duration"] == 3.0 for r in rs)
    with pytest.raises(InvalidParameterError, match="unknown"):
        runs(["nope"], ["0"])
    with pytest.raises(InvalidParameterError, match="noise"):
        level("0.3")


def test_velocity_noise_perturbs_the_relative_velocity_per_obstacle():
    va, vb = np.array((1.0, 0.0)), np.array((-1.0, 0.5))
    biased = VelocityNoise(0.0, 0.2, (0,))(0, va, vb)
    assert np.allclose(biased - va, 0.8 * (vb - va))
    a, b = VelocityNoise(0.1, 0.0, (7, 1)), VelocityNoise(0.1, 0.0, (7, 1))
    xs = np.array([a(0, va, vb) for _ in range(2000)])
    assert np.array_equal(xs[0], b(0, va, vb))  # seeded
    assert not np.array_equal(b(1, va, vb), VelocityNoise(0.1, 0.0, (7, 1))(0, va, vb))  # per obstacle
    spread = (xs - vb).std(axis=0)
    assert np.allclose(spread, 0.1 * np.linalg.norm(vb - va), rtol=0.1)
    assert perception("0", 3) is None and isinstance(perception("0.2", 3), VelocityNoise)
    with pytest.raises(InvalidParameterError):
        VelocityNoise(-0.1, 0.0, (0,))


def test_the_gatekeeper_and_the_barrier_see_the_same_perceived_velocity():
    from sims.mobile.simulate import simulate
    from sims.suite.scenes import generate_scene

    seen: list[tuple[int, tuple[float, float]]] = []

    def spy(j, va, vb):
        out = VelocityNoise(0.0, 0.5, (1,))(j, va, vb)
        seen.append((j, tuple(out)))
        return out

    sc = generate_scene(3).scenario({"duration": 0.05})
    r = simulate(sc, perception=spy)
    assert len(seen) == 5 * len(sc.obstacles) and len(r.guard) == 5  # once per step and obstacle
    clean = simulate(sc)
    assert not np.array_equal(r.h, clean.h)  # the barrier saw the perceived velocities


@pytest.mark.slow
def test_shipped_method_has_no_collision_on_the_quick_set(tmp_path, capsys):
    main(["--quick", "--methods", SHIPPED, "--workers", "0", "--out", str(tmp_path), "--no-figures"])
    capsys.readouterr()
    m = json.loads((tmp_path / "report.json").read_text())["suites"]["mobile"]["methods"][SHIPPED]
    assert m["errors"] == 0 and m["avoidable"] == QUICK["seeds"]
    assert m["noise"]["0"]["collisions"] == 0  # the backup's certificate holds where its prediction does
    # With noise the backup predicts from the noisy velocity too and its certificate is void: measured
    # 2 of 4 quick scenes collide at σ = 0.2 (26 of 100 in the 100-seed run, README). Reported, not hidden:
    assert set(m["noise"]) == set(QUICK["noise"].split(","))
