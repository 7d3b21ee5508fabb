"""Issue 10 for the barriers: v_rel = 0 (4), huge or tiny |v_rel| (5), threads (1), typed errors."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from runtime import DirectionalProjectionCbf, LatchedBarrier
from runtime.barriers.barrier import Alpha0Schedule, BodyRates, lie_derivatives
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
from runtime.barriers.reference2d import ReferenceCbf2D
from runtime.control import CbfQpController
from runtime.errors import InvalidParameterError
from runtime.geometry.polygon2d import rectangle
from runtime.geometry.polytope import ConvexPolytope

BOX = rectangle(3.0, 2.0)
TRI = np.array([[-1.0, -0.8], [1.4, -0.2], [-0.3, 1.1]])
SCHEDULE = Alpha0Schedule(tau=0.3, delta=0.05)
BLOCK, CUBE = ConvexPolytope.box(0.16, 0.08, 0.06), ConvexPolytope.box(0.12, 0.12, 0.12)
SCHEDULE3 = Alpha0Schedule(tau=5.0, delta=0.15)
EYE = np.eye(3)


def _rows_2d(ev, vel_a, vel_b) -> tuple[float, np.ndarray]:
    """L_f h, L_g h for a double integrator A (u = its acceleration) and a constant-velocity B."""
    drift_a = BodyRates(np.asarray(vel_a, float), np.zeros(1), np.zeros(2))
    drift_b = BodyRates(np.asarray(vel_b, float), np.zeros(1), np.zeros(2))
    return lie_derivatives(ev, drift_a, drift_b, BodyRates(np.zeros((2, 2)), np.zeros((1, 2)), np.eye(2)))


# --- item 4: v_rel = 0 --------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["2d", "reference", "3d"])
def test_v_rel_zero_convention(kind) -> None:
    """One convention for 2D, its reference and 3D: at rest relative to each other h = α = +inf, no gradients,
    inactive; the 2D barrier used to report α = 0, h < 0 for rectangles 10 m apart."""
    if kind == "3d":
        cbf = DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3)
        ev = cbf.evaluate(np.zeros(3), EYE, np.ones(3), np.array([10.0, 0, 0]), EYE, np.ones(3))
    else:
        cls = DirectionalProjectionCbf2D if kind == "2d" else ReferenceCbf2D
        ev = cls(BOX, BOX, SCHEDULE).evaluate(
            np.zeros(2), 0.0, np.ones(2), np.array([10.0, 0.0]), 0.0, np.ones(2)
        )
    assert ev.alpha == math.inf and ev.h == math.inf and not ev.active
    assert ev.d_min == pytest.approx(10.0 - (0.16 + 0.12) / 2 if kind == "3d" else 7.0)
    for g in (ev.grad_a, ev.grad_b):
        assert not any(np.any(getattr(g, f)) for f in ("position", "orientation", "velocity"))


def test_convoy_through_the_latch_never_gives_an_unsatisfiable_row() -> None:
    """Issue 10.4: a convoy 3.1 m apart (0.1 m gap) first closing in, then at v_rel = 0, through the latched
    trigger: every imposed row has finite h and a nonzero L_g h, and the QP never reports infeasible."""
    cbf = DirectionalProjectionCbf2D(BOX, BOX, SCHEDULE, 0.05, gradients="always")
    latch = LatchedBarrier(cbf, SCHEDULE, release_cosine=0.3, release_speed=0.01)
    qp = CbfQpController([-2.0, -2.0], [2.0, 2.0], gamma=1.0)
    imposed = 0
    for k in range(40):
        va = np.array([1.0, 0.0]) if k < 10 else np.array([0.6, 0.0])  # A catches up, then keeps pace
        vb = np.array([0.6, 0.0])
        pa, pb = np.array([0.0, 0.0]), np.array([3.1 + 0.02 * max(10 - k, 0), 0.5])
        ev = latch.evaluate(pa, 0.0, va, pb, 0.0, vb)
        lf, lg = _rows_2d(ev, va, vb)
        if ev.active:
            imposed += 1
            assert math.isfinite(ev.h) and np.any(lg != 0), k
        sol = qp.solve(
            [0.5, 0.0],
            [ev.h if ev.active else 1.0],
            [lf if ev.active else 0.0],
            [lg if ev.active else np.zeros(2)],
            [ev.active],
        )
        assert sol.status != "infeasible" and np.all(np.isfinite(sol.u)), (k, sol.status)
    assert imposed >= 10 and not latch.imposed  # imposed while closing in, released at v_rel = 0


def test_latch_accepts_the_facade_with_always_gradients() -> None:
    """Typed-error line: LatchedBarrier used to reject the facade built with gradients="always"."""
    facade = DirectionalProjectionCbf(BOX, BOX, tau=0.3, gradients="always")
    latch = LatchedBarrier(facade, facade.alpha0, 0.3, 0.01)
    ev = latch.evaluate(np.zeros(2), 0.0, np.array([0.5, 0.0]), np.array([6.0, 0.5]), 0.0, np.zeros(2))
    assert ev.active
    with pytest.raises(InvalidParameterError, match="gradients='always'"):
        LatchedBarrier(DirectionalProjectionCbf(BOX, BOX, tau=0.3), facade.alpha0, 0.3, 0.01)


# --- item 5: scale before squaring --------------------------------------------------------------------------
@pytest.mark.parametrize("cls", [DirectionalProjectionCbf2D, ReferenceCbf2D])
def test_2d_huge_and_tiny_relative_speeds(cls) -> None:
    cbf = cls(BOX, TRI, SCHEDULE, 1e-100)
    d = np.array([-0.9, -0.3]) / np.linalg.norm([-0.9, -0.3])
    args = (np.zeros(2), 0.2, np.zeros(2), np.array([7.0, 2.0]), -0.4)
    unit = cbf.evaluate(*args, d)
    assert unit.active
    for speed in (1e-90, 1e-20, 2e9, 1e20, 2e155, 1e300):
        ev = cbf.evaluate(*args, speed * d)
        assert ev.active and ev.alpha == pytest.approx(unit.alpha, rel=1e-12), speed
        np.testing.assert_allclose(ev.grad_a.position, unit.grad_a.position, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(ev.grad_b.velocity * speed, unit.grad_b.velocity, rtol=1e-9, atol=1e-15)


def test_3d_huge_and_tiny_relative_speeds() -> None:
    """Issue 10.5: at |v_rel| = 1.3e154 the 3D barrier used the wrong plane (h = +3.39, not −0.25)."""
    cbf = DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3, v_floor=1e-100, warm_start=False)
    d = np.array([-1.0, 0.3, 0.1]) / np.linalg.norm([-1.0, 0.3, 0.1])
    rb = np.array([0.3, 0.02, 0.0])
    unit = cbf.evaluate(np.zeros(3), EYE, np.zeros(3), rb, EYE, d)
    assert unit.active
    for speed in (1e-90, 1e-20, 1e20, 1.3e154, 1e200, 1e300):
        ev = cbf.evaluate(np.zeros(3), EYE, np.zeros(3), rb, EYE, speed * d)
        assert ev.active and ev.alpha == pytest.approx(unit.alpha, rel=1e-9) and ev.h < 1e3, speed
        np.testing.assert_allclose(ev.grad_a.orientation, unit.grad_a.orientation, rtol=1e-7, atol=1e-12)
        np.testing.assert_allclose(ev.grad_b.velocity * speed, unit.grad_b.velocity, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("floor", [1e-320, 1e-200, 0.0, -1.0, math.nan, math.inf, "0.1", True])
def test_v_floor_out_of_range_is_a_typed_error(floor) -> None:
    for build in (
        lambda: DirectionalProjectionCbf2D(BOX, BOX, SCHEDULE, floor),
        lambda: DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3, v_floor=floor),
    ):
        with pytest.raises(InvalidParameterError, match="v_floor"):
            build()


# --- item 1: one object shared by threads -------------------------------------------------------------------
def _shared_object_matches_serial(cbf, states, key) -> None:
    serial = [key(cbf.evaluate(*s)) for s in states]
    results: dict[int, list] = {}

    def work(t: int) -> None:
        results[t] = [key(cbf.evaluate(*s)) for s in states]

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for t in range(4):
        assert results[t] == serial, t


def test_shared_2d_barrier_is_thread_safe() -> None:
    rng = np.random.default_rng(41)
    cbf = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE, gradients="always")
    states = [
        (
            rng.uniform(-2, 2, 2),
            rng.uniform(-3, 3),
            rng.uniform(-1, 1, 2),
            rng.uniform(-9, 9, 2),
            rng.uniform(-3, 3),
            rng.uniform(-1, 1, 2),
        )
        for _ in range(1500)
    ]
    _shared_object_matches_serial(
        cbf,
        states,
        lambda ev: (
            ev.h,
            ev.d_min,
            ev.alpha0_dot,
            ev.active,
            tuple(ev.grad_a.velocity),
            tuple(ev.grad_b.position),
        ),
    )


def test_shared_3d_barrier_is_thread_safe() -> None:
    rng = np.random.default_rng(42)
    cbf = DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3, warm_start=False)
    states = []
    for _ in range(400):
        q = rng.normal(size=4)
        w, x, y, z = q / np.linalg.norm(q)
        r = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        states.append((np.zeros(3), r, rng.normal(size=3), rng.normal(size=3) * 0.3, EYE, rng.normal(size=3)))
    _shared_object_matches_serial(
        cbf, states, lambda ev: (ev.h, ev.d_min, ev.active, tuple(ev.grad_a.orientation))
    )


# --- typed errors -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kappa", [0.0, -1.0, math.nan, math.inf, "20"])
def test_3d_kappa_typed_error(kappa) -> None:
    box = BLOCK.vertices
    with pytest.raises(InvalidParameterError, match="kappa"):
        DirectionalProjectionCbf(box, box, kappa=kappa)
    with pytest.raises(InvalidParameterError, match="kappa"):
        DirectionalProjectionCbf3D(BLOCK, CUBE, kappa, SCHEDULE3)


def test_2d_kappa_is_validated_too() -> None:
    with pytest.raises(InvalidParameterError, match="kappa"):
        DirectionalProjectionCbf(BOX, BOX, kappa=-5.0)


@pytest.mark.parametrize(
    "bad",
    [
        {"tau": 0.0},
        {"tau": -1.0},
        {"tau": math.nan},
        {"delta": -0.1},
        {"delta": math.inf},
        {"alpha0": 0.0},
        {"alpha0": math.nan},
        {"tau": "1"},
    ],
)
def test_tau_delta_alpha0_typed_errors(bad) -> None:
    name = next(iter(bad))
    with pytest.raises(InvalidParameterError, match=name):
        DirectionalProjectionCbf(BOX, BOX, **bad)
    with pytest.raises(InvalidParameterError, match=name):
        Alpha0Schedule(**({"constant": bad[name]} if name == "alpha0" else bad))


def test_unknown_option_typed_error() -> None:
    with pytest.raises(InvalidParameterError, match="fd_dt"):
        DirectionalProjectionCbf(BOX, BOX, fd_dt=1e-4)
    with pytest.raises(InvalidParameterError, match="smoothing"):
        DirectionalProjectionCbf(BLOCK.vertices, CUBE.vertices, smoothing=1e-3)
    for bad in (
        {"gradients": "sometimes"},
        {"alpha0_rate": "backward"},
        {"record_timings": 1},
        {"max_iter": 0},
        {"max_iter": 2**32 + 3},
        {"tol": math.nan},
        {"warm_start": "yes"},
    ):
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3, **bad)


@pytest.mark.parametrize("cls", [DirectionalProjectionCbf2D, ReferenceCbf2D])
def test_2d_state_shapes_typed_errors(cls) -> None:
    cbf = cls(BOX, BOX, SCHEDULE)
    z, p = np.zeros(2), np.array([6.0, 0.5])
    cases = {
        "pos_a": (np.zeros(3), 0.0, z, p, 0.0, z),
        "vel_b": (z, 0.0, z, p, 0.0, np.zeros(1)),
        "heading_a": (z, np.array([0.3]), z, p, 0.0, z),
        "pos_b": (z, 0.0, z, "ab", 0.0, z),
    }
    for name, args in cases.items():
        with pytest.raises(InvalidParameterError, match=name):
            cbf.evaluate(*args)


@pytest.mark.parametrize("rot", [2 * EYE, -EYE, np.diag([1.0, 1.0, -1.0]), EYE + 1e-3])
def test_3d_improper_rotation_typed_error(rot) -> None:
    cbf = DirectionalProjectionCbf3D(BLOCK, CUBE, 20.0, SCHEDULE3)
    rb = np.array([0.3, 0.0, 0.0])
    with pytest.raises(InvalidParameterError, match="rot_a"):
        cbf.evaluate(np.zeros(3), rot, np.zeros(3), rb, EYE, np.array([-1.0, 0.0, 0.0]))
    with pytest.raises(InvalidParameterError, match="rot_b"):
        cbf.evaluate(np.zeros(3), EYE, np.zeros(3), rb, rot, np.zeros(3))  # below the floor too
    with pytest.raises(InvalidParameterError, match="vel_a"):
        cbf.evaluate(np.zeros(3), EYE, np.zeros(2), rb, EYE, np.zeros(3))
