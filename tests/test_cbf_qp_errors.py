"""The CBF-QP never returns a non-finite or stale input, and every invalid argument raises a typed error
that names it (issue 10 item 3 and its "QP:" typed-errors line); the inspectable problem of the build/solve
split."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.control import BOUND_LIMIT, STATUS_BRAKE, STATUS_RELAXED, CbfQpController
from runtime.errors import DpcbfError, InvalidParameterError, NonFiniteInputError

LO, HI = [-2.0, -2.0], [2.0, 2.0]


def test_non_finite_u_brake_raises() -> None:
    """Issue reproduction: u_brake = [nan, 0] was returned as the command u = [nan, 0] with status brake."""
    ctrl = CbfQpController(LO, HI)
    with pytest.raises(NonFiniteInputError, match="u_brake"):
        ctrl.solve(u_ref=[1, 0], h=[-1.0], lf=[0.0], lg=[[0.0, 0]], active=[True], u_brake=[math.nan, 0])
    with pytest.raises(InvalidParameterError, match="u_brake"):
        ctrl.solve(u_ref=[1, 0], h=[-1.0], lf=[0.0], lg=[[0.0, 0]], active=[True], u_brake=[0.0])


@pytest.mark.parametrize("how", ["bound", "gamma"])
def test_row_beyond_osqp_infinity_is_not_solved_stale(how, capfd) -> None:
    """Issue reproduction: a row whose normalised bound exceeds 1e30 (or γ = 1e50) made OSQP reject the
    update; the previous problem was solved and a relaxed u breaking the satisfiable row u_x ≥ 1.5 came
    back."""
    gamma = 1e50 if how == "gamma" else 1.0
    ctrl = CbfQpController(LO, HI, max_constraints=2, gamma=gamma)
    ctrl.solve([1, 0], [0.0, 0.0], [0.0, 0.0], [[0, 1.0], [1.0, 0]], [False, False])  # OSQP holds no rows
    h, lf = ([-1.0, 0.0], [0.0, -1.5]) if how == "gamma" else ([0.0, 0.0], [-1e31, -1.5])
    sol = ctrl.solve([1, 0], h, lf, [[0, 1.0], [1.0, 0]], [True, True])
    assert "ERROR" not in capfd.readouterr().err  # OSQP never saw a bound it rejects
    assert sol.status == STATUS_RELAXED and np.all(np.isfinite(sol.u))
    # u_y as large as the box allows (the row out of reach), u_x ≥ 1.5 holds at least deviation from u_ref.
    np.testing.assert_allclose(sol.u, [1.5, 2.0], atol=1e-5)
    want = 1e50 if how == "gamma" else 1e31  # slack and violation against the true bound, not the clamped one
    assert sol.slack[0] == pytest.approx(want - 2.0) and sol.slack[1] == pytest.approx(0.0, abs=1e-5)
    assert sol.violation == pytest.approx(want)
    problem = ctrl.build_problem([1, 0], h, lf, [[0, 1.0], [1.0, 0]], [True, True])
    assert problem.b[0] == BOUND_LIMIT and list(problem.beyond_reach) == [(0, 0, want)]


def test_row_far_below_every_input_is_dropped(capfd) -> None:
    """b̂ ≤ −BOUND_LIMIT holds for every input in the box: dropped instead of sent beyond OSQP's infinity."""
    ctrl = CbfQpController(LO, HI, max_constraints=2, gamma=1e50)
    problem = ctrl.build_problem([3.0, 0.0], [1.0, 0.0], [0.0, -1.5], [[0, 1.0], [1.0, 0]], [True, True])
    assert problem.rows == [1] and list(problem.dropped) == [0]
    sol = ctrl.solve_problem(problem)
    assert sol.status == "optimal" and "ERROR" not in capfd.readouterr().err
    np.testing.assert_allclose(sol.u, [2.0, 0.0], atol=1e-6)


