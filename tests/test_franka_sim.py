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
from runtime.errors import InvalidParameterError
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3
from runtime.robots.franka import FrankaModel
from sims.cbf_condition import cbf_condition
from sims.franka.__main__ import main
from sims.franka.metrics import compute_metrics, recovery_mask
from sims.franka.referee import BLOCK, BodyDistances, BodyReferee
from sims.franka.reference import joint_reference
from sims.franka.scenario import load_scenario
from sims.franka.simulate import SimResult, simulate
from sims.franka.world import PandaPlant, Referee
from sims.run_metrics import activations
from sims.summary import main as summary_main

# Regression values of the shipped scenario (sims/franka/scenario.json). The closed loop is sensitive to
# round-off once the block slides along the cube (hull switches of the projections): perturbing q0 by 1e-6 rad
# moved min_distance within 0.0278–0.0286 m, the second recovery within 0.42–0.45 s and the saturated steps
# within 0–3 (8 runs). The tolerances cover that spread, not behaviour changes.
EXPECTED_CBF = {"min_distance": 0.0282, "tracking_rms": 0.0968, "recoveries_s": (0.575, 0.442)}
EXPECTED_NOCBF = {"min_distance": -0.0831, "tracking_rms": 1.5e-5}
DIST_TOL, RMS_TOL, T_TOL = 2e-3, 5e-3, 0.05
H_AFTER_RECOVERY = -0.045  # measured −0.0395 (test_h_nonnegative_where_imposed_except_recoveries)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


@pytest.fixture(scope="module")
def model():
    return FrankaModel()


@pytest.fixture(scope="module")
def reference(scenario, model):
    return joint_reference(scenario, model)


def block_only(sc):
    """The pre-issue-15 controller: one barrier (the block), QP margin 0.01 (the regressions below)."""
    return replace(sc, arm=replace(sc.arm, guard="block"), cbf=replace(sc.cbf, h_margin=0.01))


@pytest.fixture(scope="module")
def with_cbf(scenario, model, reference):
    return simulate(block_only(scenario), use_cbf=True, model=model, reference=reference)


@pytest.fixture(scope="module")
def whole_arm(scenario, model, reference):
    return simulate(scenario, use_cbf=True, model=model, reference=reference)


@pytest.fixture(scope="module")
def without_cbf(scenario, model, reference):
    return simulate(scenario, use_cbf=False, model=model, reference=reference)


def test_cbf_run_has_no_contact(with_cbf) -> None:
    assert np.all(with_cbf.distance > 0.02)  # referee, every sample [m]
    assert with_cbf.pairs == ("block/cube",)
    assert np.all(with_cbf.d_min[:, 0] > 0.02)  # the barrier's own GJK agrees
    np.testing.assert_allclose(with_cbf.d_min[:, 0], with_cbf.distance[:-1], atol=1e-9)


def test_nominal_controller_collides(without_cbf) -> None:
    contact = without_cbf.distance <= 0.0
    assert contact.any() and without_cbf.distance.min() < -0.05
    assert np.all(without_cbf.d_min[contact[:-1], 0] == 0.0)  # the block pair's GJK agrees


def test_h_nonnegative_where_imposed_except_recoveries(scenario, with_cbf) -> None:
    r = with_cbf
    act, h = r.active[:, 0], r.h[:, 0]
    assert act.sum() > 1500
    rec = recovery_mask(h, act)
    # Since the exact silhouette hull (issue 9) α* is no longer over-estimated where the old 5 mm tolerance
    # dropped corners, and h dips to −0.040 after the first recovery (the projected barrier's kinks, issue 9
    # item 3, which the QP's linear model does not see): measured, not a guarantee. Issue 15 is the fix.
    assert h[act & ~rec].min() >= H_AFTER_RECOVERY
    # Two activations start with h < 0 (metrics.json: negative_activations): at the first one the block is
    # still slow and 9 cm from the cube, α0(d) = 0.91 > α* = 0.76; the second follows a release of the latch.
    # Both recover (h ≥ 0 again) within 0.6 s while the constraint stays imposed.
    neg = activations(r.t[:-1], h, act)
    assert len(neg) == 2
    assert neg[0]["t_start"] < 0.2
    for a in neg:
        assert a["recovered_after_s"] is not None and a["recovered_after_s"] < 0.6
    assert set(r.status) <= {"optimal", "reference_feasible"}
    assert r.violation.max() < 1e-2


