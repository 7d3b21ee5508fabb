"""Regression of the Simulation 2 suite on a fixed subset (issue 15 item 4): four seeds (static, moving,
arc, two obstacles) where the shipped settings keep every body clear and the nominal controller does not,
with the closest body's distance pinned to the value of the committed run (docs/franka_suite)."""

from __future__ import annotations

import pytest

from sims.franka.suite.task import run_seed, variants

pytestmark = pytest.mark.slow

#: seed → (kind, closest body [m] under the shipped settings, from docs/franka_suite/records.jsonl)
PINNED = {1: ("moving", 0.0124), 8: ("arc", 0.0286), 14: ("static", 0.0314), 26: ("two", 0.0328)}
TOL = 3e-3  # [m] the closed loop switches; a last-bit change of the model moved the shipped scene 2.5 mm


@pytest.mark.parametrize("seed", sorted(PINNED))
def test_shipped_settings_keep_every_body_clear(seed: int) -> None:
    kind, closest = PINNED[seed]
    v = variants()
    shipped, nocbf = run_seed(seed, [v["shipped"], v["nocbf"]])
    for r in (shipped, nocbf):
        assert "error" not in r, r.get("error")
        assert r["kind"] == kind and r["avoidable"]  # certified by the hold witness
    assert nocbf["collided"]  # a real challenge: without the CBF some body touches
    assert not shipped["collided"] and shipped["bodies_in_contact"] == []
    assert min(shipped["body_min_distance"].values()) == shipped["min_distance"]
    assert shipped["min_distance"] == pytest.approx(closest, abs=TOL)