def test_non_finite_osqp_iterate_is_never_returned(monkeypatch) -> None:
    from runtime.control import OsqpResult

    ctrl = CbfQpController(LO, HI, max_constraints=1)
    nan = OsqpResult(status=1, iterations=3, x=[math.nan, 0.0])  # "solved", but with a NaN iterate
    monkeypatch.setattr(ctrl._chain.hard, "solve", lambda *a: nan)
    monkeypatch.setattr(ctrl._chain.relaxed, "solve", lambda *a: nan)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.5], [[1.0, 1.0]], [True])
    assert sol.status == "optimal" and np.all(np.isfinite(sol.u))  # the exact active-set solution
    np.testing.assert_allclose(sol.u, [0.25, 0.25], atol=1e-12)
    monkeypatch.setattr("runtime.control.chain.refine", lambda *a, **k: None)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.5], [[1.0, 1.0]], [True], u_brake=[0.0, 0.0])
    assert sol.status == STATUS_BRAKE and sol.u.tolist() == [0.0, 0.0]


def test_huge_lg_is_normalised_without_overflow() -> None:
    """‖L_g h‖ whose square overflows (1e200) is a valid row, not a non-finite one."""
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.5e200], [[1e200, 1e200]], [True])
    np.testing.assert_allclose(sol.u, [0.25, 0.25], atol=1e-6)


# Issue 10, typed errors, "QP:" line: every bad argument → InvalidParameterError naming it.
BAD_CONSTRUCTOR = {
    "weights-zero": ({"weights": [0.0, 1.0]}, "weights"),
    "weights-negative": ({"weights": [-1.0, 1.0]}, "weights"),
    "weights-nan": ({"weights": [math.nan, 1.0]}, "weights"),
    "weights-non-symmetric": ({"weights": [[2.0, 0.5], [0.1, 2.0]]}, "weights"),
    "weights-indefinite": ({"weights": [[1.0, 2.0], [2.0, 1.0]]}, "weights"),
    "weights-shape": ({"weights": [1.0, 1.0, 1.0]}, "weights"),
    "gamma-zero": ({"gamma": 0.0}, "gamma"),
    "gamma-negative": ({"gamma": -1.0}, "gamma"),
    "gamma-nan": ({"gamma": math.nan}, "gamma"),
    "gamma-inf": ({"gamma": math.inf}, "gamma"),
    "gamma-not-class-K": ({"gamma": lambda h: h * h}, "gamma"),
    "gamma-decreasing": ({"gamma": lambda h: -h}, "gamma"),
    "gamma-offset": ({"gamma": lambda h: h + 0.1}, "gamma"),
    "gamma-nan-callable": ({"gamma": lambda h: math.nan}, "gamma"),
    "gamma-raises": ({"gamma": lambda h: math.sqrt(h)}, "gamma"),
    "gamma-string": ({"gamma": "fast"}, "gamma"),
    "max_constraints-zero": ({"max_constraints": 0}, "max_constraints"),
    "max_constraints-float": ({"max_constraints": 2.5}, "max_constraints"),
    "slack_linear-negative": ({"slack_linear": -1.0}, "slack_linear"),
    "slack_quadratic-negative": ({"slack_quadratic": -1.0}, "slack_quadratic"),
    "slack-both-zero": ({"slack_linear": 0.0, "slack_quadratic": 0.0}, "slack_linear"),
    "accept_tol-negative": ({"accept_tol": -1.0}, "accept_tol"),
    "accept_tol-nan": ({"accept_tol": math.nan}, "accept_tol"),
    "lg_floor-negative": ({"lg_floor": -1e-9}, "lg_floor"),
    "osqp_settings-unknown": ({"osqp_settings": {"no_such_setting": 1}}, "osqp_settings"),
    "osqp_settings-not-dict": ({"osqp_settings": 5}, "osqp_settings"),
    "osqp_fast_path-string": ({"osqp_fast_path": "yes"}, "osqp_fast_path"),
}


@pytest.mark.parametrize("kwargs,name", BAD_CONSTRUCTOR.values(), ids=BAD_CONSTRUCTOR.keys())
def test_invalid_parameter_names_the_argument(kwargs, name) -> None:
    with pytest.raises(InvalidParameterError) as err:
        CbfQpController(LO, HI, **kwargs)
    assert name in str(err.value)