def test_cbf_changes_the_wrench_only_where_imposed(with_cbf) -> None:
    free = ~with_cbf.active[:, 0] & ~with_cbf.fading
    np.testing.assert_allclose(with_cbf.wrench[free], with_cbf.wrench_ref[free], atol=2e-3)
    moved = np.abs(with_cbf.wrench - with_cbf.wrench_ref).max(axis=1) > 0.1
    assert moved.sum() > 500 and np.all((with_cbf.active[:, 0] | with_cbf.fading)[moved])
    # τ* = Jᵀ F* + N τ reproduces τ where F* = F_ref (eq. 45 with the dynamically consistent projector).
    same = np.abs(with_cbf.wrench - with_cbf.wrench_ref).max(axis=1) == 0.0
    np.testing.assert_allclose(with_cbf.tau[same], with_cbf.tau_nominal[same], atol=1e-9)


def test_without_cbf_the_arc_is_tracked(without_cbf) -> None:
    err = np.linalg.norm(without_cbf.block_pos - without_cbf.x_ref, axis=1)
    assert err.max() < 1e-4
    np.testing.assert_array_equal(without_cbf.tau, without_cbf.tau_nominal)


def test_metrics_regression(scenario, with_cbf, without_cbf) -> None:
    m = compute_metrics(block_only(scenario), with_cbf)
    assert m["collided_block"] is False and m["qp_failures"] == 0 and m["steps"] == 4000
    assert m["collided"] is True  # any body: the hand (test_body_referee_finds_the_hand_…)
    assert m["min_distance"]["cube"] == pytest.approx(EXPECTED_CBF["min_distance"], abs=DIST_TOL)
    assert m["collisions"] == 0 and m["min_h"]["cube"] < 0  # the first activation starts below 0
    assert m["tracking_rms"] == pytest.approx(EXPECTED_CBF["tracking_rms"], abs=RMS_TOL)
    assert m["min_h_after_recovery"] >= H_AFTER_RECOVERY  # see test_h_nonnegative_where_imposed_…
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
    sc = block_only(scenario)
    sc = replace(sc, cbf=replace(sc.cbf, delta=None))  # the default δ = lse_offset(6, κ)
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
    out = capsys.readouterr().out
    assert "collided=False (any body; in contact: none) collided_block=False" in out
    assert m["collided_any_body"] is False and m["bodies_in_contact"] == []
    assert summary_main([str(tmp_path)]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("."))
    assert row.split()[1:3] == ["False", "False"]  # collided (any body), any body


# --- body referee (issue 15 item 2) -----------------------------------------------------------------------
URDF_BODIES = {f"panda_link{i}" for i in range(8)} | {"panda_hand", "panda_leftfinger", "panda_rightfinger"}
ARM_LINKS = [f"panda_link{i}" for i in range(8)]


@pytest.fixture(scope="module")
def body_referee(scenario):
    return BodyReferee(scenario.block.size, scenario.obstacle.size)


def test_body_referee_geometry(scenario, body_referee) -> None:
    assert set(body_referee.bodies) == URDF_BODIES | {BLOCK}
    # The hulls stand for the meshes: every mesh is convex up to round-off (volume excess of its hull).
    assert len(body_referee.hull_excess) == 9
    assert all(0.0 <= e < 1e-3 for e in body_referee.hull_excess.values())
    pos, rot = PandaPlant(scenario.q0).ee_pose()
    # Cube 0.2 m along the block's x axis: block gap 0.2 − 0.08 − 0.06 (boxes, exact).
    d = body_referee.distances(scenario.q0, pos + 0.2 * rot[:, 0], rot)
    assert d[body_referee.bodies.index(BLOCK)] == pytest.approx(0.06, abs=1e-6)
    far = body_referee.distances(scenario.q0, np.array([5.0, 5.0, 5.0]), np.eye(3))
    assert np.all(far > 4.0)
    # Cube centred on the hand's origin: the hand is inside it, the base far away.
    inside = body_referee.distances(scenario.q0, pos - 0.1034 * rot[:, 2], np.eye(3))
    assert inside[body_referee.bodies.index("panda_hand")] < -0.01
    assert inside[body_referee.bodies.index("panda_link0")] > 0.1
    for bad in ({"q": np.zeros(6)}, {"obstacle_pos": [0.0, np.nan, 0.0]}, {"obstacle_rot": np.eye(2)}):
        args = {"q": scenario.q0, "obstacle_pos": np.zeros(3), "obstacle_rot": np.eye(3), **bad}
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            body_referee.distances(**args)
    with pytest.raises(InvalidParameterError, match="block_size"):
        BodyReferee([0.1, -0.1, 0.1], scenario.obstacle.size)


def test_body_referee_every_body_along_both_runs(with_cbf, without_cbf) -> None:
    for r in (with_cbf, without_cbf):
        assert set(r.bodies.bodies) == URDF_BODIES | {BLOCK}
        assert r.bodies.distance.shape == (r.t.size, len(r.bodies.bodies))  # every sample, 1 kHz
        assert np.all(np.isfinite(r.bodies.distance))
        # The block column agrees with the block referee of sims.franka.world (another code path).
        np.testing.assert_allclose(r.bodies.of(BLOCK), r.distance, atol=1e-4)


