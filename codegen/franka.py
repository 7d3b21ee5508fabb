"""Symbolic rigid-body terms of the 7-DOF Franka Emika Panda for Simulation 2 (paper VI-B, eqs. 43–46).

Model source. The arm is read from ``panda.urdf`` of the ``example-robot-data`` package, located and checked
against its pinned sha256 by :mod:`runtime.robots.urdf` (the same helper gives the URDF to the Pinocchio plant
of ``sims/franka``): a different URDF fails generation instead of silently changing the emitted code. These
functions form their own artifact (``generated/franka/``, ``libdpcbf_franka.so``; ``codegen/registry.py``).
Joints ``panda_joint1`` … ``panda_joint7`` are actuated; every other joint is rigid: fixed joints as they are,
the two finger joints locked at :data:`LOCKED_JOINTS` (0.04 m each, an opening of 0.08 m = the grasped block's
width). Links behind rigid joints are merged into their moving parent (as
Pinocchio's URDF parser does). The fixed base ``panda_link0`` is the world frame W (z up, gravity
:data:`GRAVITY` along −z, Pinocchio's default value).

Why not ``pinocchio.casadi`` or adam: the ``pin`` wheel here has no CasADi bindings, and adam-robotics 0.5's
CasADi backend cannot be imported (``liecasadi`` missing) and, bypassing that, its ``crba``/``bias_force``
fail on this URDF with shape errors (6×6 times 12×1). The recursions below are the textbook ones
(Featherstone, *Rigid Body Dynamics Algorithms*, RNEA 5.1 and CRBA 6.2), written on 3-vectors in body
coordinates so the SX graph stays small; ``tests/test_franka_model.py`` checks them against numeric Pinocchio
(``crba``, ``nonLinearEffects``, ``computeGeneralizedGravity``, ``computeFrameJacobian``, classical frame
acceleration) built independently from the same URDF.

End-effector frame E = ``panda_hand_tcp`` (0.1034 m along the hand's z axis from ``panda_hand``, between the
fingertips). The grasped block's centroid and axes coincide with E, so E's pose is the pose (r_A, ᵂR_A) of
body A in the CBF (eq. 33). Velocities are LOCAL_WORLD_ALIGNED: the twist ẋ = (v, ω) = J q̇ holds the
linear velocity of E's origin and the angular velocity, both in W (linear rows first). In this frame a point
of A at ᴱp has ∂ᵂp/∂(r, ω) = [I, −[ᵂR_E ᴱp]×], eq. 46 with B = W.

Emitted functions (``cfg.name``-prefixed with the artifact's model ``dpcbf_franka``; q [rad], q̇ [rad/s], SI
units, dense column-major I/O):

- ``dynamics(q (7), dq (7)) -> M (7, 7), nle (7), g (7)``: joint-space mass matrix M(q) [kg m²],
  nle = C(q, q̇)q̇ + G(q) [N m] and G(q) [N m] of eq. 43.
- ``kinematics(q, dq) -> pos (3), rot (3, 3), jac (6, 7), jdot_dq (6)``: pose (ᵂp_E [m], ᵂR_E) of E,
  its geometric Jacobian J (LOCAL_WORLD_ALIGNED, rows v then ω) and J̇q̇ (classical acceleration of E at
  q̈ = 0: [m/s², rad/s²]).
- ``opspace(q, dq) -> lam (6, 6), lam_inv (6, 6), mu (6), p (6), jbar (7, 6), null (7, 7)``:
  the operational-space terms of eq. 44 for the full 6-D task x = (position, orientation) of
  E: M_x = Λ = (J M⁻¹ Jᵀ)⁻¹, C_x = μ = J̄ᵀ(nle − G) − Λ J̇q̇, G_x = p = J̄ᵀ G, with the dynamically
  consistent inverse J̄ = M⁻¹ Jᵀ Λ, and the torque null-space projector of eq. 45, N = I − Jᵀ J̄ᵀ
  (so that J M⁻¹ N = 0: null-space torques do not accelerate E). ẍ = Λ⁻¹(F − μ − p) for τ = Jᵀ F + N τ₀.
  The full 6-D task is used (not the 3×7 translational block) because the block's orientation enters the
  3D CBF through its rotation gradient and the robot keeps one redundant degree of freedom. Built on the
  expressions of the two functions above (self-contained, so any (q, q̇) is a valid input);
  Λ⁻¹ and Λ come from an unrolled Cholesky factorisation (M is SPD; Λ⁻¹ is SPD away from singular
  configurations of J).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import casadi as cs
import numpy as np

from codegen.config import CodegenConfig
from codegen.exact import matmul as mm
from codegen.exact import norm
from runtime.robots import urdf

#: Re-exported from the helper both codegen and the sims use (one source of these facts).
URDF_SHA256 = urdf.URDF_SHA256
ARM_JOINTS = urdf.ARM_JOINTS
EE_FRAME = urdf.EE_FRAME
LOCKED_JOINTS = urdf.LOCKED_JOINTS
#: Gravity [m/s²] along −z of W (Pinocchio's default model.gravity).
GRAVITY = 9.81
NQ = len(ARM_JOINTS)
NX = 6  # task dimension: linear and angular (LOCAL_WORLD_ALIGNED)
_SNAP = 1e-14  # constant matrix entries this close to 0 or ±1 are snapped (cos(π/2) = 6e-17, smaller SX)


def urdf_path() -> Path:
    """``panda.urdf`` inside the installed ``example-robot-data`` (:func:`runtime.robots.urdf.urdf_path`)."""
    return urdf.urdf_path()


@dataclass(frozen=True)
class Inertia:
    """Rigid-body inertia about a body frame's origin, in body axes.

    Attributes
    ----------
    mass : float [kg]
    first_moment : (3,) array, h = m·c [kg m] with c the centre of mass
    rotational : (3, 3) array, I_o = I_c + m [c]×ᵀ[c]× about the origin [kg m²]
    """

    mass: float
    first_moment: np.ndarray
    rotational: np.ndarray


@dataclass(frozen=True)
class ArmModel:
    """Parameters of the serial chain, body k = child link of ``ARM_JOINTS[k]``.

    Attributes
    ----------
    joint_rot, joint_pos : (7, 3, 3), (7, 3) arrays
        Placement of joint k's frame in body k−1 (body −1 = W) at q_k = 0 [m].
    axes : (7, 3) array
        Unit rotation axis of joint k in its own frame.
    bodies : tuple of Inertia
        Merged inertia of each moving body.
    ee_rot, ee_pos : (3, 3), (3,) arrays
        Placement of E in body 6 [m].
    """

    joint_rot: np.ndarray
    joint_pos: np.ndarray
    axes: np.ndarray
    bodies: tuple[Inertia, ...]
    ee_rot: np.ndarray
    ee_pos: np.ndarray


def _snap(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    for v in (0.0, 1.0, -1.0):
        a[np.abs(a - v) < _SNAP] = v
    return a


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    # libm, not NumPy's per-CPU SIMD loops (codegen.exact)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(v) for v in el.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return _rpy(*rpy), xyz


def _link_inertia(link: ET.Element) -> Inertia:
    """Inertia of a URDF link about its own origin (zero if it has no <inertial>)."""
    el = link.find("inertial")
    if el is None:
        return Inertia(0.0, np.zeros(3), np.zeros((3, 3)))
    rot, com = _origin(el.find("origin"))
    m = float(el.find("mass").get("value"))
    a = {k: float(el.find("inertia").get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    ic = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]],
                   [a["ixz"], a["iyz"], a["izz"]]])
    return _moved(Inertia(m, np.zeros(3), ic), rot, com)


def _moved(i: Inertia, rot: np.ndarray, pos: np.ndarray) -> Inertia:
    """Inertia of a body whose frame sits at (rot, pos) in the target frame, about the target origin."""
    hr = mm(rot, i.first_moment)
    rr = mm(mm(rot, i.rotational), rot.T)
    eye = np.eye(3)
    rr = rr + i.mass * (mm(pos, pos) * eye - np.outer(pos, pos)) + 2 * mm(pos, hr) * eye - np.outer(pos, hr) \
        - np.outer(hr, pos)
    return Inertia(i.mass, hr + i.mass * pos, rr)


def _add(a: Inertia, b: Inertia) -> Inertia:
    return Inertia(a.mass + b.mass, a.first_moment + b.first_moment, a.rotational + b.rotational)


def parse_urdf(path: Path | None = None, check_hash: bool = True) -> ArmModel:
    """The arm model of :data:`ARM_JOINTS` with rigid links merged (module docstring).

    Raises
    ------
    RobotDescriptionError
        If the URDF is not installed, or its sha256 differs from :data:`URDF_SHA256` (``check_hash``).
    RuntimeError
        If its structure is not a chain through the arm joints with revolute arm joints and fixed/locked
        other joints.
    """
    path = path or urdf_path()
    data = urdf.check_urdf(path) if check_hash else path.read_bytes()
    root = ET.fromstring(data)
    links = {el.get("name"): el for el in root.findall("link")}
    joints = {el.get("name"): el for el in root.findall("joint")}
    parent_joint = {j.find("child").get("link"): j for j in joints.values()}
    arm_child = {joints[n].find("child").get("link"): k for k, n in enumerate(ARM_JOINTS)}

    def body_of(link: str) -> tuple[int, np.ndarray, np.ndarray]:
        """(moving body index or −1 for W, rotation, position) of a link's frame in that body."""
        rot, pos = np.eye(3), np.zeros(3)
        while link not in arm_child and link in parent_joint:
            j = parent_joint[link]
            jr, jp = _origin(j.find("origin"))
            name, kind = j.get("name"), j.get("type")
            if kind == "prismatic" and name in LOCKED_JOINTS:
                axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
                jp = jp + mm(jr, axis) * LOCKED_JOINTS[name]
            elif kind != "fixed":
                raise RuntimeError(f"joint {name} ({kind}) is neither an arm joint, fixed nor locked")
            rot, pos = mm(jr, rot), mm(jr, pos) + jp
            link = j.find("parent").get("link")
        return arm_child.get(link, -1), rot, pos

    bodies = [Inertia(0.0, np.zeros(3), np.zeros((3, 3))) for _ in range(NQ)]
    for name, el in links.items():
        k, rot, pos = body_of(name)
        if k >= 0:
            bodies[k] = _add(bodies[k], _moved(_link_inertia(el), rot, pos))
    jrot, jpos, axes = [], [], []
    for k, name in enumerate(ARM_JOINTS):
        j = joints[name]
        if j.get("type") != "revolute":
            raise RuntimeError(f"{name} must be revolute, is {j.get('type')}")
        pk, prot, ppos = body_of(j.find("parent").get("link"))
        if pk != k - 1:
            raise RuntimeError(f"{name} does not follow {ARM_JOINTS[k - 1] if k else 'the base'} in a chain")
        r, p = _origin(j.find("origin"))
        jrot.append(mm(prot, r))
        jpos.append(mm(prot, p) + ppos)
        a = np.array([float(v) for v in j.find("axis").get("xyz").split()])
        axes.append(a / norm(a))
    ek, erot, epos = body_of(EE_FRAME)
    if ek != NQ - 1:
        raise RuntimeError(f"{EE_FRAME} is not rigidly attached to the last arm link")
    return ArmModel(_snap(np.array(jrot)), _snap(np.array(jpos)), _snap(np.array(axes)), tuple(bodies),
                    _snap(erot), _snap(epos))


