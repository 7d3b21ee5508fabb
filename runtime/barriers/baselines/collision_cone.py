"""Baseline (b) of issue 11: the collision-cone CBF (C3BF) on bounding circles.

Reference
---------
P. Thontepu, B. G. Goswami, M. Tayal, N. Singh, S. Sundar P. S., S. Sundar M. G., S. Sundaram,
V. Katewa, S. Kolathaya, "Collision cone control barrier functions for kinematic obstacle avoidance in
UGVs", Indian Control Conference 2023 (arXiv:2209.11524), eq. (7).

Definition (world frame W, SI units). Both bodies are replaced by their bounding circles centred at their
reference points (radii r_A, r_B; :func:`runtime.barriers.baselines.circles.bounding_circle`), r = r_A + r_B
+ m with a margin m ≥ 0. With p = p_B − p_A and v = v_B − v_A (as x_rel, v_rel of eq. 33),

    h = ⟨p, v⟩ + |v| |p| cos φ = ⟨p, v⟩ + |v| √(|p|² − r²),

h ≥ 0 iff v_rel points outside the cone of directions from B that hit the disc of radius r around A
(cos φ = √(|p|² − r²)/|p|, the cone's half-angle φ). Documented choices: |v| is smoothed to
√(|v|² + ε²) − ε (ε = ``smoothing`` [m/s]; ≤ |v|, so h only decreases, and h is smooth at v = 0), and inside
the disc (|p| ≤ r, where the cone is undefined) the root is clamped at 0, so h = ⟨p, v⟩ (separating velocity
required) with the root's gradient 0 there. The gradients (exact wherever |p| > r):

    ∂h/∂p = v + |v|_ε p/√(|p|² − r²),    ∂h/∂v = p + √(|p|² − r²) v/√(|v|² + ε²),

and ∂h/∂p_A = −∂h/∂p, ∂h/∂v_A = −∂h/∂v, ∂h/∂p_B = ∂h/∂p, ∂h/∂v_B = ∂h/∂v, no heading terms. h depends on
v_A, so for the unicycle it has relative degree 1 through the acceleration (eq. 5). Imposed at every step.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from runtime.barriers.barrier import Array, BodyGradient, CbfEvaluation, fast_record
from runtime.barriers.baselines.circles import PolygonPair, bounding_circle, non_negative, positive, state
from runtime.errors import InvalidParameterError
from runtime.geometry.distance2d import DistanceResult

DEFAULT_SMOOTHING = 1e-3  # ε of |v|_ε [m/s]
_ZERO1 = np.zeros(1)


def cone_terms(p: Array, v: Array, r: float, eps: float) -> tuple[float, Array, Array, float]:
    """(h, ∂h/∂p, ∂h/∂v, max(|p| − r, 0)) of the module docstring for p = p_B − p_A, v = v_B − v_A in any
    dimension (the 2D barrier and its 3D form :mod:`runtime.barriers.baselines.collision_cone3d`)."""
    pn2 = float(p @ p)
    sv = math.sqrt(float(v @ v) + eps * eps)
    vn = sv - eps  # |v|_ε
    root = math.sqrt(pn2 - r * r) if pn2 > r * r else 0.0
    h = float(p @ v) + vn * root
    dp = v + (vn / root) * p if root > 0.0 else v.copy()
    dv = p + (root / sv) * v
    return h, dp, dv, max(math.sqrt(pn2) - r, 0.0)


class CollisionConeCbf2D:
    """C3BF h = ⟨p, v⟩ + |v|_ε √(|p|² − r²) between bounding circles (module docstring).

    Parameters
    ----------
    shape_a, shape_b : (N, 2) array-like
        Convex body-frame vertices [m] of the robot and the obstacle (their reference points are the circle
        centres).
    margin : float
        m ≥ 0 [m] added to the sum of the radii.
    smoothing : float
        ε > 0 [m/s] of the smoothed relative speed.

    Raises
    ------
    InvalidParameterError
        margin not ≥ 0 or smoothing not > 0.
    GeometryError
        A shape is not a convex polygon.
    """

    def __init__(self, shape_a: ArrayLike, shape_b: ArrayLike, *, margin: float = 0.0,
                 smoothing: float = DEFAULT_SMOOTHING) -> None:
        self.polygons = PolygonPair(shape_a, shape_b)
        self.margin = non_negative("margin", margin)
        self.smoothing = positive("smoothing", smoothing)
        ra, rb = bounding_circle(self.polygons.shape_a), bounding_circle(self.polygons.shape_b)
        self.radius = ra.radius + rb.radius + self.margin

    def distance(self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
                 ) -> DistanceResult:
        """Exact polygon distance at the given poses [m] (not the circles')."""
        return self.polygons.distance(pos_a, heading_a, pos_b, heading_b)

    def evaluate(self, pos_a: ArrayLike, heading_a: float, vel_a: ArrayLike, pos_b: ArrayLike,
                 heading_b: float, vel_b: ArrayLike, *, heading_rate_a: float = 0.0,
                 heading_rate_b: float = 0.0) -> CbfEvaluation:
        """h and its gradient (module docstring); ``d_min`` is the circle clearance |p| − r (≥ 0).

        Headings and heading rates are accepted for the interface; h does not depend on them.

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 2-vector, a heading or rate not a real number.
        NonFiniteInputError
            Any input is NaN or inf.
        """
        pa, _, va, pb, _, vb, _ = state(pos_a, heading_a, vel_a, pos_b, heading_b, vel_b, heading_rate_b)
        h, dp, dv, d_min = cone_terms(pb - pa, vb - va, self.radius, self.smoothing)
        if not math.isfinite(h):
            raise InvalidParameterError("the state is too large: h is not finite", h=h)
        ga = fast_record(BodyGradient, {"position": -dp, "orientation": _ZERO1, "velocity": -dv})
        gb = fast_record(BodyGradient, {"position": dp, "orientation": _ZERO1, "velocity": dv})
        return fast_record(CbfEvaluation, {
            "h": h, "alpha": h, "alpha0": 0.0, "alpha0_dot": 0.0, "d_min": d_min,
            "active": True, "grad_a": ga, "grad_b": gb, "timings": {}, "alpha0_dot_omega_a": 0.0,
            "omega_a": 0.0, "one_sided": ()})
