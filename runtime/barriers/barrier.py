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
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from runtime.barriers.options import non_negative, positive
from runtime.errors import InvalidParameterError

Array = NDArray[np.float64]
_R = TypeVar("_R")
#: Largest decay rate τ [1/m] of eq. 37 accepted: τ·ḋ_min stays finite for any |ḋ_min| ≤ 1e150 m/s.
TAU_MAX = 1e150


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
    alpha0_dot_omega_a : float
        ∂α̇0/∂ω_A [dimensionless]: α̇0 is affine in A's angular rate ω_A (the witness points move with
        it), α̇0(ω) = alpha0_dot + alpha0_dot_omega_a·(ω − omega_a). 0 unless the barrier reports it (2D
        with ``couple_heading_rate``); :func:`lie_derivatives` then moves this term into L_g h.
    omega_a : float
        The ω_A [rad/s] that ``alpha0_dot`` was computed with.
    one_sided : tuple of (BodyGradient, BodyGradient)
        (grad_a, grad_b) of α* on each side of a switching direction near v_rel (3D ``kink_angle``,
        :mod:`runtime.barriers.kinks`): each is imposed as a row of its own, with this record's h and α̇0
        (:meth:`side`). Empty away from a kink or when the option is off.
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
    alpha0_dot_omega_a: float = 0.0
    omega_a: float = 0.0
    one_sided: tuple[tuple[BodyGradient, BodyGradient], ...] = ()

    def side(self, i: int) -> CbfEvaluation:
        """This record with the gradients of ``one_sided[i]`` (for :func:`lie_derivatives` of that row)."""
        ga, gb = self.one_sided[i]
        out = object.__new__(CbfEvaluation)
        out.__dict__.update(self.__dict__, grad_a=ga, grad_b=gb, one_sided=())
        return out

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

    L_f h = ⟨∂α/∂x_A, f_A⟩ + ⟨∂α/∂x_B, ẋ_B⟩ − α̇0 and L_g h = (∂α/∂x_A)ᵀ g_A, each inner product summed over
    the position, orientation and velocity parts. Where the record carries ∂α̇0/∂ω_A = s (a planar body
    A whose heading rate ω_A = f_θ + g_θ u is driven by the input), α̇0 is taken at that ω_A rather than
    at the ω_A it was computed with: L_f h −= s·(f_θ − ω_used) and L_g h −= s·g_θ (exact: α̇0 is affine
    in ω_A). Computed in plain floats (:func:`lie_derivatives_flat`);
    rates that are not plain vectors and matrices go through the NumPy form :meth:`CbfEvaluation.dh_dt`.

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
    try:
        lf, lg = lie_derivatives_flat(ev, flat_drift(drift_a), flat_drift(drift_b), flat_input(input_a))
    except (TypeError, ValueError, AttributeError):  # not plain vectors and matrices: let NumPy decide
        lf = float(ev.dh_dt(drift_a, drift_b))
        lg_np = np.asarray(_contract(ev.grad_a, input_a), dtype=float).ravel()
        s = ev.alpha0_dot_omega_a
        if s:
            lf -= s * (float(np.ravel(drift_a.orientation)[0]) - ev.omega_a)
            lg_np = lg_np - s * np.asarray(input_a.orientation, dtype=float).reshape(-1, lg_np.size)[0]
        return lf, lg_np
    return lf, np.array(lg, dtype=float)


def flat_gradient(g: BodyGradient) -> list[float]:
    """(position, orientation, velocity) of ``g`` as one plain-float list."""
    out: list[float] = g.position.tolist() + g.orientation.tolist() + g.velocity.tolist()
    return out


def flat_drift(r: BodyRates) -> list[float]:
    """Drift rates in the order of :func:`flat_gradient`, as one plain-float list."""
    try:
        out: list[float] = r.position.tolist() + r.orientation.tolist() + r.velocity.tolist()
        return out
    except AttributeError:  # fields given as sequences rather than arrays
        return _as_list(r.position) + _as_list(r.orientation) + _as_list(r.velocity)


