"""sims.cbf_condition: realized versus predicted ḣ + γh, by hand on small synthetic runs (issue 9 item 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.cbf_condition import EMPTY, cbf_condition

# h: 1.0 → 0.8 → 0.9 → 0.9; imposed at steps 0 and 1 (step 3 has no h_{k+1} in range: not counted)
H = [1.0, 0.8, 0.9, 0.9]
ACTIVE = [1, 1, 0, 1]
STATUS = ["optimal", "relaxed", "optimal", "optimal"]
LF = [0.1, 0.2, 0.0, 0.3]
LG = [[1.0, 0.0], [0.0, 2.0], [0, 0], [0, 0]]
U = [[0.2, 0.0], [0.0, 0.5], [0, 0], [0, 0]]


def _check_hand_values(c: dict) -> None:
    # realized: (0.8 − 1)/0.1 + 0.5 = −1.5 ; (0.9 − 0.8)/0.1 + 0.4 = 1.4
    # predicted: 0.1 + 0.2 + 0.5 = 0.8 ;       0.2 + 1.0 + 0.4 = 1.6
    assert c["imposed_steps"] == 2 and c["violations"] == 1
    assert c["violations_qp_satisfied"] == 1 and c["violations_qp_failing"] == 0
    assert c["min_realized"] == pytest.approx(-1.5) and c["min_predicted"] == pytest.approx(0.8)
    assert c["min_model_gap"] == pytest.approx(-2.3) and c["model_shortfalls"] == 2


def test_one_barrier_by_hand() -> None:
    """Simulation 2's layout: h (n,), lg (n, m)."""
    _check_hand_values(cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5))


def test_obstacle_axis_by_hand() -> None:
    """Simulation 1's layout: h (n, k), lg (n, k, m); a second, never-imposed obstacle adds nothing."""
    h = np.c_[H, [5.0] * 4]
    act = np.c_[ACTIVE, [0] * 4]
    lf = np.c_[LF, [-100.0] * 4]
    lg = np.stack([np.asarray(LG, float), np.zeros((4, 2))], axis=1)
    _check_hand_values(cbf_condition(h, act, lf, lg, U, STATUS, dt=0.1, gamma=0.5))


def test_failing_status_and_nonfinite_h() -> None:
    # Step 0 violates under a relaxed QP; step 1 → 2 crosses the speed floor (h = +inf): never imposed.
    h = [0.5, 0.3, math.inf, 0.2]
    c = cbf_condition(h, [1, 1, 1, 0], [0.0] * 4, [[0.0]] * 4, [[0.0]] * 4,
                      ["relaxed", "optimal", "optimal", "optimal"], dt=0.1, gamma=1.0)
    # realized at step 0: (0.3 − 0.5)/0.1 + 0.5 = −1.5
    assert c["imposed_steps"] == 1 and c["violations"] == 1 and c["violations_qp_failing"] == 1
    assert c["min_realized"] == pytest.approx(-1.5) and c["min_predicted"] == pytest.approx(0.5)


def test_violation_threshold_scales_with_h() -> None:
    # realized = (h1 − h0)/dt + γ h0 = −1.5e-3 (1 + |h0|) is a violation, −0.5e-3 (1 + |h0|) is not.
    h0, dt, gamma = 2.0, 0.01, 1.0
    for scale, expected in ((1.5, 1), (0.5, 0)):
        target = -scale * 1e-3 * (1 + h0)
        h1 = h0 + dt * (target - gamma * h0)
        c = cbf_condition([h0, h1], [1, 0], [0.0, 0.0], [[0.0], [0.0]], [[0.0], [0.0]], ["optimal"] * 2,
                          dt=dt, gamma=gamma)
        assert c["violations"] == expected and c["min_realized"] == pytest.approx(target)


def test_runs_without_the_cbf_or_imposed_rows_are_empty() -> None:
    assert cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5, use_cbf=False) == EMPTY
    assert cbf_condition(H, [0] * 4, LF, LG, U, STATUS, dt=0.1, gamma=0.5) == EMPTY


@pytest.mark.parametrize("bad", ["lg", "u", "status"])
def test_mismatched_shapes_raise(bad: str) -> None:
    args = {"lg": LG, "u": U, "status": STATUS}
    args[bad] = {"lg": [[1.0, 0.0]] * 3, "u": [[0.0, 0.0, 0.0]] * 4, "status": STATUS[:3]}[bad]
    with pytest.raises(InvalidParameterError, match="cbf_condition"):
        cbf_condition(H, ACTIVE, LF, args["lg"], args["u"], args["status"], dt=0.1, gamma=0.5)


def test_steps_a_backup_overrode_are_not_judged() -> None:
    """A step whose logged input was replaced by a filter after the QP drops out of the imposed steps."""
    full = cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5)
    skip = [False] * len(STATUS)
    skip[0] = True
    part = cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5, overridden=skip)
    assert part["imposed_steps"] == full["imposed_steps"] - 1
    none = [False] * len(STATUS)
    assert cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5, overridden=none) == full
    with pytest.raises(InvalidParameterError, match="overridden"):
        cbf_condition(H, ACTIVE, LF, LG, U, STATUS, dt=0.1, gamma=0.5, overridden=[True])
