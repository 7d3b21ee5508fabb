"""sims.eval (issue 11): report schema on a tiny run, the cache, the noise wrapper, and the shipped method
on the quick set."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.eval.__main__ import QUICK, main
from sims.eval.methods import SHIPPED, runs
from sims.eval.noise import NoisyBarrier, level, noisy_factory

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


class _Echo:
    def evaluate(self, *args, **kwargs):
        return args[5]

    def distance(self):
        return "d"


def test_noisy_barrier_perturbs_only_the_obstacle_velocity():
    va, vb = np.array((1.0, 0.0)), np.array((-1.0, 0.5))
    args = (np.zeros(2), 0.0, va, np.ones(2), 0.0, vb)
    biased = NoisyBarrier(_Echo(), 0.0, 0.2, (0,)).evaluate(*args)
    assert np.allclose(biased - va, 0.8 * (vb - va))
    a = NoisyBarrier(_Echo(), 0.1, 0.0, (7, 0, 1))
    b = NoisyBarrier(_Echo(), 0.1, 0.0, (7, 0, 1))
    xs = np.array([a.evaluate(*args) for _ in range(2000)])
    assert np.array_equal(xs[0], b.evaluate(*args))  # seeded
    spread = (xs - vb).std(axis=0)
    assert np.allclose(spread, 0.1 * np.linalg.norm(vb - va), rtol=0.1)
    assert a.distance() == "d"
    base = object()
    assert noisy_factory(base, "0", 3) is base
    with pytest.raises(InvalidParameterError):
        NoisyBarrier(_Echo(), -0.1, 0.0, (0,))


@pytest.mark.slow
def test_shipped_method_has_no_collision_on_the_quick_set(tmp_path, capsys):
    main(["--quick", "--methods", SHIPPED, "--workers", "0", "--out", str(tmp_path), "--no-figures"])
    capsys.readouterr()
    m = json.loads((tmp_path / "report.json").read_text())["suites"]["mobile"]["methods"][SHIPPED]
    assert m["errors"] == 0 and m["avoidable"] == QUICK["seeds"]
    for lvl, s in m["noise"].items():
        assert s["collisions"] == 0, lvl