@pytest.mark.parametrize("u_min,u_max,name", [
    ([1.0, 0.0], [0.0, 1.0], "u_min must not exceed u_max"),
    ([-1.0, -1.0], [1.0], "u_min and u_max"),
    ([], [], "u_min and u_max"),
    ([-math.inf, -1.0], [1.0, 1.0], "u_min"),
    ([-1.0, -1.0], [1.0, math.nan], "u_max"),
    ([-1.0, -1e16], [1.0, 1.0], "u_min"),
    ([["a"], [0.0]], [1.0, 1.0], "u_min"),
], ids=["min-above-max", "lengths", "empty", "inf", "nan", "beyond-box-limit", "strings"])
def test_invalid_bounds_name_the_argument(u_min, u_max, name) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        CbfQpController(u_min, u_max)


@pytest.mark.parametrize("args,name", [
    (([0.0, 0.0], [0.0, 0.0], [0.0], [[1.0, 0.0], [0.0, 1.0]], [True, True]), "lf"),  # lf too short
    (([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [[1.0, 0.0]], [True, True]), "lg"),  # lg one row short
    (([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], [True]), "active"),  # rows were ignored
    (([0.0, 0.0], [0.0], [0.0], [[1.0, 0.0, 0.0]], [True]), "lg"),  # three inputs for m = 2
    (([0.0, 0.0, 0.0], [0.0], [0.0], [[1.0, 0.0]], [True]), "u_ref"),
    (([0.0, 0.0], [0.0], [0.0], [[1.0, 0.0]], [2]), "active"),
    (([0.0, 0.0], [[0.0]], [0.0], [[1.0, 0.0]], [True]), "h"),
], ids=["lf", "lg-rows", "active-short", "lg-columns", "u_ref", "active-not-bool", "h-2d"])
def test_solve_with_mismatched_lengths_names_the_argument(args, name) -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=2)
    with pytest.raises(InvalidParameterError) as err:
        ctrl.solve(*args)
    assert name in str(err.value)


def test_too_many_rows_and_foreign_problem() -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    with pytest.raises(InvalidParameterError, match="max_constraints"):
        ctrl.solve([0.0, 0.0], [0.0, 0.0], [-1.0, -1.0], [[1.0, 0.0], [0.0, 1.0]], [True, True])
    other = CbfQpController([-1.0, -1.0], [1.0, 1.0], max_constraints=1)
    with pytest.raises(InvalidParameterError, match="another controller"):
        ctrl.solve_problem(other.build_problem([0.0, 0.0], [0.0], [-1.0], [[1.0, 0.0]], [True]))


def test_every_error_is_a_dpcbf_error() -> None:
    for kwargs, _ in BAD_CONSTRUCTOR.values():
        with pytest.raises(DpcbfError):
            CbfQpController(LO, HI, **kwargs)


def test_build_problem_is_inspectable_and_solve_matches() -> None:
    """The build half: normalised rows, bounds, the box, dropped and authority-less rows; solving it gives
    what solve() gives."""
    ctrl = CbfQpController(LO, HI, max_constraints=3, gamma=2.0)
    lg = [[3.0, 4.0], [0.0, 0.0], [0.0, 0.0], [0.0, 2.0]]
    args = ([0.5, 0.0], [0.1, 1.0, -0.2, 0.3], [0.4, 0.0, 0.0, -1.0], lg, [True, True, True, False])
    p = ctrl.build_problem(*args)
    assert p.k == 4 and p.rows == [0] and p.lo == LO and p.hi == HI
    np.testing.assert_allclose(p.g, [[0.6, 0.8]])
    assert p.b == [pytest.approx((-2.0 * 0.1 - 0.4) / 5.0)] and p.norms == [5.0]
    assert not p.dropped and list(p.no_authority) == [(2, pytest.approx(0.4))]  # row 1 holds for every u
    a = ctrl.solve_problem(p, u_brake=[0.0, 0.0])
    b = ctrl.solve(*args, u_brake=[0.0, 0.0])
    assert a.status == b.status == STATUS_BRAKE and a.u.tolist() == b.u.tolist()
