"""Bad-input cases of the CBF-QP controller (see tests/bad_inputs.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from bad_input_kit import OK2, Cases, Fixtures

import runtime as rt
from runtime import errors as E

IP, NF, QI = E.InvalidParameterError, E.NonFiniteInputError, E.QpInfeasibleError
ROW = ([0.0, 0.0], [1.0], [0.0], [[1.0, 0.0]], [True])  # u_ref, h, lf, lg, active: one valid row
NO_AUTHORITY = ([1.0, 0.0], [-1.0], [0.0], [[0.0, 0.0]], [True])  # violated, L_g h = 0: needs u_brake


def _ctl(**kw: Any) -> Callable[[Fixtures], object]:
    return lambda f: rt.CbfQpController([-1.0, -1.0], [1.0, 1.0], **kw)


def _rows(meth: str, i: int, v: Any) -> Callable[[Fixtures], object]:
    """``meth`` of the fixture controller on ROW with argument i replaced by v."""
    args = list(ROW)
    args[i] = v
    return lambda f: getattr(f.ctl, meth)(*args)


def control_cases() -> Cases:
    c = Cases()
    cq, Q = "CbfQpController()", rt.CbfQpController
    c.add(cq, "u_min > u_max", IP, "u_min must not exceed u_max", lambda f: Q([1.0, 0.0], [0.0, 1.0]))
    c.add(cq, "u_min, u_max of different lengths", IP, "u_min and u_max", lambda f: Q([0.0], [1.0, 1.0]))
    c.add(cq, "empty bounds", IP, "u_min and u_max", lambda f: Q([], []))
    c.add(cq, "u_min = -inf", IP, "u_min", lambda f: Q([-math.inf], [1.0]))
    c.add(cq, "u_max = 1e16", IP, "u_max", lambda f: Q([0.0], [1e16]))
    c.add(cq, "u_min strings", IP, "u_min", lambda f: Q(["a"], [1.0]))
    for w, what in (([0.0, 1.0], "0"), ([-1.0, 1.0], "negative"), ([math.nan, 1.0], "NaN"),
                    ([[1.0, 0.5], [0.0, 1.0]], "non-symmetric"), ([[1.0, 2.0], [2.0, 1.0]], "indefinite"),
                    ([1.0, 1.0, 1.0], "3 for m = 2"), ("W", "a string")):
        c.add(cq, f"weights {what}", IP, "weights", _ctl(weights=w))
    for g, what in ((0.0, "0"), (-1.0, "-1"), (math.nan, "NaN"), (math.inf, "inf"), (True, "True"),
                    (lambda h: h * h, "h^2 (not class-K)"), (lambda h: -h, "-h"), ("1", "a string"),
                    (lambda h: math.nan, "returns NaN"), (lambda h: 1 / 0, "raises")):
        c.add(cq, f"gamma {what}", IP, "gamma", _ctl(gamma=g))
    for v in (0, -1, 2.0, True):
        c.add(cq, f"max_constraints = {v!r}", IP, "max_constraints", _ctl(max_constraints=v))
    c.add(cq, "slack_linear = -1", IP, "slack_linear", _ctl(slack_linear=-1.0))
    c.add(cq, "slack_quadratic NaN", IP, "slack_quadratic", _ctl(slack_quadratic=math.nan))
    c.add(cq, "both slack weights 0", IP, "not both be 0", _ctl(slack_linear=0.0, slack_quadratic=0.0))
    c.add(cq, "accept_tol = -1", IP, "accept_tol", _ctl(accept_tol=-1.0))
    c.add(cq, "lg_floor inf", IP, "lg_floor", _ctl(lg_floor=math.inf))
    c.add(cq, "osqp_settings a list", IP, "osqp_settings", _ctl(osqp_settings=[]))
    c.add(cq, "osqp_settings unknown key", IP, "osqp_settings", _ctl(osqp_settings={"x": 1}))
    c.add(cq, "osqp_fast_path = 'yes'", IP, "osqp_fast_path", _ctl(osqp_fast_path="yes"))
    c.add(cq, "osqp_fast_path an array", IP, "osqp_fast_path", _ctl(osqp_fast_path=np.ones(2)))

    for meth in ("solve", "build_problem"):
        e = f"CbfQpController.{meth}"
        c.add(e, "u_ref of length 3", IP, "u_ref", _rows(meth, 0, [0.0, 0.0, 0.0]))
        c.add(e, "u_ref NaN", NF, "u_ref", _rows(meth, 0, [math.nan, 0.0]))
        c.add(e, "h of length 2, lf of length 1", IP, "h, lf, active", _rows(meth, 1, [1.0, 1.0]))
        c.add(e, "h strings", IP, "h", _rows(meth, 1, ["x"]))
        c.add(e, "lf a matrix", IP, "lf", _rows(meth, 2, [[0.0]]))
        c.add(e, "lg of shape (1, 3)", IP, "lg", _rows(meth, 3, [[1.0, 0.0, 0.0]]))
        c.add(e, "lg strings", IP, "lg", _rows(meth, 3, [["a", "b"]]))
        c.add(e, "active = [2]", IP, "active", _rows(meth, 4, [2]))
        c.add(e, "active ragged", IP, "active", _rows(meth, 4, [[True], True]))
        c.add(e, "active of length 2", IP, "active", _rows(meth, 4, [True, False]))
        c.add(e, "an active h NaN", NF, "non-finite CBF row", _rows(meth, 1, [math.nan]))
        c.add(e, "an active lg inf", NF, "non-finite CBF row", _rows(meth, 3, [[math.inf, 0.0]]))
        c.add(e, "5 active rows, max_constraints 4", IP, "max_constraints",
              lambda f, meth=meth: getattr(f.ctl, meth)([0, 0], [1.0] * 5, [0.0] * 5, [[1.0, 0.0]] * 5,
                                                        [True] * 5))
    sv = "CbfQpController.solve"
    c.add(sv, "violated row without authority, no u_brake", QI, "u_brake",
          lambda f: f.ctl.solve(*NO_AUTHORITY))
    c.add(sv, "u_brake NaN", NF, "u_brake", lambda f: f.ctl.solve(*NO_AUTHORITY, u_brake=[math.nan, 0.0]))
    c.add(sv, "u_brake of length 3", IP, "u_brake", lambda f: f.ctl.solve(*NO_AUTHORITY, u_brake=[0.0] * 3))
    c.add("CbfQpController.solve_problem", "problem of another controller", IP, "another controller",
          lambda f: f.ctl.solve_problem(Q([-1.0, -1.0], [1.0, 1.0]).build_problem(*ROW)))

    st = "CbfQpController.step"
    c.add(st, "ego None", IP, "ego",
          lambda f: f.ctl.step([0, 0], None, f.drift(), f.inputs(), [f.obstacle()]))
    c.add(st, "obstacles an int", IP, "obstacles",
          lambda f: f.ctl.step([0, 0], f.ego(), f.drift(), f.inputs(), 5))
    c.add(st, "obstacles holding None", IP, "ObstacleTerm",
          lambda f: f.ctl.step([0, 0], f.ego(), f.drift(), f.inputs(), [None]))
    c.add(st, "u_ref of length 1", IP, "u_ref",
          lambda f: f.ctl.step([0.0], f.ego(), f.drift(), f.inputs(), [f.obstacle()]))
    c.add(st, "ego_input for m = 3 inputs", IP, "L_g h",
          lambda f: f.ctl.step([0, 0], f.ego(), f.drift(), f.inputs(3), [f.obstacle()]))
    c.add(st, "ego position NaN", NF, "NaN",
          lambda f: f.ctl.step([0, 0], rt.BodyState(np.array([math.nan, 0.0]), 0.0, np.zeros(2)), f.drift(),
                               f.inputs(), [f.obstacle()]))
    c.add("CbfQpController.step_evaluations", "2 evaluations, 1 rate", IP, "obstacle rates",
          lambda f: f.ctl.step_evaluations([0, 0], [f.cbf2d.evaluate(*OK2)] * 2, f.drift(), [f.drift()],
                                           f.inputs()))
    c.add(cq, "qp_solver = 'cvxpy'", IP, "qp_solver", _ctl(qp_solver="cvxpy"))
    c.add(cq, "qp_solver 'exact' with 7 rows", IP, "qp_solver", _ctl(qp_solver="exact", max_constraints=7))
    _native_cases(c)
    return c


def _native(f: Fixtures, bars: Any = None, **kw: Any) -> Any:
    from runtime.control.native_step import NativeCbfStep2D

    return NativeCbfStep2D([f.cbf2d] if bars is None else bars, [-2.0, -2.0], [2.0, 2.0], **kw)


def _native_cases(c: Cases) -> None:
    """The one-call C step (runtime.control.native_step)."""
    nc, ns = "NativeCbfStep2D()", "NativeCbfStep2D.step"
    c.add(nc, "a latched barrier", IP, "DirectionalProjectionCbf2D", lambda f: _native(f, [f.latch]))
    c.add(nc, "no barriers", IP, "barriers", lambda f: _native(f, []))
    c.add(nc, "7 barriers", IP, "barriers", lambda f: _native(f, [f.cbf2d] * 7))
    c.add(nc, "gamma a callable", IP, "gamma", lambda f: _native(f, gamma=lambda h: h))
    c.add(nc, "both slack weights 0", IP, "not both be 0",
          lambda f: _native(f, slack_linear=0.0, slack_quadratic=0.0))
    c.add(ns, "u_ref of length 3", IP, "u_ref",
          lambda f: _native(f).step([0.0] * 3, f.ego(), f.drift(), f.inputs(), [f.obstacle()]))
    c.add(ns, "u_ref NaN", NF, "u_ref",
          lambda f: _native(f).step([math.nan, 0.0], f.ego(), f.drift(), f.inputs(), [f.obstacle()]))
    c.add(ns, "ego position NaN", NF, "NaN",
          lambda f: _native(f).step([0, 0], rt.BodyState(np.array([math.nan, 0.0]), 0.0, np.zeros(2)),
                                    f.drift(), f.inputs(), [f.obstacle()]))
    c.add(ns, "ego_input for m = 3 inputs", IP, "input matrix",
          lambda f: _native(f).step([0, 0], f.ego(), f.drift(), f.inputs(3), [f.obstacle()]))
    c.add(ns, "obstacle of another barrier", IP, "barrier given at construction",
          lambda f: _native(f).step([0, 0], f.ego(), f.drift(), f.inputs(), [_other_obstacle(f)]))


def _other_obstacle(f: Fixtures) -> Any:
    other = rt.DirectionalProjectionCbf2D(f.cbf2d.shape_a, f.cbf2d.shape_b, f.schedule)
    return rt.ObstacleTerm(other, f.obstacle().state, f.drift())
