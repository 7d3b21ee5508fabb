"""sims.cbf_condition_plot and the per-step arrays of sims.cbf_condition (issue 9 item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from sims.cbf_condition import cbf_condition, cbf_steps
from sims.cbf_condition_plot import figure_cbf_condition

# Two obstacles over 6 steps; obstacle 0 is imposed at steps 0–3, obstacle 1 at 2–4.
H = np.array([[1.0, 5.0], [0.8, 5.0], [0.9, 4.0], [0.9, 3.9], [0.7, 3.95], [0.7, 3.9]])
ACTIVE = np.array([[1, 0], [1, 0], [1, 1], [1, 1], [0, 1], [0, 0]], dtype=bool)
LF = np.array([[0.1, 0.0], [0.2, 0.0], [0.0, -2.0], [0.3, 0.5], [0.0, 0.1], [0.0, 0.0]])
LG = np.zeros((6, 2, 2))
LG[:, 0, 0], LG[:, 1, 1] = 1.0, -1.0
U = np.array([[0.2, 0.0], [0.0, 0.5], [0.1, 0.1], [0.0, 0.0], [0.0, 0.3], [0.0, 0.0]])
STATUS = ["optimal", "relaxed", "optimal", "brake", "optimal", "optimal"]
KW = {"dt": 0.1, "gamma": 0.5}


def _png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_steps_agree_with_the_counts() -> None:
    c = cbf_steps(H, ACTIVE, LF, LG, U, STATUS, **KW)
    m = cbf_condition(H, ACTIVE, LF, LG, U, STATUS, **KW)
    assert c.realized.shape == c.imposed.shape == (5, 2) and c.failing.shape == (5,)
    assert int(c.imposed.sum()) == m["imposed_steps"] == 7
    assert int(c.violation.sum()) == m["violations"] == 2
    assert int((c.violation & c.failing[:, None]).sum()) == m["violations_qp_failing"]
    assert c.realized[c.imposed].min() == m["min_realized"]
    assert c.predicted[c.imposed].min() == m["min_predicted"]
    # obstacle 1 at step 2: (3.9 − 4.0)/0.1 + 0.5·4 = 1.0 realized; −2.0 − 0.1 + 2.0 = −0.1 predicted
    assert c.realized[2, 1] == pytest.approx(1.0) and c.predicted[2, 1] == pytest.approx(-0.1)
    np.testing.assert_allclose(c.t, 0.1 * np.arange(5))


def test_one_barrier_layout_and_a_violation_in_the_title(tmp_path, monkeypatch) -> None:
    h, act, lf, lg = H[:, 0], ACTIVE[:, 0], LF[:, 0], LG[:, 0, :]
    m = cbf_condition(h, act, lf, lg, U, STATUS, **KW)
    # step 0: (0.8 − 1)/0.1 + 0.5 = −1.5 /s, step 3 (braked): (0.7 − 0.9)/0.1 + 0.45 = −1.55 /s
    assert m["violations"] == 2 and m["violations_qp_failing"] == 1
    titles: list[str] = []
    import matplotlib.figure

    orig = matplotlib.figure.Figure.suptitle
    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle",
                        lambda self, t, **k: titles.append(t) or orig(self, t, **k))
    out = figure_cbf_condition(h, act, lf, lg, U, STATUS, tmp_path / "c.png", labels=["cube"], **KW)
    assert out == tmp_path / "c.png" and _png(out)
    assert titles == ["CBF condition: 2 violations / 4 imposed steps (1 with the QP relaxed or braked), "
                      "min realized -1.55 /s"]


def test_two_obstacles_write_a_png(tmp_path) -> None:
    out = figure_cbf_condition(H, ACTIVE, LF, LG, U, STATUS, tmp_path / "two.png", labels=["a", "b"], **KW)
    assert _png(out) and out.stat().st_size > 10_000


def test_no_imposed_steps_says_so(tmp_path, monkeypatch) -> None:
    titles: list[str] = []
    import matplotlib.figure

    orig = matplotlib.figure.Figure.suptitle
    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle",
                        lambda self, t, **k: titles.append(t) or orig(self, t, **k))
    out = figure_cbf_condition(H, np.zeros_like(ACTIVE), LF, LG, U, STATUS, tmp_path / "none.png",
                               title="Simulation 1", **KW)
    assert _png(out) and titles == ["Simulation 1: no imposed steps (nothing to compare)"]
    # a one-step run has no step pair at all
    out1 = figure_cbf_condition(H[:1], ACTIVE[:1], LF[:1], LG[:1], U[:1], STATUS[:1], tmp_path / "one.png",
                                **KW)
    assert _png(out1) and titles[-1] == "CBF condition: no imposed steps (nothing to compare)"


def test_one_label_per_column(tmp_path) -> None:
    with pytest.raises(InvalidParameterError, match="one label per"):
        figure_cbf_condition(H, ACTIVE, LF, LG, U, STATUS, tmp_path / "x.png", labels=["a"], **KW)
    assert not (tmp_path / "x.png").exists()