def test_body_referee_finds_the_hand_inside_the_cube_under_the_cbf(scenario, with_cbf) -> None:
    """Measured fact (issue 15): the block stays clear but the hand's collision mesh enters the cube.

    A fix of the controller for every body must update this test knowingly."""
    m = compute_metrics(block_only(scenario), with_cbf)
    assert m["collided_block"] is False and m["collided_any_body"] is True and m["collided"] is True
    assert "panda_hand" in m["bodies_in_contact"] and BLOCK not in m["bodies_in_contact"]
    hand = m["bodies"]["panda_hand"]
    # Measured: 4.26 cm deep at 1.346 s, in contact 613 samples from 1.109 to 1.721 s.
    assert hand["max_penetration"] == pytest.approx(0.0426, abs=5e-3)
    assert hand["first_contact_time"] == pytest.approx(1.109, abs=T_TOL)
    assert hand["last_contact_time"] == pytest.approx(1.721, abs=T_TOL)
    assert hand["contact_steps"] == pytest.approx(613, abs=50)
    assert m["closest_body"] == "panda_hand" and m["min_distance_any_body"] == -hand["max_penetration"]
    assert m["bodies"][BLOCK]["min_distance"] == pytest.approx(EXPECTED_CBF["min_distance"], abs=DIST_TOL)
    for link in ARM_LINKS:  # measured ≥ 4.5 cm (link 7)
        assert m["bodies"][link]["min_distance"] > 0.03
    json.dumps(m, allow_nan=False)


def test_body_referee_without_the_cbf(scenario, without_cbf) -> None:
    m = compute_metrics(scenario, without_cbf)
    assert m["collided"] is True and m["collided_any_body"] is True
    # Measured: block 8.3 cm deep, left finger 6.3, right finger 2.5, hand 1.6; links 0–7 ≥ 5 cm clear.
    assert set(m["bodies_in_contact"]) == {BLOCK, "panda_hand", "panda_leftfinger", "panda_rightfinger"}
    assert m["closest_body"] == BLOCK and m["min_distance_any_body"] == pytest.approx(
        EXPECTED_NOCBF["min_distance"], abs=DIST_TOL)
    for link in ARM_LINKS:
        assert m["bodies"][link]["min_distance"] > 0.03


# --- realized CBF condition (issue 9 item 4) --------------------------------------------------------------
def test_metrics_report_the_realized_cbf_condition(scenario, with_cbf, without_cbf) -> None:
    c = compute_metrics(block_only(scenario), with_cbf)["cbf_condition"]
    h, act = with_cbf.h[:, 0], with_cbf.active[:, 0]
    finite = np.isfinite(h[:-1]) & np.isfinite(h[1:])
    assert c["imposed_steps"] == int((act[:-1] & finite).sum()) > 1500
    assert 0 <= c["violations"] == c["violations_qp_satisfied"] <= c["imposed_steps"]
    # The QP holds its model, tightened by h_margin: L_f h + L_g h F* + γh ≥ γ ε (OSQP tolerance aside).
    gamma_eps = scenario.qp.gamma * block_only(scenario).cbf.h_margin
    assert c["min_predicted"] >= gamma_eps - 1e-2
    # Measured (issue 9): the realized motion does not deliver it everywhere. With the old hull tolerance
    # the worst step was the hull switch of t = 0.834 s (α* dropped by 0.094 in one step, realized −94 /s);
    # with the exact hull that jump is gone (worst −8.0 /s) and 296 of 2305 imposed steps still violate
    # (kinks of the projected barrier).
    assert -10.0 < c["min_realized"] < 0.0 and c["violations"] > 50
    assert c["model_shortfalls"] >= c["violations"] // 2
    assert c["min_model_gap"] <= c["min_realized"] - gamma_eps + 1e-2  # predicted ≥ γ ε there too
    n = compute_metrics(scenario, without_cbf)["cbf_condition"]
    assert n["imposed_steps"] == 0 and n["min_realized"] is None  # the barrier is logged, not imposed


