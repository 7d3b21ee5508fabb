"""CBF-QP safety filter solved with OSQP (paper eqs. 3–4, 6–7, 40–41).

Each step solves

    min_u  ‖u − u_ref‖²_W
    s.t.   L_f h_j + L_g h_j u ≥ −Γ(h_j)      for every obstacle j whose trigger is active (eq. 41)
           u_min ≤ u ≤ u_max

with Γ an extended class-K function (linear Γ(h) = γ·h by default, eq. 3). The QP is set up once with a fixed
sparsity for ``max_constraints`` CBF rows; a row whose constraint is inactive gets l = −inf, so the trigger
can switch rows on and off without a new setup. Every step updates q, l, u and the values of A and warm-starts
from the previous solution.

Fallback chain (the step status says which link delivered u; counts are kept in ``stats``):

1. ``reference_feasible`` — u_ref already satisfies every active row and the bounds. It is then the exact
   minimiser (W ≻ 0), so OSQP is skipped. This is a verified optimum, not a pass-through.
2. ``optimal`` — the hard QP above, solved by OSQP (converged) and checked: every row holds to
   ``accept_tol`` at the applied (box-clipped) input. Where OSQP does not deliver that (ADMM stalls when a
   row is nearly parallel to a bound, or reports a degenerate feasible set infeasible), the exact
   active-set solution around its iterate is tried (:func:`_refine`, KKT-verified) before falling back.
   ``feasible_inexact`` — OSQP hit max_iter and no exact solution was found, but its iterate passes the
   check: safe, possibly not the minimum-deviation input.
3. ``relaxed`` — the hard QP is infeasible or its iterate fails the check: a second QP with one slack
   s_j ≥ 0 per row, L_f h_j + L_g h_j u + ‖L_g h_j‖ s_j ≥ −Γ(h_j), cost ‖u − u_ref‖²_W + ρ1·Σ s_j + ρ2·Σ s_j².
   The box stays hard, so this QP is always feasible; the slack the applied input needs is reported per
   obstacle (``StepRecord.slack``) and the remaining violation in ``max_violation``.
4. ``brake`` — the relaxed QP returned no usable iterate either (OSQP error): the caller's braking input
   (clipped to the bounds) is applied. Without one, :class:`~runtime.errors.QpInfeasibleError` is raised
   with the rows as context. u_ref is never passed through unchecked.

Rows are normalised by ‖L_g h_j‖ before they reach OSQP (the feasible set is unchanged), so OSQP's
tolerances are in units of the input. A row with ‖L_g h_j‖ below ``lg_floor`` carries no authority: it is
dropped if it holds for every u (−Γ(h) − L_f h ≤ 0); otherwise no QP can help and the step goes straight to
the braking link (seen for an exactly head-on approach, where the smoothed centre distance of eq. 42 has a
zero gradient).

Only numpy, scipy.sparse (the matrix format OSQP takes; a dependency of osqp) and osqp are imported.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import osqp
import scipy.sparse as sp

from runtime.barrier import Array, BodyRates, CbfEvaluation, lie_derivatives
from runtime.errors import NonFiniteInputError, QpInfeasibleError

GammaFn = Callable[[float], float]
_Maybe = list[float] | None

STATUS_REFERENCE = "reference_feasible"
STATUS_OPTIMAL = "optimal"
STATUS_INEXACT = "feasible_inexact"
STATUS_RELAXED = "relaxed"
STATUS_BRAKE = "brake"
STATUSES = (STATUS_REFERENCE, STATUS_OPTIMAL, STATUS_INEXACT, STATUS_RELAXED, STATUS_BRAKE)
# OSQP stopped early; its iterate is still used when it passes the row check (hard QP) or as it is (relaxed
# QP, whose slack is then measured at the applied input).
_STOPPED = (osqp.SolverStatus.OSQP_MAX_ITER_REACHED, osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED)

_SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
_INF = 1e30  # OSQP_INFTY: bounds at or beyond it are treated as infinite

# Control-loop settings. Tolerances well below an actuator's resolution; rho = 1 suits the normalised rows
# (fewer iterations than the default 0.1 in Simulation 1). rho adapts every 25 iterations instead of OSQP's
# default (0 = by measured setup time), which is not reproducible run to run and was seen to stall a feasible
# 2-variable QP at max_iter. Polishing is off: osqp 1.1 prints "Polishing not needed" from C, even with
# verbose=False; where ADMM does not deliver, :func:`_refine` finds the exact active-set solution instead.
DEFAULT_OSQP_SETTINGS: dict[str, Any] = {
    "rho": 1.0,
    "eps_abs": 1e-6,
    "eps_rel": 1e-6,
    "eps_prim_inf": 1e-6,
    "eps_dual_inf": 1e-6,
    "max_iter": 1000,
    "adaptive_rho": True,
    "adaptive_rho_interval": 25,
    "polishing": False,
    "warm_starting": True,
    "check_termination": 5,
    "verbose": False,
}


class Barrier(Protocol):
    """What the controller needs from a barrier (e.g. ``runtime.cbf2d.DirectionalProjectionCbf2D``)."""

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
        One of :data:`STATUSES` (see the module docstring).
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


def linear_gamma(gamma: float) -> GammaFn:
    """Γ(h) = γ·h with γ > 0 [1/s] (the simplification after eq. 3)."""
    if not (gamma > 0 and math.isfinite(gamma)):
        raise ValueError(f"gamma must be positive and finite, got {gamma!r}")
    return lambda h: gamma * h


@dataclass
class _Stats:
    counts: dict[str, int] = field(default_factory=lambda: {s: 0 for s in STATUSES})
    hard_failures: int = 0  # steps where the hard QP did not deliver (relaxed or brake)


class CbfQpController:
    """Minimum-deviation CBF safety filter over up to ``max_constraints`` obstacles (eq. 41).

    Parameters
    ----------
    u_min, u_max : (m,) array_like
        Input bounds (finite, u_min ≤ u_max), in the plant's input units.
    weights : (m,) or (m, m) array_like, optional
        W in ‖u − u_ref‖²_W: a positive diagonal or an SPD matrix. Identity by default.
    gamma : float or callable
        Linear gain γ [1/s] or an extended class-K function Γ(h) (Γ(0) = 0, increasing).
    max_constraints : int
        Number of CBF rows the QP is built for; more active obstacles in a step raise ``ValueError``.
    slack_linear, slack_quadratic : float
        ρ1, ρ2 of the relaxed QP (per unit of normalised row violation, input units).
    accept_tol : float
        Largest normalised row violation (input units) accepted from OSQP before falling back.
    lg_floor : float
        ‖L_g h‖ below which a row is treated as having no control authority.
    shortcut_reference : bool
        Skip OSQP when u_ref is feasible (status ``reference_feasible``).
    osqp_settings : dict, optional
        Overrides of :data:`DEFAULT_OSQP_SETTINGS`.
    """

    def __init__(
        self,
        u_min: Sequence[float] | Array,
        u_max: Sequence[float] | Array,
        *,
        weights: Sequence[float] | Array | None = None,
        gamma: float | GammaFn = 1.0,
        max_constraints: int = 4,
        slack_linear: float = 1e3,
        slack_quadratic: float = 1e3,
        accept_tol: float = 1e-5,
        lg_floor: float = 1e-9,
        shortcut_reference: bool = True,
        osqp_settings: dict[str, Any] | None = None,
    ) -> None:
        self.u_min = np.asarray(u_min, dtype=float).ravel()
        self.u_max = np.asarray(u_max, dtype=float).ravel()
        m = self.u_min.size
        if self.u_max.size != m or m == 0:
            raise ValueError(f"u_min, u_max need one equal non-zero length, got {m}, {self.u_max.size}")
        if not (np.all(np.isfinite(self.u_min)) and np.all(np.isfinite(self.u_max))):
            raise ValueError("input bounds must be finite (the braking and relaxed links rely on them)")
        if np.any(self.u_min > self.u_max):
            raise ValueError(f"u_min must not exceed u_max: {self.u_min} > {self.u_max}")
        if max_constraints < 1:
            raise ValueError(f"max_constraints must be >= 1, got {max_constraints}")
        self.m, self.k_max = m, int(max_constraints)
        self.W = _weight_matrix(weights, m)
        self._w_rows: list[list[float]] = self.W.tolist()
        self.gamma: GammaFn = linear_gamma(gamma) if isinstance(gamma, (int, float)) else _check_gamma(gamma)
        self.slack_linear, self.slack_quadratic = float(slack_linear), float(slack_quadratic)
        self.accept_tol, self.lg_floor = float(accept_tol), float(lg_floor)
        self.shortcut_reference = bool(shortcut_reference)
        settings = {**DEFAULT_OSQP_SETTINGS, **(osqp_settings or {})}
        self._lo, self._hi = self.u_min.tolist(), self.u_max.tolist()
        self._stats = _Stats()
        self._setup_hard(settings)
        self._setup_relaxed(settings)

    # --- setup (once) -------------------------------------------------------------------------------------
    def _setup_hard(self, settings: dict[str, Any]) -> None:
        m, k = self.m, self.k_max
        # A = [G; I], G dense (k, m). CSC column j holds G[:, j] then the bound row k + j.
        indices = np.concatenate([np.r_[np.arange(k), k + j] for j in range(m)])
        indptr = np.arange(m + 1) * (k + 1)
        self._hard_ax = np.zeros((m, k + 1))
        self._hard_ax[:, k] = 1.0
        A = sp.csc_matrix((self._hard_ax.ravel().copy(), indices, indptr), shape=(k + m, m))
        self._hard_l = np.concatenate([np.full(k, -_INF), self.u_min])
        self._hard_u = np.concatenate([np.full(k, _INF), self.u_max])
        self._hard = _Osqp(sp.csc_matrix(2.0 * np.triu(self.W)), np.zeros(m), A, self._hard_l, self._hard_u,
                           settings)

    def _setup_relaxed(self, settings: dict[str, Any]) -> None:
        m, k = self.m, self.k_max
        n = m + k  # x = (u, s)
        cols_idx: list[np.ndarray] = [np.r_[np.arange(k), k + j] for j in range(m)]
        cols_idx += [np.array([i, k + m + i]) for i in range(k)]  # s_i: its CBF row and its bound row
        indices = np.concatenate(cols_idx)
        indptr = np.concatenate([[0], np.cumsum([c.size for c in cols_idx])])
        self._relax_u_ax = np.zeros((m, k + 1))
        self._relax_u_ax[:, k] = 1.0
        self._relax_s_ax = np.ones((k, 2))  # slack coefficient 1 in its (normalised) row, and s_i ≥ 0
        data = np.concatenate([self._relax_u_ax.ravel(), self._relax_s_ax.ravel()])
        A = sp.csc_matrix((data, indices, indptr), shape=(k + m + k, n))
        P = np.zeros((n, n))
        P[:m, :m] = 2.0 * self.W
        P[m:, m:] = 2.0 * self.slack_quadratic * np.eye(k)
        self._relax_l = np.concatenate([np.full(k, -_INF), self.u_min, np.zeros(k)])
        self._relax_u = np.concatenate([np.full(k, _INF), self.u_max, np.full(k, _INF)])
        self._relax_q = np.concatenate([np.zeros(m), np.full(k, self.slack_linear)])
        self._relax = _Osqp(sp.csc_matrix(np.triu(P)), self._relax_q, A, self._relax_l, self._relax_u,
                            settings)

    # --- public API -------------------------------------------------------------------------------------
    @property
    def stats(self) -> dict[str, int]:
        """Steps per status, plus ``hard_failures`` (steps where the hard QP did not deliver)."""
        return {**self._stats.counts, "hard_failures": self._stats.hard_failures}

    def step(
        self,
        u_ref: Sequence[float] | Array,
        ego: BodyState,
        ego_drift: BodyRates,
        ego_input: BodyRates,
        obstacles: Sequence[ObstacleTerm],
        *,
        u_brake: Sequence[float] | Array | None = None,
    ) -> StepRecord:
        """Evaluate every obstacle's barrier at the current state, then filter u_ref.

        Parameters
        ----------
        u_ref : (m,) array_like
            Nominal input.
        ego : BodyState
            Controlled body A.
        ego_drift, ego_input : BodyRates
            A's state rates at u = 0, and the matrices (dim, m) mapping u to them (eq. 5: f_2, g_2).
        obstacles : sequence of ObstacleTerm
        u_brake : (m,) array_like, optional
            Last link of the fallback chain; without it an exhausted chain raises ``QpInfeasibleError``.
        """
        t0 = time.perf_counter()
        evs = [
            o.barrier.evaluate(ego.position, ego.orientation, ego.velocity, o.state.position,
                               o.state.orientation, o.state.velocity, **o.evaluate_kwargs)
            for o in obstacles
        ]
        t1 = time.perf_counter()
        return self.step_evaluations(u_ref, evs, ego_drift, [o.rates for o in obstacles], ego_input,
                                     u_brake=u_brake, barrier_time=t1 - t0, t_start=t0)

    def step_evaluations(
        self,
        u_ref: Sequence[float] | Array,
        evaluations: Sequence[CbfEvaluation],
        ego_drift: BodyRates,
        obstacle_rates: Sequence[BodyRates],
        ego_input: BodyRates,
        *,
        u_brake: Sequence[float] | Array | None = None,
        barrier_time: float = 0.0,
        t_start: float | None = None,
    ) -> StepRecord:
        """Filter u_ref given barrier evaluations already made (one per obstacle, same order as rates).

        L_f h and L_g h come from :func:`runtime.barrier.lie_derivatives` (eq. 40) for active rows only.
        """
        t_q = time.perf_counter()
        t_start = t_q if t_start is None else t_start
        k = len(evaluations)
        if len(obstacle_rates) != k:
            raise ValueError(f"{k} evaluations but {len(obstacle_rates)} obstacle rates")
        lf, lg = [0.0] * k, [[0.0] * self.m for _ in range(k)]
        for j, ev in enumerate(evaluations):
            if ev.active:
                lf_j, lg_j = lie_derivatives(ev, ego_drift, obstacle_rates[j], ego_input)
                lf[j], lg[j] = lf_j, lg_j.tolist()
        h = [ev.h for ev in evaluations]
        active = [ev.active for ev in evaluations]
        sol = self._chain(_as_list(u_ref, self.m), h, lf, lg, active, u_brake)
        # One array for the per-obstacle scalars: each np.array call costs ~0.5 µs on this path.
        vals = np.array([h, [ev.alpha for ev in evaluations], [ev.alpha0 for ev in evaluations],
                         [ev.d_min for ev in evaluations], lf], dtype=float).reshape(5, k)
        lg_arr = np.array(lg, dtype=float).reshape(k, self.m)
        t_end = time.perf_counter()  # record assembly included: it is part of every step
        return StepRecord(
            u=sol.u, u_ref=np.array(u_ref, dtype=float).ravel(), status=sol.status, iterations=sol.iterations,
            h=vals[0], alpha=vals[1], alpha0=vals[2], d_min=vals[3], active=np.array(active, dtype=bool),
            lf=vals[4], lg=lg_arr, slack=sol.slack, max_violation=sol.violation, barrier_time=barrier_time,
            qp_time=t_end - t_q, total_time=t_end - t_start,
        )

    def solve(
        self,
        u_ref: Sequence[float] | Array,
        h: Sequence[float] | Array,
        lf: Sequence[float] | Array,
        lg: Sequence[Sequence[float]] | Array,
        active: Sequence[bool] | Array,
        *,
        u_brake: Sequence[float] | Array | None = None,
    ) -> QpSolution:
        """Run the fallback chain on explicit rows: h (k,), L_f h (k,), L_g h (k, m), active (k,)."""
        lg_list = np.asarray(lg, dtype=float).reshape(len(h), self.m).tolist()
        return self._chain(_as_list(u_ref, self.m), [float(x) for x in h], [float(x) for x in lf], lg_list,
                           [bool(a) for a in active], u_brake)

    # --- internals ----------------------------------------------------------------------------------------
    # The hot path works on Python floats: for m = 2 and a handful of rows, NumPy's per-call overhead
    # (several µs per reduction) would dominate the step time.
    def _chain(self, ur: list[float], h: list[float], lf: list[float], lg: list[list[float]],
               active: list[bool], u_brake: Sequence[float] | Array | None) -> QpSolution:
        if not all(math.isfinite(x) for x in ur):
            raise NonFiniteInputError("u_ref must be finite", u_ref=ur)
        gam = self.gamma
        rows: list[int] = []
        gn: list[list[float]] = []
        bn: list[float] = []
        norms: list[float] = []
        dead: list[tuple[int, float]] = []  # rows without authority that no input can satisfy: (j, rhs)
        for j, on in enumerate(active):
            if not on:
                continue
            g = lg[j]
            rhs = -gam(h[j]) - lf[j]  # L_g h u ≥ rhs  (eq. 41)
            nrm = math.sqrt(sum(x * x for x in g))
            if not (math.isfinite(rhs) and math.isfinite(nrm)):
                raise NonFiniteInputError("non-finite CBF row", row=j, h=h[j], lf=lf[j], lg=g)
            if nrm < self.lg_floor:
                if rhs > 0.0:
                    dead.append((j, rhs))
                continue
            rows.append(j)
            gn.append([x / nrm for x in g])
            bn.append(rhs / nrm)
            norms.append(nrm)
        if len(rows) > self.k_max:
            raise ValueError(f"{len(rows)} active CBF rows; the QP is built for max_constraints={self.k_max}")
        k = len(h)
        iters = 0
        if not dead:
            if self.shortcut_reference and _violation(ur, gn, bn, self._lo, self._hi) <= 0.0:
                return self._done(ur, STATUS_REFERENCE, 0, [0.0] * k, 0.0)
            u, exact, it = self._solve_hard(ur, gn, bn)
            iters += it
            ok = u is not None and _violation(u, gn, bn, self._lo, self._hi) <= self.accept_tol
            if not (ok and exact):
                # ADMM stalls on nearly parallel rows/bounds or a degenerate feasible set: try the exact
                # active-set solution around its iterate before settling for it or relaxing.
                u_exact = _refine(ur, self.W, gn, bn, self._lo, self._hi, u)
                if u_exact is not None:
                    u, ok, exact = u_exact, True, True
            if ok:
                viol = self._raw_violation(u, rows, gn, bn, norms)
                return self._done(u, STATUS_OPTIMAL if exact else STATUS_INEXACT, iters, [0.0] * k, viol)
            self._stats.hard_failures += 1
            u, _, it = self._solve_relaxed(ur, gn, bn)
            iters += it
            if u is not None:
                slack = [0.0] * k
                for i, j in enumerate(rows):  # slack the applied u actually needs, in units of dh/dt [1/s]
                    slack[j] = max(0.0, bn[i] - _dot(gn[i], u)) * norms[i]
                viol = self._raw_violation(u, rows, gn, bn, norms)
                return self._done(u, STATUS_RELAXED, iters, slack, viol)
        else:
            self._stats.hard_failures += 1  # a violated row no input can influence: no QP can help
        if u_brake is None:
            raise QpInfeasibleError(
                "no input satisfies the CBF rows (QP and slack relaxation failed, or a violated row has no "
                "control authority) and no braking input was given; pass u_brake",
                rows=rows, h=[h[j] for j in rows], rhs=[b * n for b, n in zip(bn, norms, strict=True)],
                lg=[lg[j] for j in rows], u_ref=ur, rows_without_authority=dead,
            )
        ub = _as_list(u_brake, self.m)
        u = [min(max(x, lo), hi) for x, lo, hi in zip(ub, self._lo, self._hi, strict=True)]
        viol = max([self._raw_violation(u, rows, gn, bn, norms), *(r for _, r in dead)])
        return self._done(u, STATUS_BRAKE, iters, [0.0] * k, viol)

    def _raw_violation(self, u: list[float], rows: list[int], gn: list[list[float]], bn: list[float],
                       norms: list[float]) -> float:
        worst = 0.0
        for i in range(len(rows)):
            worst = max(worst, (bn[i] - _dot(gn[i], u)) * norms[i])
        return worst

    def _done(self, u: list[float], status: str, iters: int, slack: list[float], viol: float) -> QpSolution:
        self._stats.counts[status] += 1
        return QpSolution(np.array(u, dtype=float), status, iters, np.array(slack, dtype=float), viol)

    def _solve_hard(self, ur: list[float], gn: list[list[float]], bn: list[float]) -> tuple[_Maybe, bool,
                                                                                              int]:
        k, r = self.k_max, len(bn)
        ax, lo = self._hard_ax, self._hard_l
        ax[:, :k] = 0.0
        lo[:k] = -_INF
        if r:
            ax[:, :r] = np.array(gn).T
            lo[:r] = bn
        res = self._hard.solve(self._q_of(ur), lo, self._hard_u, ax.ravel())
        return (*self._accept(res, self.m), res.iterations)

    def _solve_relaxed(self, ur: list[float], gn: list[list[float]], bn: list[float]) -> tuple[_Maybe, bool,
                                                                                                 int]:
        m, k, r = self.m, self.k_max, len(bn)
        ax, lo, q = self._relax_u_ax, self._relax_l, self._relax_q
        ax[:, :k] = 0.0
        lo[:k] = -_INF
        if r:
            ax[:, :r] = np.array(gn).T
            lo[:r] = bn
        q[:m] = self._q_of(ur)
        res = self._relax.solve(q, lo, self._relax_u, np.concatenate([ax.ravel(), self._relax_s_ax.ravel()]))
        return (*self._accept(res, m), res.iterations)

    def _q_of(self, ur: list[float]) -> Array:
        # ‖u − u_ref‖²_W = ½ uᵀ(2W)u − (2W u_ref)ᵀu + const
        return np.array([-2.0 * _dot(row, ur) for row in self._w_rows])

    def _accept(self, res: _Result, m: int) -> tuple[_Maybe, bool]:
        """(u clipped to the box, converged) from an OSQP result, or (None, False) if there is no usable x."""
        status = res.status
        if status not in _SOLVED and status not in _STOPPED:
            return None, False
        if res.x is None or len(res.x) < m:
            return None, False
        x = res.x[:m]
        if not all(math.isfinite(v) for v in x):
            return None, False
        # ADMM meets the bounds only to eps_abs; the box is hard, so clip.
        u = [min(max(v, lo), hi) for v, lo, hi in zip(x, self._lo, self._hi, strict=True)]
        return u, status == osqp.SolverStatus.OSQP_SOLVED


@dataclass(frozen=True)
class _Result:
    status: int  # osqp.SolverStatus value
    iterations: int
    x: list[float] | None


class _Osqp:
    """One OSQP problem, set up once; each ``solve`` updates q, l, u and the values of A, then solves.

    The per-step path calls the solver object under ``osqp.OSQP`` directly when it is there (osqp ≥ 1.0):
    the Python wrapper's ``update``/``solve`` add ~13 µs per step (bound clipping, a derivative cache, a
    SimpleNamespace of every info field, a warning), more than the solve itself on these problems. The
    wrapper's own methods are used otherwise. Bounds must already be within ±OSQP_INFTY.
    """

    def __init__(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, lo: Array, hi: Array,
                 settings: dict[str, Any]) -> None:
        self._prob = osqp.OSQP()
        self._prob.setup(P, q, A, lo, hi, **settings)
        low = getattr(self._prob, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._low = low if low is not None and all(hasattr(low, n) for n in needed) else None

    def solve(self, q: Array, lo: Array, hi: Array, a_x: Array) -> _Result:
        low = self._low
        if low is not None:
            low.update_data_vec(q=q, l=lo, u=hi)
            low.update_data_mat(P_x=None, P_i=None, A_x=a_x, A_i=None)
            low.solve()
            info, x = low.info, low.solution.x
            return _Result(int(info.status_val), int(info.iter), None if x is None else x.tolist())
        self._prob.update(q=q, l=lo, u=hi, Ax=a_x)
        res = self._prob.solve(raise_error=False)
        x = None if res.x is None else res.x.tolist()
        return _Result(int(res.info.status_val), int(res.info.iter), x)


def _refine(ur: list[float], W: Array, gn: list[list[float]], bn: list[float], lo: list[float],
            hi: list[float], guess: list[float] | None, max_candidates: int = 8) -> list[float] | None:
    """Exact minimiser of ‖u − u_ref‖²_W over {gn u ≥ bn, lo ≤ u ≤ hi} by active-set enumeration, or None.

    Constraints a·u ≥ c within 1e-2 of active at ``guess`` (all of them without a guess; at most
    ``max_candidates``, the closest) are tried as equality sets of size 1 … m. A point that is primal
    feasible with non-negative multipliers satisfies the KKT conditions of this convex QP, hence is the
    optimum. Only used off the per-step path, when OSQP did not deliver a converged, feasible answer.
    """
    m = len(ur)
    eye = np.eye(m)
    A = np.array([*gn, *eye, *(-eye)]).reshape(-1, m)
    c = np.array([*bn, *lo, *(-x for x in hi)])
    if guess is not None:
        res = A @ np.array(guess) - c
        cand = [int(i) for i in np.argsort(np.abs(res)) if abs(res[i]) <= 1e-2][:max_candidates]
    else:
        cand = list(range(len(c)))[:max_candidates]
    W2, u0 = 2.0 * W, np.array(ur)
    best, best_cost = None, math.inf
    for r in range(1, m + 1):
        for act in itertools.combinations(cand, r):
            Aa = A[list(act)]
            K = np.block([[W2, -Aa.T], [Aa, np.zeros((r, r))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([W2 @ u0, c[list(act)]]))
            except np.linalg.LinAlgError:
                continue
            u, lam = sol[:m], sol[m:]
            if np.all(lam >= -1e-9) and np.all(A @ u >= c - 1e-9):
                cost = float((u - u0) @ W @ (u - u0))
                if cost < best_cost:
                    best, best_cost = u, cost
    if best is None:
        return None
    return [min(max(v, a), b) for v, a, b in zip(best.tolist(), lo, hi, strict=True)]


def _dot(a: list[float], b: list[float]) -> float:
    return sum(x * y for x, y in zip(a, b, strict=True))


def _violation(u: list[float], gn: list[list[float]], bn: list[float], lo: list[float],
               hi: list[float]) -> float:
    """Largest violation of the normalised rows and the box at u (input units); ≤ 0 means feasible."""
    worst = -math.inf
    for x, a, b in zip(u, lo, hi, strict=True):
        worst = max(worst, a - x, x - b)
    for g, b in zip(gn, bn, strict=True):
        worst = max(worst, b - _dot(g, u))
    return worst


def _as_list(v: Sequence[float] | Array, m: int) -> list[float]:
    out = np.asarray(v, dtype=float).ravel().tolist()
    if len(out) != m:
        raise ValueError(f"expected an input vector of length {m}, got {len(out)}")
    return out


def _weight_matrix(weights: Sequence[float] | Array | None, m: int) -> Array:
    if weights is None:
        return np.eye(m)
    w = np.asarray(weights, dtype=float)
    W = np.diag(w) if w.ndim == 1 else w
    if W.shape != (m, m) or not np.all(np.isfinite(W)) or not np.allclose(W, W.T):
        raise ValueError(f"weights must be a length-{m} vector or a symmetric {m}x{m} matrix, got {w.shape}")
    if np.linalg.eigvalsh(W).min() <= 0:
        raise ValueError("weights must be positive definite")
    return W


def _check_gamma(gamma: GammaFn) -> GammaFn:
    if not callable(gamma):
        raise ValueError(f"gamma must be a positive number or a callable, got {gamma!r}")
    g0, gp, gm = gamma(0.0), gamma(1.0), gamma(-1.0)
    if not (abs(g0) <= 1e-12 and gp > 0 > gm):
        raise ValueError(f"gamma must be extended class-K: Γ(0)=0, Γ(1)>0>Γ(−1); got {g0}, {gp}, {gm}")
    return gamma