# --- symbolic recursions (3-vectors in body coordinates) ---------------------------------------------------
def _axis_rotation(a: np.ndarray, angle: cs.SX) -> cs.SX:
    """Rodrigues: rotation by ``angle`` about the constant unit axis a."""
    k = cs.DM(np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]))
    return cs.DM.eye(3) + cs.sin(angle) * k + (1 - cs.cos(angle)) * (k @ k)


def _child_poses(model: ArmModel, q: cs.SX) -> list[tuple[cs.SX, cs.DM]]:
    """(R, p) of body k in body k−1 (W for k = 0)."""
    return [(cs.DM(model.joint_rot[k]) @ _axis_rotation(model.axes[k], q[k]), cs.DM(model.joint_pos[k]))
            for k in range(NQ)]


def rnea(model: ArmModel, q: cs.SX, dq: cs.SX, ddq: cs.SX, gravity: float) -> cs.SX:
    """Inverse dynamics τ = M q̈ + C q̇ + G [N m] (RNEA; gravity entered as base acceleration +g ẑ)."""
    poses = _child_poses(model, q)
    w = cs.SX.zeros(3)
    v = cs.SX.zeros(3)
    dw = cs.SX.zeros(3)
    acc = cs.vertcat(0, 0, gravity)
    forces = []
    for k in range(NQ):
        rot, p = poses[k]
        a = cs.DM(model.axes[k])
        w_par = w
        w = rot.T @ w_par + a * dq[k]
        v = rot.T @ (v + cs.cross(w_par, p))
        acc = rot.T @ (acc + cs.cross(dw, p)) + cs.cross(v, a * dq[k])
        dw = rot.T @ dw + a * ddq[k] + cs.cross(w, a * dq[k])
        b = model.bodies[k]
        m, h, io = b.mass, cs.DM(b.first_moment), cs.DM(b.rotational)
        lin_mom = m * v - cs.cross(h, w)
        n = io @ dw + cs.cross(h, acc) + cs.cross(w, io @ w + cs.cross(h, v)) + cs.cross(v, lin_mom)
        f = m * acc - cs.cross(h, dw) + cs.cross(w, lin_mom)
        forces.append([n, f])
    tau = [cs.SX(0)] * NQ
    for k in reversed(range(NQ)):
        n, f = forces[k]
        tau[k] = cs.dot(cs.DM(model.axes[k]), n)
        if k > 0:
            rot, p = poses[k]
            fr = rot @ f
            forces[k - 1][0] = forces[k - 1][0] + rot @ n + cs.cross(p, fr)
            forces[k - 1][1] = forces[k - 1][1] + fr
    return cs.vertcat(*tau)