def _synthetic_run(scenario) -> SimResult:
    """Four steps by hand: h 1.0 → 0.8 → 0.9 → 0.9, imposed at steps 0, 1, 3; the hand touches at t = 0.2."""
    n, z = 4, np.zeros
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    bodies = BodyDistances(("panda_hand", BLOCK), np.array([[0.3, 0.2], [0.1, 0.2], [-0.01, 0.2],
                                                            [-0.02, 0.1], [0.05, 0.1]]))
    lg = z((n, 6))
    lg[0, 0], lg[1, 3] = 1.0, 2.0
    wrench = z((n, 6))
    wrench[0, 0], wrench[1, 3] = 0.2, 0.5
    return SimResult(
        use_cbf=True, t=t, q=z((n + 1, 7)), dq=z((n + 1, 7)), block_pos=z((n + 1, 3)),
        block_rot=np.tile(np.eye(3), (n + 1, 1, 1)), x_ref=z((n + 1, 3)), distance=bodies.of(BLOCK),
        bodies=bodies, obstacle_pos=np.tile(scenario.obstacle.position, (n + 1, 1, 1)), pairs=("block/cube",),
        h=np.array([[1.0], [0.8], [0.9], [0.9]]), alpha=z((n, 1)), alpha0=z((n, 1)), d_min=z((n, 1)),
        active=np.array([[True], [True], [False], [True]]), latched=z((n, 1), bool), fading=z(n, bool),
        tau=z((n, 7)), tau_nominal=z((n, 7)), saturated=z(n, bool), wrench=wrench, wrench_ref=wrench.copy(),
        status=["optimal"] * n, guard=["off"] * n, lf=np.array([[0.1], [0.2], [0.0], [0.3]]),
        lg=lg[:, None, :], iterations=z(n, int), violation=z(n), model_time=z(n), barrier_time=z(n),
        qp_time=z(n), total_time=z(n),
        effort_limit=np.ones(7), controller_stats={}, wall_time=0.0, referee_time=0.0)


def test_metrics_by_hand_on_a_synthetic_run(scenario) -> None:
    sc = replace(scenario, dt=0.1, qp=replace(scenario.qp, gamma=0.5))
    r = _synthetic_run(sc)
    m = compute_metrics(sc, r)
    c = m["cbf_condition"]
    # realized: (0.8 − 1)/0.1 + 0.5 = −1.5 ; (0.9 − 0.8)/0.1 + 0.4 = 1.4 (step 3 has no h_4)
    # predicted: 0.1 + 1·0.2 + 0.5 = 0.8 ;   0.2 + 2·0.5 + 0.4 = 1.6
    assert c["imposed_steps"] == 2 and c["violations"] == 1 and c["model_shortfalls"] == 2
    assert c["min_realized"] == pytest.approx(-1.5) and c["min_predicted"] == pytest.approx(0.8)
    assert c["min_model_gap"] == pytest.approx(-2.3)
    assert c == cbf_condition(r.h, r.active, r.lf, r.lg, r.wrench, r.status, dt=0.1, gamma=0.5)
    hand = m["bodies"]["panda_hand"]
    assert (hand["min_distance"], hand["t_min_distance"], hand["contact_steps"]) == (-0.02, 0.3, 2)
    assert (hand["first_contact_time"], hand["last_contact_time"]) == (0.2, 0.3)
    assert hand["max_penetration"] == 0.02 and m["bodies"][BLOCK]["contact_steps"] == 0
    assert m["bodies_in_contact"] == ["panda_hand"] and m["collided_any_body"] is True
    assert m["collided_block"] is False and m["collided"] is True and m["closest_body"] == "panda_hand"
    assert m["min_distance_any_body"] == -0.02


# --- every body guarded (issue 15): the shipped scenario ----------------------------------------------------
def test_whole_arm_every_body_clear(scenario, whole_arm) -> None:
    """Shipped settings (arm.guard "all", δ = 0.5, ε = 0.05): no body touches the cube (body referee).

    Measured: block +0.93 cm (closest), left finger +2.86, hand +3.56, link 7 +6.5 cm; 57 relaxed QP steps."""
    r = whole_arm
    assert len(r.pairs) == 11 and r.pairs[0] == "block/cube"
    m = compute_metrics(scenario, r)
    assert m["collided"] is False and m["collided_any_body"] is False and m["bodies_in_contact"] == []
    assert np.all(r.bodies.distance > 0.005)
    assert m["bodies"]["panda_hand"]["min_distance"] > 0.02
    assert m["min_distance_any_body"] == pytest.approx(0.0093, abs=DIST_TOL)
    json.dumps(m, allow_nan=False)


def test_whole_arm_departures_measured_not_hidden(scenario, whole_arm) -> None:
    """What the shipped settings do NOT achieve (README table): h < 0 at activations (δ = 0.5 lifts α0) and
    while imposed, relaxed QP steps (rows of different bodies conflict), tracking error at the end."""
    m = compute_metrics(scenario, whole_arm)
    assert m["negative_activations"] and m["min_h"]["cube"] < -0.1  # measured −0.42, 24 activations
    assert m["negative_h_active_steps"] > 0
    assert 0 < m["qp_failures"] < 200  # measured 57
    assert m["final_tracking_error"] > 0.05  # measured 0.13 m: the arm is held away from the goal
    assert set(m["pairs"]) == set(whole_arm.pairs)
