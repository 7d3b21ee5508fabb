"""The simulated world of Simulation 2: Pinocchio forward dynamics of the Panda and a coal referee.

Plant. ``pinocchio.aba`` on the arm model built from the same ``panda.urdf`` as ``codegen/franka.py`` (given
to both, with its pinned sha256 checked, by :mod:`runtime.robots.urdf`; read by Pinocchio's own parser,
fingers locked at :data:`LOCKED_JOINTS`), integrated with classical RK4 over each control step with the
torque held (zero-order hold, 1 kHz as on the real robot's torque interface). Commanded torques are
saturated at the URDF effort limits (87 N m for joints 1–4, 12 N m for 5–7), as the robot would; the steps
where that happens are counted. No joint friction.

Referee. The block (a box rigidly attached to ``panda_hand_tcp``, its pose from Pinocchio's forward
kinematics, not from the generated code) and the cube are ``coal.Box`` objects; the signed distance from
``coal.distance`` is the independent collision judgement (collision ⇔ distance ≤ 0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from runtime.barriers.barrier import Array
from runtime.geometry.distance3d import import_coal
from runtime.robots.urdf import ARM_JOINTS, EE_FRAME, LOCKED_JOINTS, pinned_urdf

__all__ = ["ARM_JOINTS", "EE_FRAME", "LOCKED_JOINTS", "PandaPlant", "Referee", "build_model", "urdf_path"]


def urdf_path() -> Path:
    """``panda.urdf`` of the installed ``example-robot-data``, checked against the pinned sha256."""
    return pinned_urdf()


def build_model() -> object:
    """The 7-joint Pinocchio model (fingers locked), gravity (0, 0, −9.81) m/s²."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(urdf_path()))
    ref = pin.neutral(full)
    for name, value in LOCKED_JOINTS.items():
        ref[full.joints[full.getJointId(name)].idx_q] = value
    model = pin.buildReducedModel(full, [full.getJointId(n) for n in LOCKED_JOINTS], ref)
    if tuple(model.names[1:]) != ARM_JOINTS:
        raise RuntimeError(f"unexpected joints in the reduced Panda model: {list(model.names[1:])}")
    return model


class PandaPlant:
    """Joint state (q, q̇) of the arm, advanced by Pinocchio's ABA.

    Parameters
    ----------
    q0 : (7,) array
        Initial joint angles [rad]; velocities start at zero.
    """

    def __init__(self, q0: Array) -> None:
        import pinocchio as pin

        self._pin = pin
        self.model = build_model()
        self.data = self.model.createData()
        self.ee_id = self.model.getFrameId(EE_FRAME)
        self.q = np.array(q0, dtype=float)
        self.dq = np.zeros(self.model.nv)
        self.effort_limit = np.array(self.model.effortLimit, dtype=float)

    def _accel(self, q: Array, dq: Array, tau: Array) -> Array:
        return self._pin.aba(self.model, self.data, q, dq, tau)

    def step(self, tau: Array, dt: float) -> bool:
        """Advance (q, q̇) by dt [s] with constant joint torques τ [N m] (RK4), saturated at the effort limits.

        Returns whether τ had to be saturated.
        """
        lim = self.effort_limit
        saturated = bool(np.any(np.abs(tau) > lim))
        if saturated:
            tau = np.clip(tau, -lim, lim)
        q, v = self.q, self.dq
        k1v = self._accel(q, v, tau)
        k1q = v
        k2v = self._accel(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v, tau)
        k2q = v + 0.5 * dt * k1v
        k3v = self._accel(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v, tau)
        k3q = v + 0.5 * dt * k2v
        k4v = self._accel(q + dt * k3q, v + dt * k3v, tau)
        k4q = v + dt * k3v
        self.q = q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        self.dq = v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return saturated

    def ee_pose(self, q: Array | None = None) -> tuple[Array, Array]:
        """(ᵂp, ᵂR) of ``panda_hand_tcp`` (the block frame) by Pinocchio's forward kinematics."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, self.q if q is None else q)
        m = self.data.oMf[self.ee_id]
        return np.array(m.translation), np.array(m.rotation)

    def joint_positions(self, q: Array | None = None) -> Array:
        """(8, 3) origins of joints 1–7 and of the TCP in W [m] (for drawing the arm)."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, self.q if q is None else q)
        pts = [np.array(self.data.oMi[j].translation) for j in range(1, self.model.njoints)]
        pts.append(np.array(self.data.oMf[self.ee_id].translation))
        return np.array(pts)


class Referee:
    """Signed distance between the block and the cube with ``coal`` (geometry built once).

    Parameters
    ----------
    block_size, obstacle_size : (3,) arrays
        Full side lengths [m].
    """

    def __init__(self, block_size: Array, obstacle_size: Array) -> None:
        coal = import_coal()
        self._coal = coal
        self._block = coal.Box(*map(float, block_size))
        self._cube = coal.Box(*map(float, obstacle_size))
        self._tf_a, self._tf_b = coal.Transform3s(), coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()

    def distance(self, pos_a: Array, rot_a: Array, pos_b: Array, rot_b: Array) -> float:
        """Signed distance [m] (≤ 0: the boxes touch or overlap)."""
        self._tf_a.setTranslation(pos_a)
        self._tf_a.setRotation(rot_a)
        self._tf_b.setTranslation(pos_b)
        self._tf_b.setRotation(rot_b)
        self._res.clear()
        coal = self._coal
        return float(coal.distance(self._block, self._tf_a, self._cube, self._tf_b, self._req, self._res))