def crba(model: ArmModel, q: cs.SX) -> cs.SX:
    """Joint-space mass matrix M(q) [kg m²] (composite rigid bodies)."""
    poses = _child_poses(model, q)
    comp = [[b.mass, cs.SX(cs.DM(b.first_moment)), cs.SX(cs.DM(b.rotational))] for b in model.bodies]
    for k in reversed(range(1, NQ)):  # composite inertia of k expressed in body k−1, added to it
        m, h, io = comp[k]
        rot, p = poses[k]
        hr = rot @ h
        eye = cs.DM.eye(3)
        ir = rot @ io @ rot.T + m * (cs.dot(p, p) * eye - p @ p.T) + 2 * cs.dot(p, hr) * eye \
            - p @ hr.T - hr @ p.T
        comp[k - 1] = [comp[k - 1][0] + m, comp[k - 1][1] + hr + m * p, comp[k - 1][2] + ir]
    mass = cs.SX.zeros(NQ, NQ)
    for k in reversed(range(NQ)):
        a = cs.DM(model.axes[k])
        n = comp[k][2] @ a  # force of the composite body for a unit rate of joint k: (I_o a, a × h)
        f = cs.cross(a, comp[k][1])
        mass[k, k] = cs.dot(a, n)
        for j in reversed(range(k)):  # carry the force down to body j
            rot, p = poses[j + 1]
            fr = rot @ f
            n, f = rot @ n + cs.cross(p, fr), fr
            mass[j, k] = mass[k, j] = cs.dot(cs.DM(model.axes[j]), n)
    return mass


