"""Baseline (a) of issue 11 in 3D: the distance of bounding spheres as a second-order HOCBF.

References
----------
W. Xiao and C. Belta, "High-order control barrier functions", IEEE Trans. Automatic Control 67(7), 2022.

Definition (world frame W, SI units). Body A (a robot body) is covered by the sphere of radius r_A
centred at its reference point p_A (for a box: half its diagonal about its centroid, so the sphere
contains the box); obstacle B likewise (r_B about p_B). With a margin m ≥ 0 [m],

    h = |Δ| − r_A − r_B − m,   Δ = p_A − p_B,

is at most the bodies' distance minus m, so h ≥ 0 keeps them apart. h does not depend on either body's
orientation and has relative degree 2 (the input enters through v̇_A); the first HOCBF function

    ψ = ḣ + γ1 h,   ḣ = ⟨n, Δ̇⟩,   n = Δ/|Δ|,   Δ̇ = v_A − v_B,

has relative degree 1, and the CBF-QP imposes ψ̇ ≥ −γ ψ (γ = the QP's gain). Its gradient, exact:

    ∂ψ/∂p_A = P Δ̇ + γ1 n,   P = (I − n nᵀ)/|Δ|,   ∂ψ/∂v_A = n,   ∂ψ/∂ω_A = 0,
    ∂ψ/∂p_B = −(P Δ̇ + γ1 n),   ∂ψ/∂v_B = −n,   ∂ψ/∂ω_B = 0,

so that ψ̇ = ⟨P Δ̇ + γ1 n, Δ̇⟩ + ⟨n, v̇_A − v̇_B⟩ = ḧ + γ1 ḣ by :func:`runtime.barriers.barrier.lie_derivatives`.
With ψ(0) ≥ 0 and h(0) ≥ 0 the HOCBF keeps h ≥ 0 (Xiao & Belta, Thm. 4). The constraint is imposed at every
step (no trigger): the record's ``active`` is always True, α = ψ, α0 = α̇0 = 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from runtime.barriers.barrier import CbfEvaluation
from runtime.barriers.baselines.circles import non_negative, positive
from runtime.barriers.baselines.spheres import sphere_radius, sphere_record, sphere_states

_TINY = 1e-12  # |Δ| [m] below which the centres coincide: n is taken as +x and P as 0 (one-sided choice)


class DistanceHocbf3D:
    """ψ = ḣ + γ1 h of the bounding-sphere distance (module docstring), behind the 3D DP-CBF's
    ``evaluate`` interface.

    Parameters
    ----------
    radius_a, radius_b : float
        Sphere radii r_A, r_B [m], ≥ 0.
    gamma1 : float
        γ1 > 0 [1/s].
    margin : float
        m ≥ 0 [m] subtracted from the sphere clearance.

    Raises
    ------
    InvalidParameterError
        A radius or the margin not finite and ≥ 0, gamma1 not > 0.
    """

    def __init__(self, radius_a: float, radius_b: float, gamma1: float = 5.0, *, margin: float = 0.0) -> None:
        self.gamma1, self.margin = positive("gamma1", gamma1), non_negative("margin", margin)
        self.radius = sphere_radius(radius_a, radius_b, self.margin)

    def evaluate(self, pos_a: Any, rot_a: Any, vel_a: Any, pos_b: Any, rot_b: Any, vel_b: Any,
                 *, omega_a: Any = None) -> CbfEvaluation:
        """ψ and its gradient (module docstring); ``d_min`` is the sphere clearance max(h, 0) [m].

        The orientations and ``omega_a`` are accepted for the interface and unused (ψ depends on neither).

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 3-vector of real numbers.
        NonFiniteInputError
            One is NaN or inf.
        """
        pa, va, pb, vb = sphere_states(pos_a, vel_a, pos_b, vel_b)
        d, dd = pa - pb, va - vb
        rho = float(np.linalg.norm(d))
        n = d / rho if rho > _TINY else np.array((1.0, 0.0, 0.0))
        hdot = float(n @ dd)
        h = rho - self.radius
        pdd = (dd - n * hdot) / rho if rho > _TINY else np.zeros(3)
        return sphere_record(hdot + self.gamma1 * h, max(h, 0.0), pdd + self.gamma1 * n, n)
