"""The C pipeline of the 2D DP-CBF (codegen/csrc/dp2d.c) against its Python/NumPy reference
(runtime/barriers/reference2d.py,
runtime/geometry/distance2d.py): exact polygon distance, and whole evaluations (eqs. 36–38, 42) on thousands
of
random states and on the edge cases (overlap, touching, v_rel below the floor or zero, x_rel = 0, trigger
boundary)."""

from __future__ import annotations

import ctypes as C
import dataclasses
import math

import numpy as np
import pytest
from shapes import random_convex_polygon, random_pair

from runtime.barriers.barrier import Alpha0Schedule
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.reference2d import ReferenceCbf2D
from runtime.errors import GeneratedCodeStale, NonFiniteInputError
from runtime.geometry.distance2d import polygon_distance
from runtime.geometry.polygon2d import rectangle, world_vertices

BOX = rectangle(3.0, 2.0)
TRI = np.array([[-1.0, -0.8], [1.4, -0.2], [-0.3, 1.1]])
SCHEDULE = Alpha0Schedule(tau=0.8, delta=0.05)
FIELDS = ("h", "alpha", "alpha0", "alpha0_dot", "d_min")
RTOL = 1e-12


def c_distance(lib, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(6)
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    assert lib.driver("poly_distance2d")(a.ctypes.data, len(a), b.ctypes.data, len(b), out.ctypes.data) == 0
    return out


def test_polygon_distance_matches_numpy(lib) -> None:
    rng = np.random.default_rng(31)
    overlaps = 0
    for _ in range(3000):
        a, b = random_pair(rng)
        ref, got = polygon_distance(a, b), c_distance(lib, a, b)
        scale = 1.0 + np.abs(np.concatenate((a, b))).max()
        assert bool(got[5]) == ref.overlapping
        overlaps += ref.overlapping
        assert got[0] == pytest.approx(ref.distance, rel=RTOL, abs=1e-14 * scale)
        np.testing.assert_allclose(got[1:3], ref.point_a, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(got[3:5], ref.point_b, rtol=0, atol=1e-13 * scale)
    assert 300 < overlaps < 2700


def test_polygon_distance_touching_and_parallel_faces(lib) -> None:
    a = world_vertices(BOX, (0.0, 0.0), 0.0)
    for gap, overlapping in ((0.0, True), (-1e-9, True), (0.5, False), (1e-9, False)):
        b = world_vertices(BOX, (3.0 + gap, 0.7), 0.0)  # right face of A against left face of B
        ref, got = polygon_distance(a, b), c_distance(lib, a, b)
        assert bool(got[5]) == ref.overlapping == overlapping
        np.testing.assert_array_equal(got, [ref.distance, *ref.point_a, *ref.point_b, float(overlapping)])
    assert c_distance(lib, a, world_vertices(BOX, (4.0, 3.0), 0.0))[0] == pytest.approx(math.hypot(1, 1))
    status = lib.driver("poly_distance2d")(a.ctypes.data, 2, a.ctypes.data, 4, np.zeros(6).ctypes.data)
    assert status == lib.contract.status["DP2D_BAD_COUNT"]


def pair(shape_a, shape_b, **kw) -> tuple[DirectionalProjectionCbf2D, ReferenceCbf2D]:
    """The same barrier on the C pipeline and on the NumPy reference (both on the compiled seg2d)."""
    alpha0 = kw.pop("alpha0", SCHEDULE)
    return (DirectionalProjectionCbf2D(shape_a, shape_b, alpha0, **kw),
            ReferenceCbf2D(shape_a, shape_b, alpha0, **kw))


def assert_same(c_cbf, ref_cbf, s: dict, fd: bool = False) -> None:
    got, want = c_cbf.evaluate(**s), ref_cbf.evaluate(**s)
    assert isinstance(c_cbf, DirectionalProjectionCbf2D) and isinstance(ref_cbf, ReferenceCbf2D)
    assert got.active == want.active, s
    for f in FIELDS:
        g, w = getattr(got, f), getattr(want, f)
        # α̇0 of eq. 38 divides a rounding-level difference of d_min by fd_step; the analytic α̇0 divides the
        # witness vector (rounding ~1e-16 m) by d_min.
        atol = 1e-14 * (1.0 + 1.0 / max(want.d_min, 1e-3))
        if fd and f == "alpha0_dot":
            atol = 1e-15 / c_cbf.fd_step
        if w == math.inf:  # below the speed floor (runtime.barriers.base)
            assert g == w, (f, s)
            continue
        assert g == pytest.approx(w, rel=RTOL, abs=atol), (f, s)
    for gg, gw in ((got.grad_a, want.grad_a), (got.grad_b, want.grad_b)):
        for part in ("position", "orientation", "velocity"):
            np.testing.assert_allclose(getattr(gg, part), getattr(gw, part), rtol=RTOL, atol=1e-13)


def random_state(rng: np.random.Generator, spread: float = 9.0) -> dict:
    pi = np.pi
    return {"pos_a": rng.uniform(-2, 2, 2), "heading_a": rng.uniform(-pi, pi), "vel_a": rng.uniform(-1, 1, 2),
            "pos_b": rng.uniform(-spread, spread, 2), "heading_b": rng.uniform(-pi, pi),
            "vel_b": rng.uniform(-1, 1, 2), "heading_rate_a": rng.normal(), "heading_rate_b": rng.normal()}


@pytest.mark.parametrize("alpha0", [SCHEDULE, Alpha0Schedule(constant=1.2)], ids=["eq37", "constant"])
@pytest.mark.parametrize("rate", ["analytic", "finite_difference"])
def test_random_states_match_reference(alpha0, rate) -> None:
    rng = np.random.default_rng(32)
    shapes = [BOX, TRI] + [random_convex_polygon(rng, n, rng.uniform(0.5, 2.0)) for n in range(3, 9)]
    seen = {"active": 0, "overlap": 0, "slow": 0}
    for trial in range(2500):
        if trial % 250 == 0:
            sa, sb = shapes[rng.integers(len(shapes))], shapes[rng.integers(len(shapes))]
            c_cbf, ref_cbf = pair(sa, sb, alpha0=alpha0, alpha0_rate=rate, v_floor=0.3)
        s = random_state(rng, spread=[9.0, 3.0][trial % 2])  # half of them close: overlaps
        assert_same(c_cbf, ref_cbf, s, fd=rate == "finite_difference")
        ev = c_cbf.evaluate(**s)
        seen["active"] += ev.active
        seen["overlap"] += ev.d_min == 0.0
        seen["slow"] += np.linalg.norm(s["vel_b"] - s["vel_a"]) < 0.3  # below the floor
    assert min(seen.values()) > 100, seen


def test_edge_cases_match_reference() -> None:
    c_cbf, ref_cbf = pair(BOX, BOX, v_floor=0.05)
    z, ex = np.zeros(2), np.array([1.0, 0.0])
    base = {"pos_a": z, "heading_a": 0.0, "heading_b": 0.0, "heading_rate_a": 0.4, "heading_rate_b": -0.2}
    cases = {
        "touching faces": {"pos_b": np.array([3.0, 0.5]), "vel_a": np.array([0.3, 0.0]), "vel_b": z},
        "parallel gap": {"pos_b": np.array([3.5, 0.5]), "vel_a": np.array([0.3, 0.0]), "vel_b": z},
        "overlap": {"pos_b": np.array([1.0, 0.2]), "vel_a": np.array([0.3, 0.1]), "vel_b": z},
        "same centre": {"pos_b": z, "vel_a": np.array([0.3, 0.1]), "vel_b": z},
        "same centre, v_rel = 0": {"pos_b": z, "vel_a": np.ones(2), "vel_b": np.ones(2)},
        "v_rel = 0": {"pos_b": np.array([7.0, 2.0]), "vel_a": np.ones(2), "vel_b": np.ones(2)},
        "below floor": {"pos_b": np.array([7.0, 2.0]), "vel_a": z, "vel_b": np.array([-0.03, -0.01])},
        "tiny v_rel": {"pos_b": np.array([7.0, 2.0]), "vel_a": np.array([1e-200, 0.0]), "vel_b": z},
        "at floor": {"pos_b": np.array([7.0, 0.0]), "vel_a": z, "vel_b": np.array([-0.05, 0.0])},
        "v_rel ⟂ x_rel": {"pos_b": np.array([8.0, 1.0]), "vel_a": z, "vel_b": np.array([-1.0, 8.0]) / 8},
        "receding": {"pos_b": np.array([8.0, 1.0]), "vel_a": np.array([-0.5, 0.0]), "vel_b": z},
        "head-on": {"pos_b": np.array([8.0, 0.0]), "vel_a": 0.5 * ex, "vel_b": -0.5 * ex},
    }
    for name, case in cases.items():
        s = {**base, **case}
        assert_same(c_cbf, ref_cbf, s)
        ev = c_cbf.evaluate(**s)
        finite = [f for f in FIELDS if math.isfinite(getattr(ev, f))]
        assert finite == list(FIELDS) or (finite == ["alpha0", "alpha0_dot", "d_min"] and not ev.active), name
    ev = {name: c_cbf.evaluate(**base, **case) for name, case in cases.items()}
    assert ev["touching faces"].d_min == 0.0 and ev["parallel gap"].d_min == pytest.approx(0.5, abs=1e-15)
    assert ev["at floor"].active and ev["v_rel ⟂ x_rel"].active and ev["head-on"].active
    for name in ("below floor", "tiny v_rel", "v_rel = 0", "same centre, v_rel = 0", "receding"):
        assert not ev[name].active and not np.any(ev[name].grad_a.velocity), name


def test_c_pipeline_errors(lib) -> None:
    cbf = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE)
    z = np.zeros(2)
    with pytest.raises(NonFiniteInputError) as err:
        cbf.evaluate(z, 0.0, np.array([np.nan, 0.0]), np.ones(2), 0.0, z)
    assert math.isnan(err.value.context["vel_a"][0])
    with pytest.raises(NonFiniteInputError):
        cbf.evaluate(z, 0.0, z, np.ones(2), 0.0, z, heading_rate_b=math.inf)
    cbf._args.rate_mode = 7  # a corrupted struct is reported, not evaluated
    with pytest.raises(GeneratedCodeStale):
        cbf.evaluate(z, 0.0, z, np.full(2, 5.0), 0.0, z)
    # a struct layout that differs from the library is caught when the library loads: tests/test_contract.py


def test_struct_from_the_manifest_matches_the_library(lib) -> None:
    cbf = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE)
    assert type(cbf._args) is lib.contract.struct("dp2d_args")
    assert lib.driver("dp2d_args_size")() == C.sizeof(type(cbf._args))


