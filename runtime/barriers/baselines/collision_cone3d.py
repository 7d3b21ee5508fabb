"""Baseline (b) of issue 11 in 3D: the collision-cone CBF (C3BF) on bounding spheres.

Reference
---------
P. Thontepu et al., "Collision cone control barrier functions for kinematic obstacle avoidance in UGVs",
Indian Control Conference 2023 (arXiv:2209.11524), eq. (7); the same construction in 3D (the cone of
directions from B that hit the ball of radius r around A).

Definition (world frame W, SI units), as the 2D form of :mod:`runtime.barriers.baselines.collision_cone`
with spheres for circles: both bodies are replaced by their bounding spheres centred at their reference
points (radii r_A, r_B), r = r_A + r_B + m with a margin m ≥ 0; with p = p_B − p_A and v = v_B − v_A,

    h = ⟨p, v⟩ + |v|_ε √(|p|² − r²),   |v|_ε = √(|v|² + ε²) − ε ≤ |v|,

h ≥ 0 iff v points outside the collision cone (half-angle φ, cos φ = √(|p|² − r²)/|p|). Inside the ball
(|p| ≤ r) the root is clamped at 0 (h = ⟨p, v⟩, a separating velocity required; the root's gradient 0).
Gradients (exact wherever |p| > r):

    ∂h/∂p = v + |v|_ε p/√(|p|² − r²),    ∂h/∂v = p + √(|p|² − r²) v/√(|v|² + ε²),

∂h/∂p_A = −∂h/∂p, ∂h/∂v_A = −∂h/∂v, ∂h/∂p_B = ∂h/∂p, ∂h/∂v_B = ∂h/∂v, no orientation terms. h has relative
degree 1 through the acceleration; imposed at every step (``active`` always True, α0 = α̇0 = 0).
"""

from __future__ import annotations

from typing import Any

from runtime.barriers.barrier import CbfEvaluation
from runtime.barriers.baselines.circles import non_negative, positive
from runtime.barriers.baselines.collision_cone import DEFAULT_SMOOTHING, cone_terms
from runtime.barriers.baselines.spheres import sphere_radius, sphere_record, sphere_states


class CollisionConeCbf3D:
    """C3BF h = ⟨p, v⟩ + |v|_ε √(|p|² − r²) between bounding spheres (module docstring).

    Parameters
    ----------
    radius_a, radius_b : float
        Sphere radii [m], ≥ 0.
    margin : float
        m ≥ 0 [m] added to the sum of the radii.
    smoothing : float
        ε > 0 [m/s] of the smoothed relative speed.

    Raises
    ------
    InvalidParameterError
        A radius or the margin not finite and ≥ 0, smoothing not > 0.
    """

    def __init__(self, radius_a: float, radius_b: float, *, margin: float = 0.0,
                 smoothing: float = DEFAULT_SMOOTHING) -> None:
        self.margin = non_negative("margin", margin)
        self.smoothing = positive("smoothing", smoothing)
        self.radius = sphere_radius(radius_a, radius_b, self.margin)

    def evaluate(self, pos_a: Any, rot_a: Any, vel_a: Any, pos_b: Any, rot_b: Any, vel_b: Any,
                 *, omega_a: Any = None) -> CbfEvaluation:
        """h and its gradient (module docstring); ``d_min`` is the sphere clearance max(|p| − r, 0) [m].

        The orientations and ``omega_a`` are accepted for the interface and unused.

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 3-vector of real numbers.
        NonFiniteInputError
            One is NaN or inf.
        """
        pa, va, pb, vb = sphere_states(pos_a, vel_a, pos_b, vel_b)
        h, dp, dv, d_min = cone_terms(pb - pa, vb - va, self.radius, self.smoothing)
        return sphere_record(h, d_min, -dp, -dv)  # ∂h/∂p_A = −∂h/∂p, ∂h/∂v_A = −∂h/∂v
