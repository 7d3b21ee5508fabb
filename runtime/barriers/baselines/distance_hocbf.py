"""Baseline (a) of issue 11: a distance CBF on covering circles as a second-order HOCBF.

References
----------
W. Xiao and C. Belta, "Control barrier functions for systems with high relative degree", IEEE CDC 2019;
"High-order control barrier functions", IEEE Trans. Automatic Control 67(7), 2022.

Definition (world frame W, SI units). Body A (the robot) is covered by its bounding circle centred at its
reference point p_A, radius r_A; body B (the obstacle) by n circles of radius r_B centred at
c_i = p_B + R(θ_B) o_i (:mod:`runtime.barriers.baselines.circles`, containment stated there). Per circle

    h_i = |Δ_i| − r_A − r_B − m,      Δ_i = p_A − c_i,    m ≥ 0 a margin [m],

which is ≤ the polygon distance minus m, so h_i ≥ 0 for all i keeps the polygons apart. A's circle is centred
at p_A so that h_i does not depend on θ_A: for the unicycle (θ̇ = u1, eq. 1) h_i then has relative degree 2
(through v̇ = u2 and the turning of v_A), and the first HOCBF function

    ψ_i = ḣ_i + γ1 h_i,    ḣ_i = ⟨n_i, v_A − ċ_i⟩,  n_i = Δ_i/|Δ_i|,  ċ_i = v_B + ω_B perp(R(θ_B) o_i),

has relative degree 1. The CBF-QP (eq. 41) then imposes ψ̇ ≥ −γ ψ (γ = the QP's gain) on
ψ = min_i ψ_i: the record's ``h`` is ψ and its gradient is that of the minimising circle (one-sided where
two tie), exact with respect to (position, heading, velocity) of both bodies:

    ∂ψ/∂p_A = P Δ̇ + γ1 n,  P = (I − n nᵀ)/|Δ|,   ∂ψ/∂θ_A = 0,   ∂ψ/∂v_A = n,
    ∂ψ/∂p_B = −(P Δ̇ + γ1 n),   ∂ψ/∂v_B = −n,
    ∂ψ/∂θ_B = −⟨P Δ̇ + γ1 n, perp(R o)⟩ + ω_B ⟨n, R o⟩.

ω_B (``heading_rate_b``) is a parameter of ψ, constant along the obstacle motions used (arcs). With both
ψ(0) ≥ 0 and h(0) ≥ 0 the HOCBF keeps h ≥ 0 (Xiao & Belta, Thm. 4); where ψ(0) < 0 the record shows it as an
activation with h < 0. The constraint is imposed at every step (no trigger).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from runtime.barriers.barrier import BodyGradient, CbfEvaluation, fast_record
from runtime.barriers.baselines.circles import (
    PolygonPair,
    bounding_circle,
    covering_circles,
    non_negative,
    positive,
    state,
)
from runtime.errors import InvalidParameterError
from runtime.geometry.distance2d import DistanceResult

_TINY = 1e-12  # |Δ| [m] below which the centres coincide: n is taken as +x and P as 0 (one-sided choice)


class DistanceHocbf2D:
    """ψ1 = ḣ + γ1 h of the circle distance (module docstring), behind the DP-CBF's evaluate interface.

    Parameters
    ----------
    shape_a, shape_b : (N, 2) array-like
        Convex body-frame vertices [m] of the robot and the obstacle.
    gamma1 : float
        γ1 > 0 [1/s] of ψ1 = ḣ + γ1 h.
    circles : int
        Number n ≥ 1 of circles covering the obstacle (1: its bounding box's circumscribed circle).
    margin : float
        m ≥ 0 [m] subtracted from the circle clearance.

    Raises
    ------
    InvalidParameterError
        gamma1 not > 0, circles not an integer ≥ 1, margin not ≥ 0.
    GeometryError
        A shape is not a convex polygon.
    """

    def __init__(self, shape_a: ArrayLike, shape_b: ArrayLike, gamma1: float = 1.0, *, circles: int = 1,
                 margin: float = 0.0) -> None:
        self.polygons = PolygonPair(shape_a, shape_b)
        self.gamma1, self.margin = positive("gamma1", gamma1), non_negative("margin", margin)
        self.cover_a = bounding_circle(self.polygons.shape_a)
        self.cover_b = covering_circles(self.polygons.shape_b, circles)
        self._r = self.cover_a.radius + self.cover_b.radius + self.margin

    def distance(self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
                 ) -> DistanceResult:
        """Exact polygon distance at the given poses [m] (not the circles')."""
        return self.polygons.distance(pos_a, heading_a, pos_b, heading_b)

    def clearance(self, pos_a: ArrayLike, pos_b: ArrayLike, heading_b: float) -> float:
        """min_i h_i [m]: the circle clearance minus the margin (module docstring)."""
        c = np.asarray(pos_b, dtype=float) + self.cover_b.offsets @ _rot(heading_b).T
        return float(np.min(np.hypot(*(np.asarray(pos_a, dtype=float) - c).T))) - self._r

    def evaluate(self, pos_a: ArrayLike, heading_a: float, vel_a: ArrayLike, pos_b: ArrayLike,
                 heading_b: float, vel_b: ArrayLike, *, heading_rate_a: float = 0.0,
                 heading_rate_b: float = 0.0) -> CbfEvaluation:
        """ψ = min_i ψ_i and its gradient (module docstring); ``d_min`` is the circle clearance (≥ 0).

        ``heading_rate_a`` is accepted for the interface and unused (h does not depend on θ_A).

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 2-vector, a heading or rate not a real number.
        NonFiniteInputError
            Any input is NaN or inf.
        """
        pa, _, va, pb, thb, vb, wb = state(pos_a, heading_a, vel_a, pos_b, heading_b, vel_b, heading_rate_b)
        ro = self.cover_b.offsets @ _rot(thb).T  # (n, 2) world offsets R o_i
        jro = np.column_stack((-ro[:, 1], ro[:, 0]))  # perp(R o_i) = ∂c_i/∂θ_B
        d = pa - (pb + ro)  # Δ_i
        rho = np.hypot(d[:, 0], d[:, 1])
        ddot = va - (vb + wb * jro)  # Δ̇_i
        safe = np.where(rho > _TINY, rho, 1.0)
        n = np.where((rho > _TINY)[:, None], d / safe[:, None], np.array((1.0, 0.0)))
        hdot = np.einsum("ij,ij->i", n, ddot)
        h = rho - self._r
        psi = hdot + self.gamma1 * h
        i = int(np.argmin(psi))
        ni, ddi = n[i], ddot[i]
        pdd = (ddi - ni * hdot[i]) / rho[i] if rho[i] > _TINY else np.zeros(2)
        gp = pdd + self.gamma1 * ni
        ga = fast_record(BodyGradient, {"position": gp, "orientation": np.zeros(1), "velocity": ni.copy()})
        gth = -float(gp @ jro[i]) + wb * float(ni @ ro[i])
        gb = fast_record(BodyGradient, {"position": -gp, "orientation": np.array((gth,)), "velocity": -ni})
        p = float(psi[i])
        if not math.isfinite(p):
            raise InvalidParameterError("the state is too large: psi is not finite", psi=p)
        return _record(p, max(float(h.min()), 0.0), ga, gb)


def _rot(th: float) -> Any:
    c, s = math.cos(th), math.sin(th)
    return np.array(((c, -s), (s, c)))


def _record(h: float, d_min: float, ga: BodyGradient, gb: BodyGradient) -> CbfEvaluation:
    """A CbfEvaluation imposed at every step with α = h and α0 = α̇0 = 0 (no projection, no threshold)."""
    return fast_record(CbfEvaluation, {
        "h": h, "alpha": h, "alpha0": 0.0, "alpha0_dot": 0.0, "d_min": d_min, "active": True, "grad_a": ga,
        "grad_b": gb, "timings": {}, "alpha0_dot_omega_a": 0.0, "omega_a": 0.0, "one_sided": ()})
