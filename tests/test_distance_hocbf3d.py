"""Baseline (a) in 3D (issue 11): the bounding-sphere distance HOCBF, its gradient by finite differences,
its Lie derivatives in the Simulation 2 controller against the realized ψ̇, and typed errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from runtime.barriers.barrier import BodyRates, lie_derivatives
from runtime.barriers.baselines.distance_hocbf3d import DistanceHocbf3D
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.robots.franka import FrankaModel
from sims.franka.controller import Controller
from sims.franka.scenario import load_scenario
from sims.franka.world import PandaPlant

EYE = np.eye(3)


def _psi(b: DistanceHocbf3D, pa, va, pb, vb) -> float:
    return b.evaluate(pa, EYE, va, pb, EYE, vb).h


@pytest.mark.parametrize("seed", range(20))
def test_value_and_gradient_by_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    b = DistanceHocbf3D(rng.uniform(0, 0.2), rng.uniform(0, 0.2), rng.uniform(0.5, 10), margin=0.01)
    pa, pb = rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3)
    va, vb = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    ev = b.evaluate(pa, EYE, va, pb, EYE, vb)
    d = pa - pb
    h = np.linalg.norm(d) - b.radius
    assert ev.h == pytest.approx(d @ (va - vb) / np.linalg.norm(d) + b.gamma1 * h, rel=1e-12)
    assert ev.active and ev.d_min == max(h, 0.0) and ev.alpha0 == 0.0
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


def test_bad_states_are_typed_errors() -> None:
    b = DistanceHocbf3D(0.1, 0.1)
    z = np.zeros(3)
    with pytest.raises(InvalidParameterError, match="pos_a"):
        b.evaluate(np.zeros(2), EYE, z, z, EYE, z)
    with pytest.raises(NonFiniteInputError, match="vel_b"):
        b.evaluate(z, EYE, z, np.ones(3), EYE, [0.0, np.nan, 0.0])
    with pytest.raises(InvalidParameterError, match="vel_a"):
        b.evaluate(z, EYE, "abc", z, EYE, z)


def test_franka_rows_predict_psidot() -> None:
    """In the Simulation 2 controller (``barrier.kind`` = distance_hocbf) L_f ψ + L_g ψ F equals the
    finite-difference ψ̇ of the next step, for every body, with a moving obstacle."""
    shipped = load_scenario()
    sc = replace(shipped, barrier=replace(shipped.barrier, kind="distance_hocbf"),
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
    for bad in ({"kind": "c3bf"}, {"gamma1": 0.0}, {"spheres": 3}):
        f.write_text(json.dumps({"extends": str(DEFAULT_SCENARIO), "barrier": bad}))
        with pytest.raises(ScenarioError, match="barrier"):
            load_scenario(f)
