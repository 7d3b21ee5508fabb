"""Regression of the shipped Simulation 1 settings on a fixed set of hard random scenes (issue 14 item 4).

HARD_SEEDS are the first 60 seeds of ``python -m sims.suite`` (seeds 0–999) on which the latched trigger
*without* the backup collided (1,000-seed run of the suite, 267 such seeds; the paper's trigger collides on
258 of them too). With the shipped settings (``sims/mobile/scenario.json``: latch + certified backup) none
may collide; every one of them is avoidable by the controller-independent check.
"""

from __future__ import annotations

import pytest

from sims.suite.runner import run_suite, shipped_variants

HARD_SEEDS = (0, 2, 8, 10, 14, 16, 17, 20, 19, 23, 27, 32, 36, 39, 50, 51, 57, 69, 71, 74, 93, 99, 98, 100,
              104, 107, 108, 116, 123, 125, 124, 134, 137, 136, 138, 144, 143, 147, 160, 166, 173, 175, 179,
              186, 190, 191, 195, 194, 199, 197, 198, 201, 209, 212, 215, 216, 222, 223, 225, 228)


@pytest.mark.slow
def test_shipped_settings_have_no_collision_on_the_hard_seeds() -> None:
    v = shipped_variants()
    recs = run_suite(sorted(HARD_SEEDS), [v["latched_gk"], v["latched"]], workers=2,
                     subset={"latched": 6})  # the first 6 without the backup: the set is hard
    shipped = [r for r in recs if r["variant"] == "latched_gk"]
    assert len(shipped) == len(HARD_SEEDS) and all(r["error"] is None for r in recs)
    assert all(r["avoidable"] for r in shipped)
    hits = [(r["seed"], r["min_distance"]) for r in shipped if r["collided"]]
    assert hits == []
    assert min(r["min_distance"] for r in shipped) >= 0.05 - 1e-6  # the backup's certified margin
    assert all(r["guard"].get("uncertified", 0) == 0 for r in shipped)
    assert any(r["guard"].get("backup", 0) + r["guard"].get("plan", 0) > 0 for r in shipped)
    without = [r for r in recs if r["variant"] == "latched"]
    assert len(without) == 6 and sum(r["collided"] for r in without) >= 4