def ee_kinematics(model: ArmModel, q: cs.SX, dq: cs.SX) -> tuple[cs.SX, cs.SX, cs.SX, cs.SX]:
    """(ᵂp_E, ᵂR_E, J (6, 7), J̇q̇ (6)) in LOCAL_WORLD_ALIGNED (module docstring)."""
    poses = _child_poses(model, q)
    rot_w, pos_w = cs.SX.eye(3), cs.SX.zeros(3)
    z, o = [], []
    for rot, p in poses:
        pos_w = pos_w + rot_w @ p
        rot_w = rot_w @ rot
        z.append(rot_w @ cs.DM(model.axes[len(z)]))
        o.append(pos_w)
    pe = pos_w + rot_w @ cs.DM(model.ee_pos)
    re = rot_w @ cs.DM(model.ee_rot)
    jac = cs.SX.zeros(NX, NQ)
    for k in range(NQ):
        jac[0:3, k] = cs.cross(z[k], pe - o[k])
        jac[3:6, k] = z[k]
    # Rates: ω_k, origin velocities ȯ_k (ȯ_0 = 0: joint 1 sits on the base), ż_k = ω_{k−1} × z_k.
    w = cs.SX.zeros(3)
    od = [cs.SX.zeros(3)]
    zd = []
    for k in range(NQ):
        if k > 0:
            od.append(od[k - 1] + cs.cross(w, o[k] - o[k - 1]))
        zd.append(cs.cross(w, z[k]))
        w = w + z[k] * dq[k]
    pe_dot = od[-1] + cs.cross(w, pe - o[-1])
    jdq_lin = cs.SX.zeros(3)
    jdq_ang = cs.SX.zeros(3)
    for k in range(NQ):
        jdq_lin = jdq_lin + dq[k] * (cs.cross(zd[k], pe - o[k]) + cs.cross(z[k], pe_dot - od[k]))
        jdq_ang = jdq_ang + dq[k] * zd[k]
    return pe, re, jac, cs.vertcat(jdq_lin, jdq_ang)


