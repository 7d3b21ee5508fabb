"""Issue 9 item 3: one-sided gradients of the 3D barrier at face-parallel directions (runtime.barriers.kinks).

- the geometry helpers: which planes are switching planes, and the tilted directions (speed kept, exact
  angle to each plane, every side combination);
- the barrier: within the window the record carries one gradient per side, each equal to the gradient of a
  direct evaluation at that tilted direction, and the two sides differ (the kink is real); outside the
  window, or with the option off, none; the main result and the warm start are untouched by the extra
  solves;
- Simulation 2's controller imposes one extra row per side.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.face_parallel import BLOCK, CUBE, cases, direction, state
from runtime import DirectionalProjectionCbf
from runtime.barriers.kinks import MAX_ANGLE, MAX_PLANES, switching_normals, tilted_velocities
from runtime.errors import InvalidParameterError
from runtime.geometry.rotation import exp_so3

ANGLE = 2e-3


def _cbf(kink_angle: float, padding: str = "weighted", warm_start: bool = False) -> DirectionalProjectionCbf:
    return DirectionalProjectionCbf(BLOCK, CUBE, kappa=100.0, tau=10.0, gradients="always", padding=padding,
                                    hull_tol=1e-8, warm_start=warm_start, tol=1e-13, kink_angle=kink_angle)


def test_switching_normals_finds_the_nearby_plane_once() -> None:
    eye = np.eye(3)
    v = np.array([-1.0, 1e-4, 0.3])  # 1e-4 rad off the y faces of both (aligned) boxes
    got = switching_normals(v, eye, BLOCK.normals, eye, CUBE.normals, math.sin(1e-3))
    assert len(got) == 1  # ±y of A and ±y of B are one plane
    assert abs(abs(got[0][1]) - 1.0) < 1e-12
    assert switching_normals(v, eye, BLOCK.normals, eye, CUBE.normals, math.sin(5e-5)) == []
    v_edge = np.array([-1.0, 1e-4, -2e-4])  # near the y and z planes: an edge direction
    two = switching_normals(v_edge, eye, BLOCK.normals, eye, CUBE.normals, math.sin(1e-3))
    assert len(two) == 2 <= MAX_PLANES
    assert abs(two[0] @ v_edge) <= abs(two[1] @ v_edge)  # closest first


@pytest.mark.parametrize("m", [1, 2])
def test_tilted_velocities_keep_the_speed_and_sit_at_the_angle(m: int) -> None:
    rot = exp_so3(np.array([0.2, -0.4, 0.1]))
    normals = [rot[:, 1], rot[:, 2]][:m]
    v = 0.7 * (rot[:, 0] + 3e-4 * rot[:, 1] - 1e-4 * rot[:, 2])
    out = tilted_velocities(v, normals, 0.01)
    assert len(out) == 2**m
    signs = set()
    for vs in out:
        assert math.isclose(float(np.linalg.norm(vs)), float(np.linalg.norm(v)), rel_tol=1e-12)
        sines = [float(n @ vs) / float(np.linalg.norm(vs)) for n in normals]
        for s in sines:  # orthogonal planes: exactly the angle off each
            assert math.isclose(abs(math.asin(s)), 0.01, rel_tol=1e-9)
        signs.add(tuple(np.sign(sines)))
    assert len(signs) == 2**m  # every combination of sides


@pytest.mark.parametrize("case", cases(), ids=lambda c: c.name)
@pytest.mark.parametrize("theta", [0.0, 0.5 * ANGLE, -0.9 * ANGLE])
def test_one_sided_gradients_are_those_of_either_side(case, theta: float) -> None:
    cbf = _cbf(ANGLE)
    ev = cbf.evaluate(**state(case, theta))
    sides = [g[0].velocity for g in ev.one_sided]
    direct = [cbf.evaluate(**state(case, s * ANGLE)).grad_a.velocity for s in (1.0, -1.0)]
    assert len(sides) >= 2
    for want in direct:  # each side's direct gradient is one of the record's one-sided gradients
        err = min(float(np.abs(g - want).max()) for g in sides)
        assert err <= 1e-6 * max(1.0, float(np.abs(want).max())), (err, want)
    jump = float(np.abs(direct[0] - direct[1]).max())
    assert jump > 0.1 * float(np.abs(direct[0]).max())  # the slope does change across the plane


@pytest.mark.parametrize("case", cases()[:2], ids=lambda c: c.name)
def test_no_one_sided_gradients_outside_the_window_or_when_off(case) -> None:
    assert _cbf(ANGLE).evaluate(**state(case, 3 * ANGLE)).one_sided == ()
    assert _cbf(0.0).evaluate(**state(case, 0.0)).one_sided == ()


@pytest.mark.parametrize("padding", ["weighted", "uniform"])
def test_the_main_result_and_warm_start_are_unchanged(padding: str) -> None:
    """Same α*, gradients and iteration counts with and without the extra solves, along a warm sweep."""
    case = cases()[2]
    on, off = _cbf(ANGLE, padding, warm_start=True), _cbf(0.0, padding, warm_start=True)
    extra = 0
    for theta in np.linspace(-3 * ANGLE, 3 * ANGLE, 41):
        s = state(case, float(theta))
        a, b = on.evaluate(**s), off.evaluate(**s)
        extra += len(a.one_sided)
        assert a.alpha == b.alpha and a.h == b.h
        np.testing.assert_array_equal(a.grad_a.velocity, b.grad_a.velocity)
        np.testing.assert_array_equal(a.grad_b.position, b.grad_b.position)
        assert on.impl.last_iterations == off.impl.last_iterations
        assert on.impl.last_hull_sizes == off.impl.last_hull_sizes
    assert extra > 0


def test_side_record_carries_the_main_values() -> None:
    ev = _cbf(ANGLE).evaluate(**state(cases()[0], 0.0))
    s = ev.side(1)
    assert (s.h, s.alpha0_dot, s.active) == (ev.h, ev.alpha0_dot, ev.active)
    assert s.grad_a is ev.one_sided[1][0] and s.one_sided == ()


@pytest.mark.parametrize("bad", [-1e-3, MAX_ANGLE * 1.01, math.nan, math.inf, "0.01", True])
def test_bad_kink_angle_is_a_typed_error(bad) -> None:
    with pytest.raises(InvalidParameterError, match="kink_angle"):
        _cbf(bad)


def test_direction_helper_is_on_the_plane_at_zero() -> None:
    case = cases()[0]
    n = BLOCK.normals[case.face]
    assert abs(float(direction(case, 0.0) @ n)) < 1e-15


def test_nearly_parallel_planes_count_as_one() -> None:
    """Two faces 1e-3 rad apart (within 4× a 2e-3 window) are one switching plane: no ill-posed tilt."""
    eye, tilt = np.eye(3), exp_so3(np.array([1e-3, 0.0, 0.0]))
    v = np.array([-1.0, 1e-5, 0.3])
    got = switching_normals(v, eye, BLOCK.normals, tilt, CUBE.normals, math.sin(ANGLE))
    assert len(got) == 1
    tilted = tilted_velocities(v, got, ANGLE)
    assert len(tilted) == 2 and np.isfinite(np.array(tilted)).all()


@pytest.mark.slow
@pytest.mark.parametrize("kink_angle", [0.0, MAX_ANGLE])
def test_simulation2_imposes_one_row_per_side(kink_angle: float, monkeypatch) -> None:
    """With the window on, some steps pass the QP more rows than imposed pairs (at most 2^MAX_PLANES more
    per pair), and a retry has exactly the pairs' rows; with it off, one row per imposed pair, no retry."""
    from runtime.control import CbfQpController
    from runtime.robots.franka import FrankaModel
    from sims.config import build, merge, read_scenario
    from sims.franka.controller import Controller
    from sims.franka.scenario import DEFAULT_SCENARIO, Scenario
    from sims.franka.simulate import simulate

    data = merge(read_scenario(DEFAULT_SCENARIO), {"duration": 1.3, "cbf": {"kink_angle": kink_angle}})
    sc = build(Scenario, data, file="<kinks>")
    calls: list[list[int]] = []  # rows passed to each QP solve, grouped by control step
    solve, step = CbfQpController.solve, Controller.step

    def spy_solve(self, u_ref, h, lf, lg, active, **kw):
        calls[-1].append(len(h))
        return solve(self, u_ref, h, lf, lg, active, **kw)

    def spy_step(self, *args, **kw):
        calls.append([])
        return step(self, *args, **kw)

    monkeypatch.setattr(CbfQpController, "solve", spy_solve)
    monkeypatch.setattr(Controller, "step", spy_step)
    r = simulate(sc, model=FrankaModel())
    imposed = r.active.sum(axis=1)
    assert len(calls) == len(imposed) and imposed.max() > 0
    if kink_angle == 0.0:
        assert calls == [[int(m)] for m in imposed]
        return
    more = 0
    for c, m in zip(calls, imposed, strict=True):
        assert m <= c[0] <= m * (1 + 2**MAX_PLANES)
        assert c[1:] in ([], [m])  # the retry without the kink rows
        more += c[0] > m
    assert more > 0
