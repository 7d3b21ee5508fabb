"""Baselines (a) and (b) in 3D (issue 11): the bounding-sphere distance HOCBF and collision-cone CBF, their
gradients by finite differences, their Lie derivatives in the Simulation 2 controller against the realized
rate, and typed errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from runtime.barriers.barrier import BodyRates, lie_derivatives
from runtime.barriers.baselines.collision_cone3d import CollisionConeCbf3D
from runtime.barriers.baselines.distance_hocbf3d import DistanceHocbf3D
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.robots.franka import FrankaModel
from sims.franka.controller import Controller
from sims.franka.scenario import load_scenario
from sims.franka.world import PandaPlant

EYE = np.eye(3)


def _psi(b: DistanceHocbf3D | CollisionConeCbf3D, pa, va, pb, vb) -> float:
    return b.evaluate(pa, EYE, va, pb, EYE, vb).h


@pytest.mark.parametrize("kind", ["hocbf", "c3bf"])
@pytest.mark.parametrize("seed", range(20))
def test_value_and_gradient_by_finite_differences(seed: int, kind: str) -> None:
    rng = np.random.default_rng(seed)
    pa, pb = rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3)
    va, vb = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    d = pa - pb
    if kind == "hocbf":
        b: DistanceHocbf3D | CollisionConeCbf3D = DistanceHocbf3D(
            rng.uniform(0, 0.2), rng.uniform(0, 0.2), rng.uniform(0.5, 10), margin=0.01)
        assert isinstance(b, DistanceHocbf3D)
        h = np.linalg.norm(d) - b.radius
        expect = d @ (va - vb) / np.linalg.norm(d) + b.gamma1 * h
    else:
        b = CollisionConeCbf3D(rng.uniform(0, 0.2), rng.uniform(0, 0.2), margin=0.01)
        h = np.linalg.norm(d) - b.radius
        v = vb - va
        vn = np.sqrt(v @ v + b.smoothing**2) - b.smoothing
        expect = -d @ v + vn * np.sqrt(max(d @ d - b.radius**2, 0.0))
    ev = b.evaluate(pa, EYE, va, pb, EYE, vb)
    assert ev.h == pytest.approx(expect, rel=1e-12)
    assert ev.active and ev.d_min == pytest.approx(max(h, 0.0), abs=1e-15) and ev.alpha0 == 0.0
    eps = 1e-6
    for name, grad, x in (("pa", ev.grad_a.position, pa), ("va", ev.grad_a.velocity, va),
                          ("pb", ev.grad_b.position, pb), ("vb", ev.grad_b.velocity, vb)):
        fd = np.zeros(3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = eps
            args = {"pa": pa, "va": va, "pb": pb, "vb": vb}
            hi = _psi(b, **{**args, name: x + e})
            lo = _psi(b, **{**args, name: x - e})
            fd[k] = (hi - lo) / (2 * eps)
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6, err_msg=name)
    np.testing.assert_array_equal(ev.grad_a.orientation, np.zeros(3))


def test_lie_derivative_is_the_second_derivative_along_a_motion() -> None:
    """ψ̇ from lie_derivatives equals d/dt of ψ along a motion with accelerations (A driven by u)."""
    rng = np.random.default_rng(3)
    b = DistanceHocbf3D(0.1, 0.15, 2.0)
    pa, va, pb, vb = rng.normal(0, 0.5, 3), rng.normal(0, 1, 3), rng.normal(0, 0.5, 3), rng.normal(0, 1, 3)
    ab, a0, g = rng.normal(0, 1, 3), rng.normal(0, 1, 3), rng.normal(0, 1, (3, 2))
    u = rng.normal(0, 1, 2)
    z32 = np.zeros((3, 2))
    lf, lg = lie_derivatives(b.evaluate(pa, EYE, va, pb, EYE, vb), BodyRates(va, np.zeros(3), a0),
                             BodyRates(vb, np.zeros(3), ab), BodyRates(z32, z32, g))
    aa = a0 + g @ u

    def at(t: float) -> float:
        return _psi(b, pa + t * va + 0.5 * t * t * aa, va + t * aa, pb + t * vb + 0.5 * t * t * ab,
                    vb + t * ab)

    dt = 1e-6
    assert lf + lg @ u == pytest.approx((at(dt) - at(-dt)) / (2 * dt), rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("kw", [{"radius_a": -0.1}, {"radius_b": float("nan")}, {"gamma1": 0.0},
                                {"margin": -1.0}, {"gamma1": True}])
def test_bad_parameters_are_typed_errors(kw) -> None:
    args = {"radius_a": 0.1, "radius_b": 0.1, "gamma1": 1.0} | {k: v for k, v in kw.items() if k != "margin"}
    with pytest.raises(InvalidParameterError):
        DistanceHocbf3D(args["radius_a"], args["radius_b"], args["gamma1"], margin=kw.get("margin", 0.0))


@pytest.mark.parametrize("cls", [DistanceHocbf3D, CollisionConeCbf3D])
def test_bad_states_are_typed_errors(cls) -> None:
    b = cls(0.1, 0.1)
    z = np.zeros(3)
    with pytest.raises(InvalidParameterError, match="pos_a"):
        b.evaluate(np.zeros(2), EYE, z, z, EYE, z)
    with pytest.raises(NonFiniteInputError, match="vel_b"):
        b.evaluate(z, EYE, z, np.ones(3), EYE, [0.0, np.nan, 0.0])
    with pytest.raises(InvalidParameterError, match="vel_a"):
        b.evaluate(z, EYE, "abc", z, EYE, z)


def test_c3bf_bad_smoothing() -> None:
    with pytest.raises(InvalidParameterError, match="smoothing"):
        CollisionConeCbf3D(0.1, 0.1, smoothing=0.0)


@pytest.mark.parametrize("kind", ["distance_hocbf", "c3bf"])
def test_franka_rows_predict_the_barrier_rate(kind: str) -> None:
    """In the Simulation 2 controller (``barrier.kind`` = a baseline) L_f h + L_g h F equals the
    finite-difference rate of the record's h (ψ for the HOCBF) at the next step, for every body, with a
    moving obstacle."""
    shipped = load_scenario()
    sc = replace(shipped, barrier=replace(shipped.barrier, kind=kind),
                 obstacle=replace(shipped.obstacle, velocity=np.array([0.2, -0.1, 0.05])),
                 arm=replace(shipped.arm, prefilter_distance=10.0))
    model = FrankaModel()
    rng = np.random.default_rng(8)
    zero = np.zeros(7)
    ctrl, after = Controller(sc, model, use_cbf=False), Controller(sc, model, use_cbf=False)
    dt, checked = 1e-5, 0
    for _ in range(4):
        q, dq = sc.q0 + rng.normal(0, 0.15, 7), rng.normal(0, 0.6, 7)
        plant = PandaPlant(q)
        plant.dq = dq.copy()
        st = ctrl.step(q, dq, q, dq, zero, t=0.3)  # q_d, q̇_d at the state: no large feedback torque
        f = st.wrench_ref + np.r_[rng.normal(0, 5.0, 3), rng.normal(0, 0.5, 3)]  # [N], [N m]
        # unsaturated torques: the plant applies τ* exactly, so the rows' model holds
        assert not plant.step(st.terms.jac.T @ f + st.terms.null @ st.tau_nominal, dt)
        st2 = after.step(plant.q, plant.dq, plant.q, plant.dq, zero, t=0.3 + dt)
        for r0, r1 in zip(st.rows, st2.rows, strict=True):
            assert r0.active  # imposed at every step
            pred, real = r0.lf + r0.lg @ f, (r1.h - r0.h) / dt
            assert real == pytest.approx(pred, abs=1e-2 * (1 + abs(pred)))
            checked += 1
    assert checked == 4 * len(ctrl.pairs)
    assert ctrl._h_margin == 0.0  # the DP-CBF's tightening does not apply to the baseline


def test_scenario_section_barrier(tmp_path) -> None:
    import json

    from sims.config import ScenarioError
    from sims.franka.scenario import DEFAULT_SCENARIO

    assert load_scenario().barrier.kind == "dp"
    f = tmp_path / "s.json"
    f.write_text(json.dumps({"extends": str(DEFAULT_SCENARIO), "barrier": {"kind": "distance_hocbf",
                                                                           "gamma1": 2.0}}))
    sc = load_scenario(f)
    assert (sc.barrier.kind, sc.barrier.gamma1, sc.barrier.margin) == ("distance_hocbf", 2.0, 0.0)
    for bad in ({"kind": "hocbf"}, {"gamma1": 0.0}, {"spheres": 3}):
        f.write_text(json.dumps({"extends": str(DEFAULT_SCENARIO), "barrier": bad}))
        with pytest.raises(ScenarioError, match="barrier"):
            load_scenario(f)