def test_c_records_are_complete_and_independent() -> None:
    """The C path builds its records without __init__: every field is there, and no buffer is shared."""
    cbf = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE)
    s = {"pos_a": np.zeros(2), "heading_a": 0.3, "vel_a": np.array([0.6, 0.1]), "pos_b": np.array([6.0, 1.0]),
         "heading_b": 0.2, "vel_b": np.array([-0.2, 0.0])}
    first = cbf.evaluate(**s)
    kept = np.concatenate([first.grad_a.position, first.grad_a.orientation, first.grad_a.velocity])
    second = cbf.evaluate(**{**s, "vel_a": np.array([0.2, 0.9])})
    assert first.active and second.active
    np.testing.assert_array_equal(np.concatenate([first.grad_a.position, first.grad_a.orientation,
                                                  first.grad_a.velocity]), kept)
    assert not np.array_equal(first.grad_a.velocity, second.grad_a.velocity)
    for rec in (first, first.grad_a, first.grad_b):
        assert {f.name for f in dataclasses.fields(rec)} <= set(vars(rec))
    assert dataclasses.replace(first, h=2.0).h == 2.0 and "CbfEvaluation(" in repr(first)
    assert first.grad_a.position.shape == (2,) and first.grad_b.orientation.shape == (1,)
    assert isinstance(first.h, float) and isinstance(first.active, bool)
