"""Projection-frame rotation ᵂR_P(v) of the directional projection (paper eqs. 34–35), NumPy version.

The projection frame P has its z axis along the unit relative velocity v = (a, b, c) (eq. 33 normalised);
a world point p has P coordinates p' = ᵂR_Pᵀ p and its projection onto the plane ⟂ v is (p'_x, p'_y).

Branches
--------
- c ≥ −1/2: eq. 34, the rotation about the axis e_z × v taking e_z to v,
  R₃₄(v) = I + [e_z × v]× + [e_z × v]×² /(1 + c). Its third column is v.
- c < −1/2: deviation from the paper. Eq. 35 as printed is not a rotation with third column v (at
  v = (0, 0, −1) it puts v in its second row and its third column is (0, −1, 0)). We use instead
  R = D · R₃₄(D v) with D = diag(1, −1, −1) (a rotation by π about e_x). D v has third component −c > 1/2,
  so eq. 34 is well conditioned there, and R e_z = D (D v) = v because D² = I; det R = det D · det R₃₄ = 1.
  Written out, with s = 1 − c ≥ 3/2:

      R = [[1 − a²/s,  ab/s,         a],
           [−ab/s,    −(1 − b²/s),   b],
           [a,         −b,           c]].

  (The general form D · R₃₄(D v) · D' with any rotation D' about e_z also has third column v; we take
  D' = I.) Switching at c = −1/2 keeps both denominators ≥ 1/2, so the matrix entries and their
  derivatives stay bounded by small constants on the sphere.

The two branches differ by a rotation about v at the switch, i.e. by an in-plane rotation of the projected
picture. The minimum scaling factor α* is invariant under rigid motions of the plane (it depends on the
polygons only through their centroid-relative half-planes, eqs. 14–23), so α* and its gradient are
continuous across the switch even though ᵂR_P is not.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from runtime.errors import NonFiniteInputError, ProjectionError

Array = NDArray[np.float64]

#: Branch threshold on c = v_z: eq. 34 for c ≥ this value, the flipped form below it.
BRANCH_SWITCH = -0.5


def rotation_from_unit(v: Array) -> Array:
    """ᵂR_P for a unit vector v (eq. 34, flipped branch for v_z < −1/2).

    Parameters
    ----------
    v : (3,) array
        Unit direction in W (dimensionless). Not re-normalised: pass |v| = 1.

    Returns
    -------
    (3, 3) array
        Proper rotation (P → W) whose third column is v.
    """
    a, b, c = float(v[0]), float(v[1]), float(v[2])
    if c >= BRANCH_SWITCH:
        s = 1.0 + c
        return np.array(
            [
                [1.0 - a * a / s, -a * b / s, a],
                [-a * b / s, 1.0 - b * b / s, b],
                [-a, -b, c],
            ]
        )
    s = 1.0 - c
    return np.array(
        [
            [1.0 - a * a / s, a * b / s, a],
            [-a * b / s, -(1.0 - b * b / s), b],
            [a, -b, c],
        ]
    )


def unit_direction(v_rel: Array, floor: float = 0.0) -> tuple[Array, float]:
    """Normalise a relative velocity (eq. 33) for the projection.

    Parameters
    ----------
    v_rel : (3,) array
        Relative velocity v_B − v_A in W [m/s].
    floor : float
        Smallest accepted speed [m/s]; below it (or at zero) the direction is undefined.

    Returns
    -------
    u : (3,) unit vector
    speed : float, |v_rel| [m/s]

    Raises
    ------
    ProjectionError
        If |v_rel| ≤ floor or |v_rel| = 0.
    NonFiniteInputError
        If v_rel holds NaN or inf.
    """
    v = np.asarray(v_rel, dtype=float).reshape(3)
    if not np.all(np.isfinite(v)):
        raise NonFiniteInputError("relative velocity is not finite", v_rel=v.tolist())
    speed = float(np.sqrt(v @ v))
    if speed <= floor or speed == 0.0:
        raise ProjectionError(
            "relative velocity too small to define a projection direction", speed=speed, floor=floor
        )
    return v / speed, speed


def projection_rotation(v_rel: Array) -> Array:
    """ᵂR_P for a (not necessarily unit) relative velocity; raises ProjectionError at zero."""
    u, _ = unit_direction(v_rel)
    return rotation_from_unit(u)


def project_points(points_w: Array, rot_wp: Array) -> Array:
    """Plane coordinates (p'_x, p'_y) of world points, p' = ᵂR_Pᵀ p (text after eq. 35).

    Parameters
    ----------
    points_w : (K, 3) array, points in W [m]
    rot_wp : (3, 3) array, ᵂR_P

    Returns
    -------
    (K, 2) array [m]
    """
    out: Array = np.asarray(points_w, dtype=float) @ rot_wp[:, :2]
    return out


def skew(w: Array) -> Array:
    """[w]×, the matrix with [w]× x = w × x."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_so3(w: Array) -> Array:
    """exp([w]×) by Rodrigues' formula (rotation by |w| rad about w, world frame perturbations of eq. 46)."""
    w = np.asarray(w, dtype=float).reshape(3)
    th = float(np.sqrt(w @ w))
    k = skew(w)
    if th < 1e-8:
        return np.eye(3) + k + 0.5 * (k @ k)
    return np.eye(3) + (float(np.sin(th)) / th) * k + ((1.0 - float(np.cos(th))) / th**2) * (k @ k)
