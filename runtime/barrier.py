"""Records and small formulas shared by the 2D and 3D directional projection CBFs (paper section V).

State conventions (world frame W, SI units):
- position: the body's reference point (its centroid, eq. 33) in W [m];
- orientation: in 2D the heading angle [rad]; in 3D a rotation matrix ᵂR_body. Orientation gradients in 3D
  are with respect to a world-frame rotation perturbation ω, R ← exp([ω]×) R (as in eq. 46), so that
  dh/dt = ⟨∂h/∂ω, angular velocity (world frame)⟩;
- velocity: the linear velocity of the reference point in W [m/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BodyGradient:
    """Gradient of α* with respect to one body's state (see the module docstring for conventions).

    Attributes
    ----------
    position : (d,) array, ∂α*/∂r [1/m]
    orientation : (1,) array in 2D (∂α*/∂heading, 1/rad), (3,) in 3D (∂α*/∂ω, world frame)
    velocity : (d,) array, ∂α*/∂v [s/m]
    """

    position: Array
    orientation: Array
    velocity: Array


@dataclass(frozen=True)
class BodyRates:
    """Time derivatives of one body's state, or their sensitivity to the control.

    For drift terms each field is a vector; for input terms each field is a (dim, m) matrix whose product with
    u gives the rate. ``orientation`` is the heading rate (1,) in 2D or the world angular velocity (3,) in 3D.
    """

    position: Array
    orientation: Array
    velocity: Array


@dataclass(frozen=True)
class CbfEvaluation:
    """One evaluation of a directional projection CBF h = α* − α0 (eq. 36).

    Attributes
    ----------
    h : float
        α* − α0. Meaningful for the safety condition only when ``active``.
    alpha : float
        α* of the projected shapes (eq. 32 in 3D, eq. 42 in 2D), dimensionless.
    alpha0 : float
        Threshold α0 (eq. 37 or a constant).
    alpha0_dot : float
        dα0/dt [1/s] along the current motion (analytic by default, eq. 38 on request).
    d_min : float
        Minimum distance between the bodies [m] (0 when they overlap).
    active : bool
        Trigger ⟨x_rel, v_rel⟩ ≤ 0 holds and |v_rel| is above the documented floor.
    grad_a, grad_b : BodyGradient
        Gradients of α* with respect to each body's state (zero when inactive).
    """

    h: float
    alpha: float
    alpha0: float
    alpha0_dot: float
    d_min: float
    active: bool
    grad_a: BodyGradient
    grad_b: BodyGradient
    timings: dict[str, float] = field(default_factory=dict)

    def dh_dt(self, rates_a: BodyRates, rates_b: BodyRates) -> Array | float:
        """dh/dt (eq. 40) for given state rates of both bodies.

        Passing drift rates (vectors) gives L_f h (a float, α̇0 included); passing input matrices (zero
        ``alpha0_dot`` is not subtracted then) is done by :func:`lie_derivatives`.
        """
        return _contract(self.grad_a, rates_a) + _contract(self.grad_b, rates_b) - self.alpha0_dot


def _contract(g: BodyGradient, r: BodyRates) -> Array | float:
    return g.position @ r.position + g.orientation @ r.orientation + g.velocity @ r.velocity


def lie_derivatives(
    ev: CbfEvaluation,
    drift_a: BodyRates,
    drift_b: BodyRates,
    input_a: BodyRates,
) -> tuple[float, Array]:
    """Split dh/dt into L_f h + L_g h u for a controlled body A and an uncontrolled body B (eqs. 6, 40).

    Parameters
    ----------
    ev
        The evaluation at the current state.
    drift_a, drift_b
        State rates of A and B with u = 0 (for B: its actual rates).
    input_a
        Matrices mapping u to A's state rates (position rate usually zero: ẋ1 = x2 carries no input).

    Returns
    -------
    lf : float
        L_f h, including −α̇0.
    lg : (m,) array
        L_g h.
    """
    lf = float(ev.dh_dt(drift_a, drift_b))
    lg = np.asarray(_contract(ev.grad_a, input_a), dtype=float).ravel()
    return lf, lg


@dataclass(frozen=True)
class Alpha0Schedule:
    """α0 = exp(−τ·d_min) + δ (eq. 37), or a constant α0.

    Deviation from the paper: the text after eq. 36 claims α* > α0 > 1 + δ, which contradicts eq. 37 (there
    α0 ≤ 1 + δ, with equality at contact). We implement eq. 37 as written: the threshold rises towards 1 + δ
    as the bodies approach, so the constraint tightens with proximity.

    Parameters
    ----------
    tau : float
        Decay rate τ [1/m] (> 0).
    delta : float
        Offset δ (≥ 0), dimensionless.
    constant : float or None
        If given, α0 is this constant and α̇0 = 0.
    """

    tau: float = 1.0
    delta: float = 0.0
    constant: float | None = None

    def __post_init__(self) -> None:
        if self.constant is None and not (self.tau > 0 and math.isfinite(self.tau)):
            raise ValueError(f"tau must be a positive finite number, got {self.tau!r}")
        if not (self.delta >= 0 and math.isfinite(self.delta)):
            raise ValueError(f"delta must be a non-negative finite number, got {self.delta!r}")
        if self.constant is not None and not (self.constant > 0 and math.isfinite(self.constant)):
            raise ValueError(f"constant alpha0 must be positive and finite, got {self.constant!r}")

    def value(self, d_min: float) -> float:
        """α0 for a minimum distance d_min [m] (eq. 37)."""
        if self.constant is not None:
            return self.constant
        return math.exp(-self.tau * max(d_min, 0.0)) + self.delta

    def rate(self, d_min: float, d_min_dot: float) -> float:
        """Analytic dα0/dt = −τ·exp(−τ·d_min)·ḋ_min [1/s]."""
        if self.constant is not None:
            return 0.0
        return -self.tau * math.exp(-self.tau * max(d_min, 0.0)) * d_min_dot

    def rate_finite_difference(self, d_now: float, d_next: float, dt: float) -> float:
        """dα0/dt by the paper's forward difference (eq. 38) from distances dt apart."""
        return (self.value(d_next) - self.value(d_now)) / dt
