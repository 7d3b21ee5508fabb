"""Records of the CBF-QP safety filter: body states and obstacle terms in, step and solution records out,
and the statuses of the fallback chain (see :mod:`runtime.control.chain`).

World frame W, SI units throughout (as in :mod:`runtime.barriers.barrier`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final, Literal, Protocol

from runtime.barriers.barrier import Array, BodyRates, CbfEvaluation

#: The link of the fallback chain that delivered u (strings, so records and logs stay plain data).
Status = Literal["reference_feasible", "optimal", "feasible_inexact", "relaxed", "brake"]
STATUS_REFERENCE: Final = "reference_feasible"  # u_ref satisfies every active row and the box: exact optimum
STATUS_OPTIMAL: Final = "optimal"  # the hard QP (eq. 41), converged or refined, and checked
STATUS_INEXACT: Final = "feasible_inexact"  # OSQP stopped early; its iterate passes the row check
STATUS_RELAXED: Final = "relaxed"  # the slack-relaxed QP
STATUS_BRAKE: Final = "brake"  # the caller's braking input, clipped to the box
STATUSES: Final[tuple[Status, ...]] = (STATUS_REFERENCE, STATUS_OPTIMAL, STATUS_INEXACT, STATUS_RELAXED,
                                       STATUS_BRAKE)


class Barrier(Protocol):
    """What the controller needs from a barrier (e.g. ``DirectionalProjectionCbf2D``)."""

    def evaluate(self, pos_a: Any, orient_a: Any, vel_a: Any, pos_b: Any, orient_b: Any, vel_b: Any,
                 **kwargs: Any) -> CbfEvaluation: ...


@dataclass(frozen=True)
class BodyState:
    """Pose and velocity of a body in the world frame W: position [m], orientation (heading [rad] in 2D,
    rotation matrix in 3D), velocity of the reference point [m/s]."""

    position: Array
    orientation: Any
    velocity: Array


@dataclass(frozen=True)
class ObstacleTerm:
    """One obstacle for a step: its barrier, its state, its actual state rates (drift of body B), and extra
    keyword arguments for ``barrier.evaluate`` (e.g. ``heading_rate_a``/``heading_rate_b`` in 2D)."""

    barrier: Barrier
    state: BodyState
    rates: BodyRates
    evaluate_kwargs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class StepRecord:
    """Result of one controller step. Per-obstacle arrays have one entry per obstacle passed in.

    Attributes
    ----------
    u, u_ref : (m,) arrays
        Applied and reference inputs.
    status : str
        One of :data:`STATUSES` (see :mod:`runtime.control.chain`).
    iterations : int
        OSQP iterations spent this step (hard plus relaxed QP; 0 when OSQP was skipped).
    h, alpha, alpha0, d_min : (k,) arrays
        h = α* − α0 (eq. 36), α* (eq. 42 / 32), α0 (eq. 37), minimum distance [m].
    active : (k,) bool array
        Trigger ⟨x_rel, v_rel⟩ ≤ 0 (eq. 36); only active rows constrain u.
    lf, lg : (k,), (k, m) arrays
        L_f h (α̇0 included) and L_g h (eq. 40).
    slack : (k,) array
        Relaxation applied to each row, in units of dh/dt [1/s] (0 unless status is ``relaxed``).
    max_violation : float
        max_j (−Γ(h_j) − L_f h_j − L_g h_j u)⁺ over active rows for the applied u [1/s].
    barrier_time, qp_time, total_time : float
        Seconds spent evaluating the barriers, in the QP logic (incl. OSQP), and in the whole step.
    """

    u: Array
    u_ref: Array
    status: str
    iterations: int
    h: Array
    alpha: Array
    alpha0: Array
    d_min: Array
    active: Array
    lf: Array
    lg: Array
    slack: Array
    max_violation: float
    barrier_time: float
    qp_time: float
    total_time: float


@dataclass(frozen=True)
class QpSolution:
    """Outcome of the fallback chain: input, status, OSQP iterations, per-row slack [1/s], and the
    largest remaining violation of an active row (−Γ(h) − L_f h − L_g h u)⁺ [1/s]."""

    u: Array
    status: str
    iterations: int
    slack: Array
    violation: float
