"""Bad-input cases of the α0 schedule, the 2D/3D barriers, their facade and the latch (see
tests/bad_inputs.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from bad_input_kit import (
    COMPLEX,
    CUBE,
    DART,
    I3,
    NAN_TRI,
    NONAGON,
    OCTAGONAL_PRISM,
    OK2,
    OK3,
    RAGGED,
    SQ,
    SQUARE_3D,
    STRINGS,
    Z3,
    Cases,
    Fixtures,
)

import runtime as rt
from runtime import errors as E

GE, IP, NF = E.GeometryError, E.InvalidParameterError, E.NonFiniteInputError
DG, NC, TM = E.DegeneratePolygonError, E.NonConvexPolygonError, E.TooManyVerticesError
Call = Callable[[Fixtures], object]
STATE_NAMES = ("pos_a", "heading_a", "vel_a", "pos_b", "heading_b", "vel_b")
DP, DP2, DP3 = rt.DirectionalProjectionCbf, rt.DirectionalProjectionCbf2D, rt.DirectionalProjectionCbf3D


def _ev2(i: int, v: Any, **kw: Any) -> Call:
    """The 2D barrier's evaluate at the valid state OK2 with argument i replaced by v."""
    args = list(OK2)
    args[i] = v
    return lambda f: f.cbf2d.evaluate(*args, **kw)


def _ev3(i: int, v: Any, **kw: Any) -> Call:
    args = list(OK3)
    args[i] = v
    return lambda f: f.cbf3d.evaluate(*args, **kw)


