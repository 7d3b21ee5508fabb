"""The Panda's collision bodies as oriented boxes for the 3D DP-CBF (issue 15), read without coal or trimesh.

Source: the COLLISION elements of the pinned ``panda.urdf`` (:mod:`runtime.robots.urdf`): one binary STL mesh
per link ``panda_link0``–``panda_link7`` and ``panda_hand``, four boxes per finger. Each link's collision
points (all mesh vertices, or the eight corners of every box, in the URDF link frame) are enclosed in one
tight oriented box (:func:`fit_box`): the box contains every point, hence their convex hull, hence the mesh
(containment by construction, checked in the tests; the excess over the hull is stated by
:attr:`CollisionBox.volume`). A box is the polytope the generated 3D barrier takes (8 vertices ≤ k_max,
outlines ≤ 6 vertices ≤ n_max); a mesh hull has hundreds of vertices.

Frames: each :class:`CollisionBox` gives its centre ``center`` [m] and axes ``axes`` (columns, a proper
rotation) in its URDF link frame; the body frame of the barrier is that box frame (origin = centroid).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from runtime.errors import RobotDescriptionError
from runtime.robots.urdf import pinned_urdf

Array = NDArray[np.float64]
_PACKAGE = "package://"


@dataclass(frozen=True)
class CollisionBox:
    """A tight oriented box around one link's collision geometry.

    Attributes
    ----------
    link : str
        URDF link name.
    center : (3,) array
        Box centre in the link frame [m].
    axes : (3, 3) array
        Box axes in the link frame (columns; det = +1).
    size : (3,) array
        Full side lengths [m].
    points : (n, 3) array
        The collision points it encloses (link frame) [m].
    """

    link: str
    center: Array
    axes: Array
    size: Array
    points: Array

    @property
    def volume(self) -> float:
        """Box volume [m³]."""
        return float(np.prod(self.size))

    @property
    def radius(self) -> float:
        """Radius of the bounding sphere about the centre (half the diagonal) [m]."""
        return float(0.5 * np.linalg.norm(self.size))

    def contains_points(self, tol: float = 1e-12) -> bool:
        """Whether every enclosed point lies in the box (to ``tol`` [m])."""
        local = (self.points - self.center) @ self.axes
        return bool(np.all(np.abs(local) <= 0.5 * self.size + tol))


def rpy_matrix(r: float, p: float, y: float) -> Array:
    """URDF roll-pitch-yaw → rotation Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def read_stl(path: Path) -> Array:
    """Unique vertices (n, 3) of a binary STL file [file units]."""
    data = path.read_bytes()
    if len(data) < 84:
        raise RobotDescriptionError("STL file too short for a binary STL header", path=str(path))
    n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
    if len(data) != 84 + 50 * n:
        raise RobotDescriptionError("not a binary STL file (size disagrees with its triangle count)",
                                    path=str(path), triangles=n, size=len(data))
    rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    tri = np.frombuffer(data, dtype=rec, count=n, offset=84)["v"].reshape(-1, 3).astype(float)
    return np.unique(tri, axis=0)


def _origin(elem: ET.Element) -> tuple[Array, Array]:
    o = elem.find("origin")
    xyz = np.zeros(3) if o is None else np.array([float(s) for s in o.get("xyz", "0 0 0").split()])
    rpy = [0.0, 0.0, 0.0] if o is None else [float(s) for s in o.get("rpy", "0 0 0").split()]
    return xyz, rpy_matrix(*rpy)


def _box_corners(size: Array) -> Array:
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    out: Array = 0.5 * s * size
    return out


def collision_points(urdf: Path | None = None) -> dict[str, Array]:
    """Per URDF link, all collision points in the link frame [m] (mesh vertices, box corners)."""
    path = urdf or pinned_urdf()
    share = path.parents[4]  # package://example-robot-data/... lives under the prefix's share/
    out: dict[str, list[Array]] = {}
    for link in ET.parse(path).getroot().iter("link"):
        for col in link.findall("collision"):
            xyz, rot = _origin(col)
            geo = col.find("geometry")
            mesh = None if geo is None else geo.find("mesh")
            box = None if geo is None else geo.find("box")
            if mesh is not None:
                name = mesh.get("filename", "")
                file = share / name[len(_PACKAGE):] if name.startswith(_PACKAGE) else path.parent / name
                scale = np.array([float(s) for s in mesh.get("scale", "1 1 1").split()])
                local = read_stl(file) * scale
            elif box is not None:
                local = _box_corners(np.array([float(s) for s in box.get("size", "").split()]))
            else:
                raise RobotDescriptionError("collision geometry other than mesh or box",
                                            link=link.get("name"))
            out.setdefault(link.get("name", ""), []).append(local @ rot.T + xyz)
    return {k: np.vstack(v) for k, v in out.items()}


def _rotvec(w: Array) -> Array:
    th = float(np.linalg.norm(w))
    k: Array = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    out: Array = np.eye(3) + k
    if th >= 1e-12:
        out = np.eye(3) + math.sin(th) / th * k + (1 - math.cos(th)) / th**2 * (k @ k)
    return out


def _aligned(points: Array, axes: Array) -> tuple[float, Array, Array]:
    local: Array = points @ axes
    lo: Array = local.min(axis=0)
    hi: Array = local.max(axis=0)
    return float(np.prod(hi - lo)), lo, hi


def fit_box(link: str, points: Array) -> CollisionBox:
    """Smallest-volume oriented box found by a local search over rotations from the identity and the
    principal axes (Nelder-Mead on a rotation vector); it always contains every point."""
    from scipy.optimize import minimize

    c = points - points.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    if np.linalg.det(vecs) < 0:
        vecs[:, 0] = -vecs[:, 0]
    best_axes, best_vol = np.eye(3), _aligned(points, np.eye(3))[0]
    for start in (np.eye(3), vecs):
        res = minimize(lambda w, s=start: _aligned(points, s @ _rotvec(w))[0], np.zeros(3),
                       method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-12, "maxiter": 600})
        axes = start @ _rotvec(res.x)
        vol = _aligned(points, axes)[0]
        if vol < best_vol:
            best_axes, best_vol = axes, vol
    u, _, vt = np.linalg.svd(best_axes)  # re-orthonormalise the search's result
    best_axes = u @ vt
    _, lo, hi = _aligned(points, best_axes)
    return CollisionBox(link, best_axes @ (0.5 * (lo + hi)), best_axes, hi - lo, points)


def collision_boxes(urdf: Path | None = None) -> dict[str, CollisionBox]:
    """One :class:`CollisionBox` per URDF link with collision geometry (module docstring)."""
    return {link: fit_box(link, pts) for link, pts in collision_points(urdf).items()}
