"""Kinematics of every guarded Panda body for the CBF rows of Simulation 2 (issue 15 item 1).

Bodies: the carried block (a box at ``panda_hand_tcp``) and the oriented collision boxes of the URDF links
(:mod:`runtime.robots.bodies`). A body's barrier state is its box centroid r_b, orientation ᵂR_b, centroid
velocity v_b and world angular velocity ω_b, all in W; for the CBF rows also the linear-velocity Jacobian
J_b (3 × 7, v_b = J_b q̇), the angular one and the bias a_b⁰ = J̇_b q̇ (classical acceleration of the centroid
at q̈ = 0), so that v̇_b = J_b q̈ + a_b⁰.

Two sources, checked against each other in the tests:

* Bodies rigid to E = ``panda_hand_tcp`` (block, hand, fingers, link 7: all children of joint 7) use the
  generated terms of E only (eq. 46): with ᵂr = ᵂR_E ᴱp_b, J_b = J_v − [ᵂr]× J_ω, ω_b = ω_E and
  a_b⁰ = (J̇q̇)_v + (J̇q̇)_ω × ᵂr + ω × (ω × ᵂr), and the angular bias (J̇q̇)_ω.
* The other links (1–6) use Pinocchio's frame Jacobians (LOCAL_WORLD_ALIGNED) and classical frame
  accelerations at q̈ = 0, on frames added at their box centroids (numeric; no casadi).

Bounding spheres: centre r_b, radius = half the box diagonal (the sphere contains the box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array
from runtime.geometry.polytope import ConvexPolytope
from runtime.robots.bodies import CollisionBox, collision_boxes
from runtime.robots.franka import FrankaTerms
from runtime.robots.urdf import EE_FRAME

BLOCK = "block"
#: Children of joint 7: rigid to E, their Jacobians from E's (eq. 46).
EE_RIGID = ("panda_link7", "panda_hand", "panda_leftfinger", "panda_rightfinger")
#: Every body the controller can guard, in this order (link 0 is the fixed base: no control authority).
ALL_BODIES = (BLOCK, "panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7", "panda_link6",
              "panda_link5", "panda_link4", "panda_link3", "panda_link2", "panda_link1")


def skew(v: Array) -> Array:
    """[v]× (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class BodyKinematics:
    """One body at one state (W, SI). ``jac`` (6, 7): linear rows then angular rows at the centroid;
    ``bias`` (3,) J̇_b q̇ (linear, classical); ``bias_angular`` (3,) the angular J̇_ω q̇ (ω̇_b = J_ω q̈ +
    bias_angular: (J̇q̇)_ω of E for E-rigid bodies, the frame's classical angular acceleration at q̈ = 0
    otherwise)."""

    pos: Array
    rot: Array
    vel: Array
    omega: Array
    jac: Array
    bias: Array
    bias_angular: Array | None = None


@dataclass(frozen=True)
class GuardedBody:
    """A body of the barrier set: its box, bounding radius and where its box sits.

    ``offset``: for E-rigid bodies the box centroid ᴱp_b [m] and axes ᴱR_b in E; ``frame``: otherwise the
    Pinocchio frame id at the box centroid.
    """

    name: str
    shape: ConvexPolytope
    size: Array
    radius: float
    ee_pos: Array | None
    ee_rot: Array | None
    frame: int | None


class ArmBodies:
    """Geometry and kinematics of the guarded bodies (module docstring).

    Parameters
    ----------
    names : sequence of str
        Bodies to guard, from :data:`ALL_BODIES`.
    block_size : (3,) array
        The carried block's sides [m], centred at E along E's axes.
    """

    def __init__(self, names: tuple[str, ...], block_size: Array) -> None:
        import pinocchio as pin

        from sims.franka.world import build_model

        self._pin = pin
        boxes: dict[str, CollisionBox] = collision_boxes()
        self.model = build_model()
        ee = self.model.getFrameId(EE_FRAME)
        data = self.model.createData()
        q0 = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, data, q0)
        o_e = data.oMf[ee]
        self.bodies: list[GuardedBody] = []
        for name in names:
            if name == BLOCK:
                size = np.asarray(block_size, dtype=float)
                radius = float(0.5 * np.linalg.norm(size))
                self.bodies.append(GuardedBody(name, ConvexPolytope.box(*size), size, radius, np.zeros(3),
                                               np.eye(3), None))
                continue
            box = boxes[name]
            fid = self.model.getFrameId(name)
            link = self.model.frames[fid]
            place = link.placement * pin.SE3(box.axes, box.center)  # box frame in the parent joint
            shape = ConvexPolytope.box(*box.size)
            if name in EE_RIGID:
                rel = o_e.inverse() * data.oMf[fid] * pin.SE3(box.axes, box.center)
                self.bodies.append(GuardedBody(name, shape, box.size, box.radius,
                                               np.array(rel.translation), np.array(rel.rotation), None))
            else:
                new = self.model.addFrame(pin.Frame(f"{name}_box", link.parentJoint, fid, place,
                                                    pin.FrameType.OP_FRAME))
                self.bodies.append(GuardedBody(name, shape, box.size, box.radius, None, None, new))
        self.data = self.model.createData()
        self._ee = ee
        self._rigid = [i for i, b in enumerate(self.bodies) if b.ee_pos is not None]
        self._ee_offsets = np.array([self.bodies[i].ee_pos for i in self._rigid]).reshape(-1, 3)
        self._zero = np.zeros(self.model.nv)
        self._need_pin = any(b.frame is not None for b in self.bodies)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bodies)

    def centres(self, terms: FrankaTerms, q: Array) -> Array:
        """(n, 3) box centroids in W [m] (for the sphere pre-filter)."""
        out = np.empty((len(self.bodies), 3))
        if self._need_pin:
            self._pin.framesForwardKinematics(self.model, self.data, q)
        for i, b in enumerate(self.bodies):
            if b.ee_pos is not None:
                out[i] = terms.pos + terms.rot @ b.ee_pos
            else:
                out[i] = self.data.oMf[b.frame].translation
        return out

    def box_poses(self, q: Array, data: object, axes: bool = True) -> tuple[Array, Array | None]:
        """(n, 3) box centroids and, with ``axes``, (n, 3, 3) box axes of every body at q, in W, by
        Pinocchio forward kinematics alone (no generated terms) into ``data`` (a ``model.createData()``)."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, data, q)
        e = data.oMf[self._ee]  # type: ignore[attr-defined]
        re, pe = np.asarray(e.rotation), np.asarray(e.translation)
        pos = np.empty((len(self.bodies), 3))
        pos[self._rigid] = pe + self._ee_offsets @ re.T
        rot = np.empty((len(self.bodies), 3, 3)) if axes else None
        for i, b in enumerate(self.bodies):
            if b.ee_pos is not None and b.ee_rot is not None:
                if rot is not None:
                    rot[i] = re @ b.ee_rot
            else:
                m = data.oMf[b.frame]  # type: ignore[attr-defined]
                pos[i] = m.translation
                if rot is not None:
                    rot[i] = m.rotation
        return pos, rot

    def kinematics(self, terms: FrankaTerms, q: Array, dq: Array, which: list[int]) -> list[BodyKinematics]:
        """:class:`BodyKinematics` of the bodies ``which`` (indices) at (q, q̇)."""
        pin = self._pin
        if any(self.bodies[i].frame is not None for i in which):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.forwardKinematics(self.model, self.data, q, dq, self._zero)
            pin.updateFramePlacements(self.model, self.data)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        out = []
        jv, jw = terms.jac[:3], terms.jac[3:]
        v_e, w_e = terms.twist[:3], terms.twist[3:]
        bias_v, bias_w = terms.jdot_dq[:3], terms.jdot_dq[3:]
        for i in which:
            b = self.bodies[i]
            if b.ee_pos is not None and b.ee_rot is not None:
                r = terms.rot @ b.ee_pos
                sk = skew(r)
                jac = np.vstack([jv - sk @ jw, jw])
                bias = bias_v + np.cross(bias_w, r) + np.cross(w_e, np.cross(w_e, r))
                out.append(BodyKinematics(terms.pos + r, terms.rot @ b.ee_rot, v_e + np.cross(w_e, r), w_e,
                                          jac, bias, bias_w))
            else:
                m = self.data.oMf[b.frame]
                jac = pin.getFrameJacobian(self.model, self.data, b.frame, lwa)
                tw = jac @ dq
                acc = pin.getFrameClassicalAcceleration(self.model, self.data, b.frame, lwa)
                out.append(BodyKinematics(np.array(m.translation), np.array(m.rotation), tw[:3], tw[3:],
                                          np.array(jac), np.array(acc.linear), np.array(acc.angular)))
        return out