def barrier_cases() -> Cases:
    c = Cases()
    a0 = "Alpha0Schedule"
    for v in (0.0, -1.0, 1e300, math.nan, "1", np.ones(2)):
        c.add(a0, f"tau = {v!r}", IP, "tau", lambda f, v=v: rt.Alpha0Schedule(tau=v))
    for v in (-0.1, math.inf, None):
        c.add(a0, f"delta = {v!r}", IP, "delta", lambda f, v=v: rt.Alpha0Schedule(delta=v))
    for v in (0.0, math.nan, True):
        c.add(a0, f"constant = {v!r}", IP, "alpha0", lambda f, v=v: rt.Alpha0Schedule(constant=v))

    fc = "DirectionalProjectionCbf"
    c.add(fc, "shape_a (4, 4)", GE, "shape", lambda f: DP(np.zeros((4, 4)), SQ))
    c.add(fc, "shape_a ragged", GE, "shape", lambda f: DP(RAGGED, SQ))
    c.add(fc, "shape_a complex", GE, "shape", lambda f: DP(COMPLEX, SQ))
    c.add(fc, "2D shape_a with 3D shape_b", GE, "must both be 2D or both 3D", lambda f: DP(SQ, CUBE))
    for k in (0.0, -5.0, 1e-320, math.nan):
        c.add(fc, f"2D kappa = {k!r}", IP, "kappa", lambda f, k=k: DP(SQ, SQ, kappa=k))
    c.add(fc, "3D kappa = 0", IP, "kappa", lambda f: DP(CUBE, CUBE, kappa=0.0))
    c.add(fc, "3D kappa = -1", IP, "kappa", lambda f: DP(CUBE, CUBE, kappa=-1.0))
    c.add(fc, "tau = -1", IP, "tau", lambda f: DP(SQ, SQ, tau=-1.0))
    c.add(fc, "3D delta = NaN", IP, "delta", lambda f: DP(CUBE, CUBE, delta=math.nan))
    c.add(fc, "alpha0 = 0", IP, "alpha0", lambda f: DP(SQ, SQ, alpha0=0.0))
    c.add(fc, "2D unknown option", IP, "unknown", lambda f: DP(SQ, SQ, bogus=1))
    c.add(fc, "3D option of 2D only (smoothing)", IP, "unknown", lambda f: DP(CUBE, CUBE, smoothing=1e-3))
    c.add(fc, "v_floor = 0", IP, "v_floor", lambda f: DP(SQ, SQ, v_floor=0.0))
    c.add(fc, "v_floor = 1e-320", IP, "v_floor", lambda f: DP(CUBE, CUBE, v_floor=1e-320))
    c.add(fc, "gradients = 'sometimes'", IP, "gradients", lambda f: DP(SQ, SQ, gradients="sometimes"))
    c.add(fc, "alpha0_rate = 'exact'", IP, "alpha0_rate", lambda f: DP(CUBE, CUBE, alpha0_rate="exact"))
    c.add(fc, "fd_step = 0", IP, "fd_step", lambda f: DP(SQ, SQ, fd_step=0.0))
    c.add(fc, "record_timings = 1", IP, "record_timings", lambda f: DP(SQ, SQ, record_timings=1))
    c.add(fc, "library a string", IP, "library", lambda f: DP(CUBE, CUBE, library="libdpcbf.so"))
    c.add(fc, "3D coplanar points", DG, "volume", lambda f: DP(SQUARE_3D, CUBE))
    c.add(fc, "3D octagonal prism (outline of 10 > n_max)", TM, "outline",
          lambda f: DP(OCTAGONAL_PRISM, CUBE))
    c.add(fc + ".evaluate", "2D heading_rate_a a string", IP, "heading_rate_a",
          lambda f: DP(SQ, SQ).evaluate(*OK2, heading_rate_a="fast"))

    d2 = "DirectionalProjectionCbf2D"
    c.add(d2, "shape_a non-convex", NC, "shape_a", lambda f: DP2(DART, SQ, f.schedule))
    c.add(d2, "shape_a NaN", NF, "shape_a", lambda f: DP2(NAN_TRI, SQ, f.schedule))
    c.add(d2, "shape_b strings", GE, "shape_b", lambda f: DP2(SQ, STRINGS, f.schedule))
    c.add(d2, "shape_b ragged", GE, "shape_b", lambda f: DP2(SQ, RAGGED, f.schedule))
    c.add(d2, "shape_b 9 vertices", TM, "shape_b", lambda f: DP2(SQ, NONAGON, f.schedule))
    c.add(d2, "alpha0 a float, not a schedule", IP, "alpha0", lambda f: DP2(SQ, SQ, 0.5))
    c.add(d2, "smoothing = 0", IP, "smoothing", lambda f: DP2(SQ, SQ, f.schedule, smoothing=0.0))
    c.add(d2, "library an array", IP, "library", lambda f: DP2(SQ, SQ, f.schedule, library=np.zeros(3)))

    e2 = d2 + ".evaluate"
    c.add(e2, "pos_a of length 3", IP, "pos_a", _ev2(0, [0.0, 0.0, 0.0]))
    c.add(e2, "pos_a of length 1", IP, "pos_a", _ev2(0, [0.0]))
    c.add(e2, "pos_a a scalar", IP, "pos_a", _ev2(0, 0.0))
    c.add(e2, "heading_a a (1,) array", IP, "heading_a", _ev2(1, np.zeros(1)))
    c.add(e2, "heading_a a string", IP, "heading_a", _ev2(1, "0"))
    c.add(e2, "vel_a strings", IP, "vel_a", _ev2(2, ["1", "0"]))
    c.add(e2, "heading_b complex", IP, "heading_b", _ev2(4, 1j))
    c.add(e2, "vel_b NaN", NF, "NaN", _ev2(5, [math.nan, 0.0]))
    c.add(e2, "pos_b inf", NF, "NaN", _ev2(3, [math.inf, 0.0]))
    c.add(e2, "v_B - v_A overflows", NF, "NaN or inf",
          lambda f: f.cbf2d.evaluate([0, 0], 0.0, [-1e308, 0], [5, 0], 0.0, [1e308, 0]))
    c.add(e2, "poses 1e300 m apart (alpha0_dot NaN)", NF, "too large",
          lambda f: f.cbf2d.evaluate([0, 1e300], 0.0, [2e8, 0.0], [1e300, 1e300], 0.0, [0.0, 0.0]))
    c.add(e2, "heading_rate_a inf", NF, "NaN", _ev2(0, [0.0, 0.0], heading_rate_a=math.inf))
    c.add(e2, "heading_rate_b a list", IP, "heading_rate_b", _ev2(0, [0.0, 0.0], heading_rate_b=[1.0]))

    d3 = "DirectionalProjectionCbf3D"
    c.add(d3, "shape_a an array, not a ConvexPolytope", IP, "shape_a",
          lambda f: DP3(np.array(CUBE), f.box, 20.0, f.schedule))
    c.add(d3, "shape_b octagonal prism (outline > n_max)", TM, "shape_b",
          lambda f: DP3(f.box, rt.ConvexPolytope.from_points(OCTAGONAL_PRISM), 20.0, f.schedule))
    for name, v in (("kappa", 0.0), ("kappa", 1e-320), ("kappa", 1e12), ("kappa", math.inf), ("max_iter", 0),
                    ("max_iter", 1.5), ("tol", 0.0), ("hull_tol", math.nan), ("warm_start", 1),
                    ("v_floor", -1.0), ("library", []), ("padding", "exact"), ("padding", 1)):
        c.add(d3, f"{name} = {v!r}", IP, name,
              lambda f, name=name, v=v: DP3(f.box, f.box, **{"kappa": 20.0, "alpha0": f.schedule, name: v}))

    e3 = d3 + ".evaluate"
    c.add(e3, "rot_a = 2 I (scaled)", IP, "rot_a", _ev3(1, 2 * I3))
    c.add(e3, "rot_a = -I (reflection)", IP, "rot_a", _ev3(1, -I3))
    c.add(e3, "rot_b sheared", IP, "rot_b", _ev3(4, [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]))
    c.add(e3, "rot_a of shape (3,)", IP, "rot_a", _ev3(1, [1.0, 0.0, 0.0]))
    c.add(e3, "rot_b of shape (2, 2)", IP, "rot_b", _ev3(4, np.eye(2)))
    c.add(e3, "pos_a a scalar", IP, "pos_a", _ev3(0, 5.0))
    c.add(e3, "pos_b of length 1", IP, "pos_b", _ev3(3, [5.0]))
    c.add(e3, "vel_a of length 2", IP, "vel_a", _ev3(2, [1.0, 0.0]))
    c.add(e3, "vel_b strings", IP, "vel_b", _ev3(5, ["a", "b", "c"]))
    c.add(e3, "pos_b NaN", NF, "NaN", _ev3(3, [math.nan, 0.0, 0.0]))
    c.add(e3, "v_B - v_A overflows", NF, "overflow",
          lambda f: f.cbf3d.evaluate(Z3, I3, [-1e308, 0, 0], [5, 0, 0], I3, [1e308, 0, 0]))
    c.add(e3, "omega_a of length 2", IP, "omega_a", _ev3(0, Z3, omega_a=[1.0, 0.0]))
    c.add(e3, "omega_a a string", IP, "omega_a", _ev3(0, Z3, omega_a="spin"))
    c.add(e3, "omega_b NaN", NF, "angular velocity", _ev3(0, Z3, omega_b=[math.nan, 0, 0]))

    lb, LB = "LatchedBarrier", rt.LatchedBarrier
    c.add(lb, "latched, barrier without gradients='always'", IP, "gradients='always'",
          lambda f: LB(DP(SQ, SQ), f.schedule, 0.5, 0.0))
    c.add(lb, "schedule a float", IP, "schedule", lambda f: LB(f.cbf2d, 1.0, 0.5, 0.0, mode="centroid"))
    c.add(lb, "schedule other than the barrier's alpha0", IP, "schedule",
          lambda f: LB(f.cbf2d, rt.Alpha0Schedule(tau=f.schedule.tau + 1.0, delta=f.schedule.delta), 0.5, 0.0,
                       mode="centroid"))
    c.add(lb, "release_cosine NaN", IP, "release_cosine",
          lambda f: LB(f.cbf2d, f.schedule, math.nan, 0.0, mode="centroid"))
    c.add(lb, "release_speed a string", IP, "release_speed",
          lambda f: LB(f.cbf2d, f.schedule, 0.5, "0", mode="centroid"))
    c.add(lb, "mode = 'always'", IP, "mode", lambda f: LB(f.cbf2d, f.schedule, 0.5, 0.0, mode="always"))
    c.add(lb + ".evaluate", "states as keywords", IP, "positional",
          lambda f: f.latch.evaluate(**dict(zip(STATE_NAMES, OK2, strict=True))))
    c.add(lb + ".evaluate", "pos_a of length 3", IP, "pos_a", lambda f: f.latch.evaluate([0, 0, 0], *OK2[1:]))
    return c
