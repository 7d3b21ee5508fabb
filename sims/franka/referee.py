"""Referee of every collision body of Simulation 2 (issue 15 item 2), independent of the controller's
geometry.

Geometry. Pinocchio's ``buildGeomFromUrdf`` reads the COLLISION geometry of the same ``panda.urdf``
(:mod:`runtime.robots.urdf`, sha256-pinned) on the full 9-joint model (fingers at their locked opening
:data:`~runtime.robots.urdf.LOCKED_JOINTS`): one mesh per link ``panda_link0``–``panda_link7`` and
``panda_hand``, four boxes per finger. Each mesh is replaced by its convex hull (coal / qhull) so that
GJK/EPA give exact signed distances, penetration depth included. The hull contains the mesh, so a hull
distance never exceeds the mesh's: no contact of a mesh is missed. The shipped meshes are convex up to
round-off by volume (hull volume / mesh volume − 1 ≤ 3e-4, :attr:`BodyReferee.hull_excess`, checked in the
tests). The carried block is a ``coal.Box`` of the scenario's size at ``panda_hand_tcp``; the obstacle a
``coal.Box`` at its pose in W. Nothing here uses ``runtime.geometry`` or the DP-CBF: the only shared facts
are the URDF and the scenario's sizes and poses.

Distance. ``pinocchio.computeDistances`` runs the forward kinematics and one coal GJK/EPA query per
(geometry, obstacle) pair with signed distances enabled: > 0 the separation [m], ≤ 0 contact (the
negative of the penetration depth). A body's distance is the minimum over its geometries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array
from runtime.errors import InvalidParameterError
from runtime.robots.urdf import ARM_JOINTS, EE_FRAME, LOCKED_JOINTS, pinned_urdf

BLOCK = "block"  # name of the carried block among the bodies
_OBSTACLE = "obstacle"


def _finite(name: str, x: Array, shape: tuple[int, ...], positive: bool = False) -> np.ndarray:
    """x as a float array of ``shape`` with finite (and, if asked, positive) entries, else a typed error."""
    a = np.asarray(x, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)) or (positive and not np.all(a > 0)):
        raise InvalidParameterError(
            f"{name} must be a finite{' positive' if positive else ''} array of shape {shape}",
            **{name: np.array2string(np.asarray(x))})
    return a


@dataclass(frozen=True)
class BodyDistances:
    """Signed distances of every body to the obstacle along a trajectory.

    Attributes
    ----------
    bodies : tuple of str
        URDF link names in URDF order, then :data:`BLOCK`.
    distance : (N, len(bodies)) array
        Signed distance body–obstacle [m] at each sample (≤ 0: contact).
    """

    bodies: tuple[str, ...]
    distance: Array

    def of(self, body: str) -> Array:
        """(N,) distance of one body [m]."""
        return self.distance[:, self.bodies.index(body)]


class BodyReferee:
    """Signed distance from every URDF collision body and the block to one box obstacle (module docstring).

    Parameters
    ----------
    block_size, obstacle_size : (3,) arrays
        Full side lengths of the carried block and of the obstacle box [m].
    """

    def __init__(self, block_size: Array, obstacle_size: Array) -> None:
        import coal
        import pinocchio as pin

        block_size = _finite("block_size", block_size, (3,), positive=True)
        obstacle_size = _finite("obstacle_size", obstacle_size, (3,), positive=True)
        self._pin = pin
        path = pinned_urdf()
        self.model = pin.buildModelFromUrdf(str(path))
        # package://example-robot-data/... resolves under the prefix's share/ folder (4 levels above).
        geom = pin.buildGeomFromUrdf(self.model, str(path), pin.GeometryType.COLLISION,
                                     package_dirs=[str(path.parents[4])])
        #: hull volume / mesh volume − 1 of each mesh (how far the hull is from the mesh; ≥ 0)
        self.hull_excess: dict[str, float] = {}
        for obj in geom.geometryObjects:
            if isinstance(obj.geometry, coal.BVHModelBase):
                mesh = obj.geometry
                mesh.buildConvexHull(True, "Qt")
                obj.geometry = mesh.convex
                self.hull_excess[obj.name] = float(obj.geometry.computeVolume() / mesh.computeVolume() - 1.0)
        tcp = self.model.getFrameId(EE_FRAME)
        frame = self.model.frames[tcp]
        geom.addGeometryObject(pin.GeometryObject(
            BLOCK, frame.parentJoint, tcp, frame.placement, coal.Box(*map(float, block_size))))
        self._obstacle = geom.addGeometryObject(pin.GeometryObject(
            _OBSTACLE, 0, 0, pin.SE3.Identity(), coal.Box(*map(float, obstacle_size))))
        robot = [i for i in range(geom.ngeoms) if i != self._obstacle]
        for i in robot:
            geom.addCollisionPair(pin.CollisionPair(i, self._obstacle))
        self.geom = geom
        names = [geom.geometryObjects[i].name for i in robot]
        links = [self.model.frames[geom.geometryObjects[i].parentFrame].name for i in robot]
        links[names.index(BLOCK)] = BLOCK
        self.bodies: tuple[str, ...] = tuple(dict.fromkeys(links))
        #: (pairs,) index into :attr:`bodies` of each collision pair
        self._body_of_pair = np.array([self.bodies.index(b) for b in links])
        self.data = self.model.createData()
        self.geom_data = geom.createData()
        for req in self.geom_data.distanceRequests:
            req.enable_signed_distance = True
        self._q = pin.neutral(self.model)
        self._arm_idx = [self.model.joints[self.model.getJointId(n)].idx_q for n in ARM_JOINTS]
        for name, value in LOCKED_JOINTS.items():
            self._q[self.model.joints[self.model.getJointId(name)].idx_q] = value

    def distances(self, q: Array, obstacle_pos: Array, obstacle_rot: Array) -> Array:
        """(len(bodies),) signed distances [m] at arm joint angles q (7,) [rad], obstacle pose in W."""
        pin = self._pin
        rot = _finite("obstacle_rot", obstacle_rot, (3, 3))
        pos = _finite("obstacle_pos", obstacle_pos, (3,))
        self.geom.geometryObjects[self._obstacle].placement = pin.SE3(rot, pos)
        self._q[self._arm_idx] = _finite("q", q, (len(ARM_JOINTS),))
        pin.computeDistances(self.model, self.data, self.geom, self.geom_data, self._q)
        d = np.array([r.min_distance for r in self.geom_data.distanceResults])
        out = np.full(len(self.bodies), np.inf)
        np.minimum.at(out, self._body_of_pair, d)
        return out

    def trajectory(self, q: Array, obstacle_pos: Array, obstacle_rot: Array) -> BodyDistances:
        """Distances at every sample of q (N, 7) [rad], against an obstacle at ``obstacle_pos`` in W: one
        position (3,) for a static obstacle, or one per sample (N, 3)."""
        qs = np.asarray(q, dtype=float)
        if qs.ndim != 2:
            raise InvalidParameterError("q must be an (N, 7) array of joint angles", q=str(qs.shape))
        p = np.asarray(obstacle_pos, dtype=float)
        if p.ndim == 2 and p.shape != (len(qs), 3):
            raise InvalidParameterError("obstacle_pos must be (3,) or one position per sample (N, 3)",
                                        obstacle_pos=str(p.shape))
        ps = p if p.ndim == 2 else [p] * len(qs)
        dist = np.array([self.distances(qk, pk, obstacle_rot) for qk, pk in zip(qs, ps, strict=True)])
        return BodyDistances(self.bodies, dist.reshape(len(qs), len(self.bodies)))
