"""Simulation 2 (section VI-B) on the shipped scenario: coal referee, safety evidence with and without the
CBF, the trigger latch and its finite-difference gradient, the plant, regression of metrics.json, the CLI."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from runtime.barriers.barrier import Alpha0Schedule
from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
from runtime.barriers.trigger import distance_rate, extended_trigger
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3
from runtime.robots.franka import FrankaModel
from sims.franka.__main__ import main
from sims.franka.metrics import compute_metrics, recovery_mask
from sims.franka.reference import joint_reference
from sims.franka.scenario import load_scenario
from sims.franka.simulate import simulate
from sims.franka.world import PandaPlant, Referee
from sims.run_metrics import H_TOL, activations

# Regression values of the shipped scenario (sims/franka/scenario.json). The closed loop is sensitive to
# round-off once the block slides along the cube (hull switches of the projections): perturbing q0 by 1e-6 rad
# moved min_distance within 0.0278–0.0286 m, the second recovery within 0.42–0.45 s and the saturated steps
# within 0–3 (8 runs). The tolerances cover that spread, not behaviour changes.
EXPECTED_CBF = {"min_distance": 0.0278, "tracking_rms": 0.0966, "recoveries_s": (0.574, 0.429)}
EXPECTED_NOCBF = {"min_distance": -0.0831, "tracking_rms": 1.5e-5}
DIST_TOL, RMS_TOL, T_TOL = 2e-3, 5e-3, 0.05


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


@pytest.fixture(scope="module")
def model():
    return FrankaModel()


@pytest.fixture(scope="module")
def reference(scenario, model):
    return joint_reference(scenario, model)


@pytest.fixture(scope="module")
def with_cbf(scenario, model, reference):
    return simulate(scenario, use_cbf=True, model=model, reference=reference)


@pytest.fixture(scope="module")
def without_cbf(scenario, model, reference):
    return simulate(scenario, use_cbf=False, model=model, reference=reference)


def test_cbf_run_has_no_contact(with_cbf) -> None:
    assert np.all(with_cbf.distance > 0.02)  # referee, every sample [m]
    assert np.all(with_cbf.d_min > 0.02)  # the barrier's own GJK agrees
    np.testing.assert_allclose(with_cbf.d_min, with_cbf.distance[:-1], atol=1e-9)


def test_nominal_controller_collides(without_cbf) -> None:
    contact = without_cbf.distance <= 0.0
    assert contact.any() and without_cbf.distance.min() < -0.05
    assert np.all(without_cbf.d_min[contact[:-1]] == 0.0)


def test_h_nonnegative_where_imposed_except_recoveries(scenario, with_cbf) -> None:
    r = with_cbf
    act = r.active
    assert act.sum() > 1500
    rec = recovery_mask(r.h, act)
    assert r.h[act & ~rec].min() >= -H_TOL
    # Two activations start with h < 0 (metrics.json: negative_activations): at the first one the block is
    # still slow and 9 cm from the cube, α0(d) = 0.91 > α* = 0.76; the second follows a release of the latch.
    # Both recover (h ≥ 0 again) within 0.6 s while the constraint stays imposed.
    neg = activations(r.t[:-1], r.h, act)
    assert len(neg) == 2
    assert neg[0]["t_start"] < 0.2
    for a in neg:
        assert a["recovered_after_s"] is not None and a["recovered_after_s"] < 0.6
    assert set(r.status) <= {"optimal", "reference_feasible"}
    assert r.violation.max() < 1e-2


def test_cbf_changes_the_wrench_only_where_imposed(with_cbf) -> None:
    free = ~with_cbf.active & ~with_cbf.fading
    np.testing.assert_allclose(with_cbf.wrench[free], with_cbf.wrench_ref[free], atol=2e-3)
    moved = np.abs(with_cbf.wrench - with_cbf.wrench_ref).max(axis=1) > 0.1
    assert moved.sum() > 500 and np.all((with_cbf.active | with_cbf.fading)[moved])
    # τ* = Jᵀ F* + N τ reproduces τ where F* = F_ref (eq. 45 with the dynamically consistent projector).
    same = np.abs(with_cbf.wrench - with_cbf.wrench_ref).max(axis=1) == 0.0
    np.testing.assert_allclose(with_cbf.tau[same], with_cbf.tau_nominal[same], atol=1e-9)


def test_without_cbf_the_arc_is_tracked(without_cbf) -> None:
    err = np.linalg.norm(without_cbf.block_pos - without_cbf.x_ref, axis=1)
    assert err.max() < 1e-4
    np.testing.assert_array_equal(without_cbf.tau, without_cbf.tau_nominal)


def test_metrics_regression(scenario, with_cbf, without_cbf) -> None:
    m = compute_metrics(scenario, with_cbf)
    assert m["collided"] is False and m["qp_failures"] == 0 and m["steps"] == 4000
    assert m["min_distance"]["cube"] == pytest.approx(EXPECTED_CBF["min_distance"], abs=DIST_TOL)
    assert m["collisions"] == 0 and m["min_h"]["cube"] < 0  # the first activation starts below 0
    assert m["tracking_rms"] == pytest.approx(EXPECTED_CBF["tracking_rms"], abs=RMS_TOL)
    assert m["min_h_after_recovery"] >= -H_TOL
    rec = [a["recovered_after_s"] for a in m["negative_activations"]]
    assert rec == pytest.approx(list(EXPECTED_CBF["recoveries_s"]), abs=T_TOL)
    assert m["final_tracking_error"] < 1e-3
    assert m["saturated_steps"] <= 5  # single-step spikes of the commanded τ*, clipped by the plant
    for part in ("barrier", "qp", "model", "total"):
        assert m["timing_us"][part]["p50"] > 0
    n = compute_metrics(scenario, without_cbf)
    assert n["collided"] is True and n["contact_steps"] > 100
    assert n["min_distance"]["cube"] == pytest.approx(EXPECTED_NOCBF["min_distance"], abs=DIST_TOL)
    assert n["collisions"] == 1
    assert n["tracking_rms"] < 10 * EXPECTED_NOCBF["tracking_rms"]
    assert n["statuses"] == {"nominal": 4000} and n["saturated_steps"] == 0


def test_without_the_alpha0_margin_the_block_touches(scenario, model, reference) -> None:
    """δ = ln(6)/κ (eq. 22 offset only) instead of the shipped margin δ = 0.5: the referee sees contact."""
    sc = replace(scenario, cbf=replace(scenario.cbf, delta=None))  # the default δ = lse_offset(6, κ)
    assert sc.alpha0 == Alpha0Schedule(tau=scenario.alpha0.tau, delta=math.log(6) / scenario.cbf.kappa)
    r = simulate(sc, use_cbf=True, model=model, reference=reference)
    assert r.distance.min() <= 0.0


def _fd_gradient_a(cbf, pa, ra, va, w, pb, vb) -> np.ndarray:
    """∂α*/∂(r_A, ω_A, v_A) by central differences; rotations perturbed in W, R ← exp([±s e_i]×) R."""
    def alpha(p, r, v) -> float:
        return cbf.evaluate(p, r, v, pb, np.eye(3), vb, omega_a=w).alpha

    s, hv, e = 1e-6, 1e-6 * float(np.linalg.norm(va - vb)), np.eye(3)
    g = np.zeros(9)
    for i in range(3):
        g[i] = (alpha(pa + s * e[i], ra, va) - alpha(pa - s * e[i], ra, va)) / (2 * s)
        g[3 + i] = (alpha(pa, exp_so3(s * e[i]) @ ra, va) - alpha(pa, exp_so3(-s * e[i]) @ ra, va)) / (2 * s)
        g[6 + i] = (alpha(pa, ra, va + hv * e[i]) - alpha(pa, ra, va - hv * e[i])) / (2 * hv)
    return g


def test_latch_gets_analytic_gradients_where_eq36_is_off(scenario) -> None:
    """With ``gradients="always"`` the barrier returns ∂α*/∂x where eq. 36 is off, matching central
    differences; that is what the latch imposes there."""
    a, b = ConvexPolytope.box(*scenario.block.size), ConvexPolytope.box(*scenario.obstacle.size)
    kappa, hull_tol = scenario.cbf.kappa, scenario.cbf.hull_tol
    cbf = DirectionalProjectionCbf3D(a, b, kappa, scenario.alpha0, hull_tol=hull_tol, gradients="always")
    plain = DirectionalProjectionCbf3D(a, b, kappa, scenario.alpha0, hull_tol=hull_tol)
    rng = np.random.default_rng(3)
    checked = {True: 0, False: 0}
    while min(checked.values()) < 3:
        pa = np.array([0.33, 0.06, 0.5]) + rng.normal(0, 0.02, 3)
        ra = exp_so3(rng.normal(0, 0.3, 3)) @ np.diag([1.0, -1.0, -1.0])
        va, w = rng.normal(0, 0.3, 3), rng.normal(0, 0.2, 3)
        pb, z = scenario.obstacle.position, np.zeros(3)
        ev = cbf.evaluate(pa, ra, va, pb, np.eye(3), z, omega_a=w)
        ref = plain.evaluate(pa, ra, va, pb, np.eye(3), z, omega_a=w)
        assert ev.active == ref.active and ev.alpha == pytest.approx(ref.alpha, rel=1e-9)
        if not ref.active:
            assert not np.any(ref.grad_a.position)  # the default keeps zero gradients when inactive
        g = np.concatenate([ev.grad_a.position, ev.grad_a.orientation, ev.grad_a.velocity])
        fd = _fd_gradient_a(cbf, pa, ra, va, w, pb, z)
        np.testing.assert_allclose(fd, g, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(g).max()))
        checked[bool(ev.active)] += 1


def test_latch_rules(scenario) -> None:
    a, b = ConvexPolytope.box(*scenario.block.size), ConvexPolytope.box(*scenario.obstacle.size)
    cbf = DirectionalProjectionCbf3D(a, b, scenario.cbf.kappa, scenario.alpha0)
    pb = scenario.obstacle.position
    # Moving past the cube's side, centroids separating: eq. 36 is off.
    z, eye = np.zeros(3), np.eye(3)
    ev = cbf.evaluate(pb + [0.15, 0.02, 0.0], eye, np.array([0.0, 0.2, 0.0]), pb, eye, z)
    assert not ev.active and math.isfinite(ev.alpha)
    kw = {"release_cosine": 0.3, "release_speed": 0.01}
    assert extended_trigger(ev, "latched", True, 0.1, 0.0, **kw)  # kept: cosine below the release value
    assert not extended_trigger(ev, "latched", True, 0.5, 0.02, **kw)  # released: leaving in both senses
    assert extended_trigger(ev, "latched", True, 0.5, 0.005, **kw)  # d_min not growing fast enough
    assert extended_trigger(ev, "latched", False, 0.5, -0.01, **kw)  # closing in: imposed
    assert not extended_trigger(ev, "latched", False, 0.1, 0.0, **kw)
    assert not extended_trigger(ev, "centroid", True, 0.1, -0.01, **kw)  # eq. 36 as printed
    slow = cbf.evaluate(pb + [0.15, 0.0, 0.0], eye, z, pb, eye, z)
    assert not extended_trigger(slow, "latched", True, 0.0, -0.01, **kw)  # no α* below the speed floor
    # ḋ_min recovered from α̇0: moving straight at the cube at 0.1 m/s.
    ev2 = cbf.evaluate(pb + [0.2, 0.0, 0.0], eye, np.array([-0.1, 0.0, 0.0]), pb, eye, z)
    assert distance_rate(ev2, scenario.alpha0) == pytest.approx(-0.1, rel=1e-9)


def test_plant_holds_still_under_gravity_compensation(scenario, model) -> None:
    plant = PandaPlant(scenario.q0)
    for _ in range(200):
        plant.step(model.dynamics(plant.q, plant.dq)[2], scenario.dt)
    assert np.abs(plant.q - scenario.q0).max() < 1e-9 and np.abs(plant.dq).max() < 1e-8
    pos, rot = plant.ee_pose()
    p2, r2, _ = model.pose(plant.q)
    np.testing.assert_allclose(pos, p2, atol=1e-12)
    np.testing.assert_allclose(rot, r2, atol=1e-12)


def test_referee_signed_distance(scenario) -> None:
    ref = Referee(scenario.block.size, scenario.obstacle.size)
    pb = scenario.obstacle.position
    assert ref.distance(pb + [0.2, 0.0, 0.0], np.eye(3), pb, np.eye(3)) == pytest.approx(0.2 - 0.08 - 0.06)
    assert ref.distance(pb + [0.1, 0.0, 0.0], np.eye(3), pb, np.eye(3)) < 0.0


def test_cli_writes_figures_and_metrics(tmp_path, capsys) -> None:
    assert main(["--out", str(tmp_path), "--duration", "0.3"]) == 0
    for name in ("metrics.json", "fig5_scene.png", "fig6_barrier.png"):
        assert (tmp_path / name).stat().st_size > 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("collided", "min_distance", "min_h", "tracking_rms", "qp_failures", "steps", "timing_us"):
        assert key in m
    assert m["steps"] == 300 and m["use_cbf"] is True
    assert set(m["timing_us"]) == {"barrier", "qp", "model", "total"}
    assert "collided=False" in capsys.readouterr().out
