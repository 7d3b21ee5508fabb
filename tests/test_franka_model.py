"""Franka terms of Simulation 2 (codegen/franka.py, runtime/robots/franka.py): symbolic CasADi against numeric
Pinocchio (independent URDF parser and algorithms), operational-space identities (eqs. 44–45), and the
compiled library against CasADi."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pinocchio as pin
import pytest

from codegen import franka as cf
from codegen.config import CodegenConfig
from codegen.registry import FRANKA, artifact_config
from runtime.errors import GeneratedCodeStale, RobotDescriptionError
from runtime.robots.franka import FrankaModel
from sims.franka import world

REL = 1e-9  # symbolic vs Pinocchio, relative to the largest entry
N_SAMPLES = 6


@pytest.fixture(scope="module")
def funcs() -> dict[str, cs.Function]:
    return {f.name(): f for f in cf.functions(artifact_config(CodegenConfig(), FRANKA))}


@pytest.fixture(scope="module")
def pin_model():
    model = world.build_model()
    return model, model.createData(), model.getFrameId(cf.EE_FRAME)


@pytest.fixture(scope="module")
def states() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    lo = np.array([-2.8, -1.7, -2.8, -3.0, -2.8, 0.0, -2.8])  # inside the URDF joint limits [rad]
    hi = np.array([2.8, 1.7, 2.8, -0.1, 2.8, 3.7, 2.8])
    return [(rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, 7)) for _ in range(N_SAMPLES)]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1.0))


def test_world_and_codegen_describe_the_same_arm() -> None:
    assert world.LOCKED_JOINTS == cf.LOCKED_JOINTS and world.EE_FRAME == cf.EE_FRAME
    assert world.ARM_JOINTS == cf.ARM_JOINTS
    assert world.urdf_path() == cf.urdf_path()
    model = cf.parse_urdf()  # also checks the URDF hash
    pm = world.build_model()
    assert sum(b.mass for b in model.bodies) == pytest.approx(sum(i.mass for i in pm.inertias[1:]), rel=1e-12)
    assert pm.gravity.linear[2] == -cf.GRAVITY


def test_parse_rejects_a_different_urdf(tmp_path) -> None:
    text = cf.urdf_path().read_text().replace('value="0.73"', 'value="0.74"')  # hand mass
    other = tmp_path / "panda.urdf"
    other.write_text(text)
    with pytest.raises(RobotDescriptionError, match="URDF_SHA256"):
        cf.parse_urdf(other)
    model = cf.parse_urdf(other, check_hash=False)
    shipped = sum(b.mass for b in cf.parse_urdf().bodies)
    assert sum(b.mass for b in model.bodies) == pytest.approx(shipped + 0.01)


def test_dynamics_match_pinocchio(funcs, pin_model, states) -> None:
    model, data, _ = pin_model
    dyn = funcs["dpcbf_franka_dynamics"]
    for q, v in states:
        mass, nle, g = (np.array(x) for x in dyn(q, v))
        m_ref = pin.crba(model, data, q)
        m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T
        assert _rel(mass, m_ref) < REL
        assert np.allclose(mass, mass.T, rtol=0, atol=1e-15)
        assert _rel(nle.ravel(), pin.nonLinearEffects(model, data, q, v)) < REL
        assert _rel(g.ravel(), pin.computeGeneralizedGravity(model, data, q)) < REL
        assert _rel(nle.ravel(), pin.rnea(model, data, q, v, np.zeros(7))) < REL


def test_kinematics_match_pinocchio(funcs, pin_model, states) -> None:
    model, data, fid = pin_model
    kin = funcs["dpcbf_franka_kinematics"]
    for q, v in states:
        pos, rot, jac, jdq = (np.array(x) for x in kin(q, v))
        pin.forwardKinematics(model, data, q, v, np.zeros(7))
        pin.updateFramePlacements(model, data)
        assert _rel(pos.ravel(), data.oMf[fid].translation) < REL
        assert _rel(rot, data.oMf[fid].rotation) < REL
        j_ref = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        assert _rel(jac, j_ref) < REL
        # J̇q̇ = classical acceleration of E at q̈ = 0 (LOCAL_WORLD_ALIGNED, linear then angular).
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        assert _rel(jdq.ravel(), acc) < REL


def test_jdot_dq_is_the_time_derivative_of_the_twist(funcs, states) -> None:
    kin = funcs["dpcbf_franka_kinematics"]
    q, v = states[0]
    eps = 1e-6
    jp, jm = np.array(kin(q + eps * v, v)[2]), np.array(kin(q - eps * v, v)[2])
    np.testing.assert_allclose(np.array(kin(q, v)[3]).ravel(), (jp - jm) @ v / (2 * eps), atol=1e-6)


def test_opspace_terms_and_projector(funcs, pin_model, states) -> None:
    model, data, fid = pin_model
    dyn, kin, osp = (funcs[f"dpcbf_franka_{n}"] for n in ("dynamics", "kinematics", "opspace"))
    for q, v in states[:4]:
        mass, nle, g = (np.array(x) for x in dyn(q, v))
        _, _, jac, jdq = (np.array(x) for x in kin(q, v))
        lam, lam_inv, mu, p, jbar, null = (np.array(x) for x in osp(q, v))
        m_inv = np.linalg.inv(mass)
        lam_ref = np.linalg.inv(jac @ m_inv @ jac.T)
        assert _rel(lam_inv, jac @ m_inv @ jac.T) < REL
        assert _rel(lam, lam_ref) < 1e-7  # Λ is as well conditioned as J M⁻¹ Jᵀ allows
        np.testing.assert_allclose(lam @ lam_inv, np.eye(6), atol=1e-8)
        jbar_ref = m_inv @ jac.T @ lam_ref
        assert _rel(jbar, jbar_ref) < 1e-7
        assert _rel(mu.ravel(), jbar_ref.T @ (nle - g).ravel() - lam_ref @ jdq.ravel()) < 1e-7
        assert _rel(p.ravel(), jbar_ref.T @ g.ravel()) < 1e-7
        # Eq. 45: J M⁻¹ N = 0 (null-space torques do not accelerate E), Jᵀ J̄ᵀ τ + N τ = τ.
        np.testing.assert_allclose(jac @ m_inv @ null, 0.0, atol=1e-9)
        tau = np.random.default_rng(1).normal(size=7)
        np.testing.assert_allclose(jac.T @ (jbar.T @ tau) + null @ tau, tau, atol=1e-10)
        # Eq. 44 against the forward dynamics: ẍ = J q̈ + J̇q̇ = Λ⁻¹(F − μ − p) for τ = Jᵀ F.
        f = np.random.default_rng(2).normal(size=6)
        qdd = pin.aba(model, data, q, v, jac.T @ f)
        np.testing.assert_allclose(jac @ qdd + jdq.ravel(), lam_inv @ (f - mu.ravel() - p.ravel()), atol=1e-8)


def test_compiled_library_matches_casadi(funcs, states) -> None:
    fm = FrankaModel()  # the generated code through runtime.native.library.load_library()
    dyn, kin, osp = (funcs[f"dpcbf_franka_{n}"] for n in ("dynamics", "kinematics", "opspace"))
    for q, v in states:
        terms = fm.evaluate(q, v)
        mass, nle, g = (np.array(x) for x in dyn(q, v))
        pos, rot, jac, jdq = (np.array(x) for x in kin(q, v))
        ref = [mass, nle, g, pos, rot, jac, jdq,
               *(np.array(x) for x in osp(q, v))]
        got = [terms.mass, terms.nle, terms.gravity, terms.pos, terms.rot, terms.jac, terms.jdot_dq,
               terms.lam, terms.lam_inv, terms.mu, terms.p, terms.jbar, terms.null]
        for a, b in zip(got, ref, strict=True):
            assert _rel(a, b.reshape(a.shape)) < 1e-12
        np.testing.assert_allclose(terms.twist, jac @ v, rtol=0, atol=1e-14)
        m_inv = np.linalg.inv(mass)
        np.testing.assert_allclose(terms.acc_drift, jdq.ravel() - jac @ m_inv @ nle.ravel(), atol=1e-9)
        d2 = fm.dynamics(q, v)
        k2 = fm.kinematics(q, v)
        assert np.array_equal(d2[0], terms.mass) and np.array_equal(k2[2], terms.jac)


def test_runtime_outputs_are_copies() -> None:
    fm = FrankaModel()
    q0 = np.radians([0, -45, 0, -135, 0, 90, 45])
    a = fm.evaluate(q0, np.zeros(7))
    fm.evaluate(q0 + 0.1, np.ones(7))
    b = fm.evaluate(q0, np.zeros(7))
    assert np.array_equal(a.mass, b.mass) and np.array_equal(a.lam, b.lam)
    with pytest.raises(ValueError, match="finite"):
        fm.evaluate(np.full(7, np.nan), np.zeros(7))


def test_missing_functions_raise_stale(lib) -> None:
    class Stripped:
        model = lib.model
        path = lib.path
        manifest = {"functions": {k: v for k, v in lib.manifest["functions"].items() if "franka" not in k}}

    with pytest.raises(GeneratedCodeStale, match="lacks the Franka model"):
        FrankaModel(Stripped())  # type: ignore[arg-type]


def test_core_library_is_not_the_franka_model(lib) -> None:
    """The Franka terms are their own artifact: the core library has none of them (issue 8 item 5)."""
    assert not [n for n in lib.manifest["functions"] if "franka" in n]
    with pytest.raises(GeneratedCodeStale, match="lacks the Franka model"):
        FrankaModel(lib)