def flat_input(r: BodyRates) -> list[tuple[float, ...]]:
    """Input matrices stacked in the order of :func:`flat_gradient`, as the m plain-float columns."""
    try:
        rows = r.position.tolist() + r.orientation.tolist() + r.velocity.tolist()
    except AttributeError:
        rows = _as_list(r.position) + _as_list(r.orientation) + _as_list(r.velocity)
    return list(zip(*rows, strict=True))


def lie_derivatives_flat(
    ev: CbfEvaluation, drift_a: Sequence[float], drift_b: Sequence[float], input_a: Sequence[Sequence[float]]
) -> tuple[float, list[float]]:
    """:func:`lie_derivatives` (eq. 40) on the plain-float forms above: (L_f h, L_g h as a list).

    For the per-step path, where NumPy's per-call overhead (~1 µs per operation on 2-vectors) would exceed
    the arithmetic: convert A's rates once per step (:func:`flat_drift`, :func:`flat_input`), then contract
    per obstacle. The sums run over the stacked (position, orientation, velocity) entries in order, so they
    agree with the NumPy form to rounding.

    Raises
    ------
    ValueError, TypeError, AttributeError
        Shapes that do not contract (a gradient and its rates differ in length, a rate is not a vector), or
        gradients that are not NumPy arrays.
    """
    a, b = ev.grad_a, ev.grad_b
    ga = a.position.tolist() + a.orientation.tolist() + a.velocity.tolist()  # flat_gradient, inlined
    gb = b.position.tolist() + b.orientation.tolist() + b.velocity.tolist()
    lf = dot(ga, drift_a) + dot(gb, drift_b) - ev.alpha0_dot
    # m = 2 without the comprehension (a function call in Python 3.11): the same dot products
    lg = [dot(ga, input_a[0]), dot(ga, input_a[1])] if len(input_a) == 2 else [dot(ga, c) for c in input_a]
    s = ev.alpha0_dot_omega_a
    if s:  # α̇0 at the commanded heading rate (docstring of lie_derivatives); A is planar: one θ entry
        io = len(a.position)
        lf -= s * (drift_a[io] - ev.omega_a)
        lg = [g - s * col[io] for g, col in zip(lg, input_a, strict=True)]
    return lf, lg


def _as_list(x: Any) -> list[Any]:
    out = x.tolist() if isinstance(x, np.ndarray) else np.asarray(x, dtype=float).tolist()
    if not isinstance(out, list):
        raise TypeError(f"expected a vector or matrix, got {x!r}")
    return out


def dot(a: Sequence[float], b: Sequence[float]) -> float:
    """a · b of two plain-float sequences of equal length, left to right: the per-step helper of the Lie
    derivatives here and of the CBF-QP rows (:mod:`runtime.control.problem`)."""
    n = len(a)
    if len(b) != n:
        raise InvalidParameterError(f"cannot contract lengths {n} and {len(b)}")
    if n == 2:  # m = 2 (the unicycle's inputs): the same sum, unrolled
        return a[0] * b[0] + a[1] * b[1]
    if n == 5:  # a 2D body state (p, θ, v): the same sum, unrolled
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]
    s = 0.0
    for i in range(n):  # indexing beats zip(strict=True) by ~40 % on these short lists
        s += a[i] * b[i]
    return s


def fast_record(cls: type[_R], values: dict[str, Any]) -> _R:
    """An instance of the frozen dataclass ``cls`` with every field given in ``values``, built without
    ``__init__`` (whose per-field ``object.__setattr__`` costs ~0.1 µs a field on the per-step path).

    The caller supplies every field (defaults, validation and ``__post_init__`` are not applied); use only
    for records without ``__post_init__`` (:class:`BodyGradient`, :class:`CbfEvaluation`, step records).
    """
    obj = object.__new__(cls)
    obj.__dict__.update(values)
    return obj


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
        if self.constant is None:
            tau = positive("tau", self.tau)
            if tau > TAU_MAX:  # α̇0 = −τ e^{−τ d} ḋ would overflow for ordinary rates
                raise InvalidParameterError(f"tau must be at most {TAU_MAX:g} 1/m", tau=self.tau)
            object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "delta", non_negative("delta", self.delta))
        if self.constant is not None:
            object.__setattr__(self, "constant", positive("alpha0", self.constant))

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