# --- operational space (eq. 44) ----------------------------------------------------------------------------
def _cholesky(a: cs.SX) -> list[list[cs.SX]]:
    """Lower factor of an SPD matrix (reads the lower triangle), as nested lists of scalars."""
    n = a.shape[0]
    low = [[cs.SX(0)] * n for _ in range(n)]
    for j in range(n):
        s = a[j, j] - sum((low[j][k] ** 2 for k in range(j)), cs.SX(0))
        low[j][j] = cs.sqrt(s)
        for i in range(j + 1, n):
            low[i][j] = (a[i, j] - sum((low[i][k] * low[j][k] for k in range(j)), cs.SX(0))) / low[j][j]
    return low


def _chol_solve(low: list[list[cs.SX]], b: cs.SX) -> cs.SX:
    """Solve L Lᵀ X = B column by column."""
    n, m = b.shape
    x = cs.SX.zeros(n, m)
    for c in range(m):
        y = [cs.SX(0)] * n
        for i in range(n):
            y[i] = (b[i, c] - sum((low[i][k] * y[k] for k in range(i)), cs.SX(0))) / low[i][i]
        for i in reversed(range(n)):
            y[i] = (y[i] - sum((low[k][i] * y[k] for k in range(i + 1, n)), cs.SX(0))) / low[i][i]
        for i in range(n):
            x[i, c] = y[i]
    return x


def opspace(mass: cs.SX, nle: cs.SX, grav: cs.SX, jac: cs.SX, jdq: cs.SX) -> dict[str, cs.SX]:
    """Λ, Λ⁻¹, μ, p, J̄ and N of eqs. 44–45 (module docstring)."""
    x = _chol_solve(_cholesky(mass), jac.T)  # M⁻¹ Jᵀ (7, 6)
    lam_inv = jac @ x
    lam_inv = 0.5 * (lam_inv + lam_inv.T)
    lam = _chol_solve(_cholesky(lam_inv), cs.SX.eye(NX))
    lam = 0.5 * (lam + lam.T)
    jbar = x @ lam
    return {
        "lam": lam, "lam_inv": lam_inv,
        "mu": jbar.T @ (nle - grav) - lam @ jdq, "p": jbar.T @ grav,
        "jbar": jbar, "null": cs.SX.eye(NQ) - jac.T @ jbar.T,
    }


def manifest_inputs() -> dict[str, dict[str, str]]:
    """The pinned URDF this artifact is written for, recorded in its manifest (``codegen/emit.py``)."""
    return {"urdf": {"distribution": urdf.URDF_DISTRIBUTION, "version": urdf.URDF_VERSION,
                     "path": urdf.URDF_IN_DISTRIBUTION, "sha256": urdf.URDF_SHA256}}


def functions(cfg: CodegenConfig) -> list[cs.Function]:
    """``<model>_dynamics``, ``<model>_kinematics`` and ``<model>_opspace`` (module docstring)."""
    model = parse_urdf()
    q, dq = cs.SX.sym("q", NQ), cs.SX.sym("dq", NQ)
    zero = cs.SX.zeros(NQ)
    mass, nle, grav = crba(model, q), rnea(model, q, dq, zero, GRAVITY), rnea(model, q, zero, zero, GRAVITY)
    dyn = cs.Function(cfg.name("dynamics"), [q, dq], [mass, nle, grav], ["q", "dq"], ["M", "nle", "g"])
    pe, re, jac, jdq = ee_kinematics(model, q, dq)
    kin = cs.Function(cfg.name("kinematics"), [q, dq], [pe, re, jac, jdq], ["q", "dq"],
                      ["pos", "rot", "jac", "jdot_dq"])
    ops = opspace(mass, nle, grav, jac, jdq)
    names = ["lam", "lam_inv", "mu", "p", "jbar", "null"]
    osp = cs.Function(cfg.name("opspace"), [q, dq], [ops[k] for k in names], ["q", "dq"], names)
    return [dyn, kin, osp]
