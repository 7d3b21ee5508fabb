"""Baseline (c) of issue 11 in 3D (runtime/barriers/baselines/min_scaling_hocbf3d.py): ψ against its
definition, its gradients against finite differences in time, the Simulation 2 rows (with the ω̇ term)
against the realized rate of ψ for every body, the scenario key and the suite variant."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from runtime.barriers.baselines.min_scaling_hocbf3d import MinScalingHocbf3D, _turn
from runtime.geometry.polytope import ConvexPolytope
from runtime.robots.franka import FrankaModel
from sims.franka.controller import Controller
from sims.franka.scenario import DEFAULT_SCENARIO, load_scenario
from sims.franka.world import PandaPlant


def _state(seed: int):
    rng = np.random.default_rng(seed)
    a, b = ConvexPolytope.box(*rng.uniform(0.05, 0.3, 3)), ConvexPolytope.box(*rng.uniform(0.05, 0.3, 3))
    ra = Rotation.random(random_state=seed).as_matrix()
    rb = Rotation.random(random_state=seed + 1000).as_matrix()
    x = (rng.normal(0, 0.3, 3), ra, rng.normal(0, 1, 3), rng.normal(0, 0.3, 3), rb, rng.normal(0, 1, 3))
    return a, b, x, rng.normal(0, 1, 3)


@pytest.mark.parametrize("seed", range(10))
def test_psi_and_its_rate_along_a_motion(seed: int) -> None:
    """ψ = ⟨g, q̇⟩ + γ1 (α̃ − α0); along p(t) = p + v t + ½ a t², R(t) = exp([ω t + ½ ω̇ t²]×) R, the record
    predicts dψ/dt = ⟨∂ψ/∂pose, q̇⟩ + ⟨g_p, a⟩ + ⟨omega_gradient_a, ω̇⟩ (central difference in t)."""
    a, b, (pa, ra, va, pb, rb, vb), wa = _state(seed)
    rng = np.random.default_rng(50 + seed)
    acc_a, acc_b, dwa = rng.normal(0, 1, 3), rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    bar = MinScalingHocbf3D(a, b, 3.0)
    ev = bar.evaluate(pa, ra, va, pb, rb, vb, omega_a=wa)
    alpha, g = bar.scaling(pa, ra, pb, rb)
    assert ev.h == pytest.approx(g @ np.r_[va, wa, vb, np.zeros(3)] + 3.0 * (alpha - 1.02), abs=1e-9)
    assert np.allclose(ev.omega_gradient_a, g[3:6])
    assert {f.name for f in dataclasses.fields(ev)} <= set(vars(ev))  # built without __init__: complete
    assert dataclasses.replace(ev, active=True).omega_gradient_a is ev.omega_gradient_a  # the latch's copy

    def psi(t: float) -> float:
        r = _turn(ra, wa * t + 0.5 * dwa * t * t)
        return bar.evaluate(pa + va * t + 0.5 * acc_a * t * t, r, va + acc_a * t,
                            pb + vb * t + 0.5 * acc_b * t * t, rb, vb + acc_b * t, omega_a=wa + dwa * t).h

    dt = 1e-5
    real = (psi(dt) - psi(-dt)) / (2 * dt)
    ga, gb = ev.grad_a, ev.grad_b
    pred = (ga.position @ va + ga.orientation @ wa + ga.velocity @ acc_a + ev.omega_gradient_a @ dwa
            + gb.position @ vb + gb.velocity @ acc_b)
    assert real == pytest.approx(pred, abs=2e-3 * (1 + abs(pred)))


def _franka(kind: str = "min_scaling_hocbf"):
    shipped = load_scenario()
    return replace(shipped, barrier=replace(shipped.barrier, kind=kind),
                   obstacle=replace(shipped.obstacle, velocity=np.array([0.2, -0.1, 0.05])),
                   arm=replace(shipped.arm, prefilter_distance=10.0))


def test_franka_rows_predict_the_barrier_rate() -> None:
    """In the Simulation 2 controller L_f ψ + L_g ψ F (with the ⟨∂ψ/∂ω_b, ω̇_b⟩ term) equals the
    finite-difference rate of ψ at the next step, for every body, with a moving obstacle; without the ω̇
    term it does not."""
    sc = _franka()
    model = FrankaModel()
    rng = np.random.default_rng(8)
    zero = np.zeros(7)
    ctrl, after = Controller(sc, model, use_cbf=False), Controller(sc, model, use_cbf=False)
    dt, checked, omega_term = 1e-5, 0, []
    for _ in range(4):
        q, dq = sc.q0 + rng.normal(0, 0.15, 7), rng.normal(0, 0.6, 7)
        plant = PandaPlant(q)
        plant.dq = dq.copy()
        st = ctrl.step(q, dq, q, dq, zero, t=0.3)
        f = st.wrench_ref + np.r_[rng.normal(0, 5.0, 3), rng.normal(0, 0.5, 3)]  # [N], [N m]
        assert not plant.step(st.terms.jac.T @ f + st.terms.null @ st.tau_nominal, dt)  # unsaturated
        st2 = after.step(plant.q, plant.dq, plant.q, plant.dq, zero, t=0.3 + dt)
        kin = ctrl.arm.kinematics(st.terms, q, dq, list(range(len(ctrl.arm.bodies))))
        tau = st.terms.jac.T @ f + st.terms.null @ st.tau_nominal
        qdd = np.linalg.solve(st.terms.mass, tau - st.terms.nle)
        for p, (r0, r1) in enumerate(zip(st.rows, st2.rows, strict=True)):
            assert r0.active  # imposed at every step
            pred, real = r0.lf + r0.lg @ f, (r1.h - r0.h) / dt
            assert real == pytest.approx(pred, abs=1e-2 * (1 + abs(pred))), ctrl.pairs[p]
            i, j = ctrl.pair_index[p]
            k, o = kin[i], ctrl.obstacles[j].motion.state(0.3)
            fresh = MinScalingHocbf3D(ctrl.arm.bodies[i].shape, ctrl.obstacles[j].shape, sc.barrier.gamma1)
            ev = fresh.evaluate(k.pos, k.rot, k.vel, o.position, np.eye(3), o.velocity, omega_a=k.omega)
            assert ev.h == pytest.approx(r0.h, abs=1e-9)
            omega_term.append(abs(ev.omega_gradient_a @ (k.jac[3:] @ qdd + k.bias_angular)) / (1 + abs(pred)))
            checked += 1
    assert checked == 4 * len(ctrl.pairs)
    assert max(omega_term) > 0.1  # the ω̇ term is not negligible: the rows above need it
    assert ctrl._h_margin == 0.0


def test_scenario_key_and_suite_variant(tmp_path) -> None:
    from sims.config import ScenarioError
    from sims.franka.suite.task import variants

    f = tmp_path / "s.json"
    f.write_text(json.dumps({"extends": str(DEFAULT_SCENARIO),
                             "barrier": {"kind": "min_scaling_hocbf", "kappa": 10.0, "alpha0": 1.05}}))
    sc = load_scenario(f)
    assert (sc.barrier.kind, sc.barrier.kappa, sc.barrier.alpha0) == ("min_scaling_hocbf", 10.0, 1.05)
    ctrl = Controller(sc, FrankaModel(), use_cbf=False)
    bar = ctrl.barriers[0].barrier
    assert isinstance(bar, MinScalingHocbf3D) and (bar.kappa, bar.threshold) == (10.0, 1.05)
    for bad in ({"kind": "min_scaling"}, {"kappa": 0.0}, {"alpha0": 0.9}, {"kappa": 1e11}):
        f.write_text(json.dumps({"extends": str(DEFAULT_SCENARIO), "barrier": bad}))
        with pytest.raises(ScenarioError, match="barrier"):
            load_scenario(f)
    assert variants()["min_scaling_hocbf"].overrides == {"barrier": {"kind": "min_scaling_hocbf"}}
