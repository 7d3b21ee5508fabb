"""CBF-QP safety filter solved with OSQP (paper eqs. 3–4, 6–7, 40–41).

Each step solves

    min_u  ‖u − u_ref‖²_W
    s.t.   L_f h_j + L_g h_j u ≥ −Γ(h_j)      for every obstacle j whose trigger is active (eq. 41)
           u_min ≤ u ≤ u_max

with Γ an extended class-K function (linear Γ(h) = γ·h by default, eq. 3). The QP is set up once with a fixed
sparsity for ``max_constraints`` CBF rows; a row whose constraint is inactive gets l = −inf, so the trigger
can switch rows on and off without a new setup. Every step updates q and, where they changed, the CBF rows of
l and the values of A (u and the bound rows are constant), and warm-starts from the previous solution.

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
from typing import Any, NamedTuple, Protocol

import numpy as np
import osqp
import scipy.sparse as sp

from runtime.barriers.barrier import (
    Array,
    BodyRates,
    CbfEvaluation,
    fast_record,
    flat_drift,
    flat_input,
    lie_derivatives,
    lie_derivatives_flat,
)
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
# The same as plain ints, for the per-step path (comparing an int with a pybind11 enum is slow).
_USABLE = frozenset(int(s) for s in _SOLVED + _STOPPED)
_CONVERGED = int(osqp.SolverStatus.OSQP_SOLVED)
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
        ax = np.zeros((m, k + 1))
        ax[:, k] = 1.0
        A = sp.csc_matrix((ax.ravel(), indices, indptr), shape=(k + m, m))
        lo = np.concatenate([np.full(k, -_INF), self.u_min])
        hi = np.concatenate([np.full(k, _INF), self.u_max])
        self._hard = _Osqp(sp.csc_matrix(2.0 * np.triu(self.W)), np.zeros(m), A, lo, hi, settings, k, m)

    def _setup_relaxed(self, settings: dict[str, Any]) -> None:
        m, k = self.m, self.k_max
        n = m + k  # x = (u, s)
        cols_idx: list[np.ndarray] = [np.r_[np.arange(k), k + j] for j in range(m)]
        cols_idx += [np.array([i, k + m + i]) for i in range(k)]  # s_i: its CBF row and its bound row
        indices = np.concatenate(cols_idx)
        indptr = np.concatenate([[0], np.cumsum([c.size for c in cols_idx])])
        u_ax = np.zeros((m, k + 1))
        u_ax[:, k] = 1.0
        s_ax = np.ones((k, 2))  # slack coefficient 1 in its (normalised) row, and s_i ≥ 0
        data = np.concatenate([u_ax.ravel(), s_ax.ravel()])  # same u columns as the hard QP, then constants
        A = sp.csc_matrix((data, indices, indptr), shape=(k + m + k, n))
        P = np.zeros((n, n))
        P[:m, :m] = 2.0 * self.W
        P[m:, m:] = 2.0 * self.slack_quadratic * np.eye(k)
        lo = np.concatenate([np.full(k, -_INF), self.u_min, np.zeros(k)])
        hi = np.concatenate([np.full(k, _INF), self.u_max, np.full(k, _INF)])
        q = np.concatenate([np.zeros(m), np.full(k, self.slack_linear)])
        self._relax = _Osqp(sp.csc_matrix(np.triu(P)), q, A, lo, hi, settings, k, m)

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

        L_f h and L_g h (eq. 40) are those of :func:`runtime.barriers.barrier.lie_derivatives`, for active
        rows only;
        A's rates are converted to plain floats once per step (:func:`runtime.barriers.barrier.flat_input`).
        """
        t_q = time.perf_counter()
        t_start = t_q if t_start is None else t_start
        k, m = len(evaluations), self.m
        if len(obstacle_rates) != k:
            raise ValueError(f"{k} evaluations but {len(obstacle_rates)} obstacle rates")
        ur = _as_list(u_ref, m)
        zero = [0.0] * m  # shared by the inactive rows: nothing below writes into a row
        lf, lg = [0.0] * k, [zero] * k
        h, alpha, alpha0, d_min, active = [], [], [], [], []
        flat_a: Any = False  # A's rates in plain floats, converted at the first active row
        for j, ev in enumerate(evaluations):
            h.append(ev.h)
            alpha.append(ev.alpha)
            alpha0.append(ev.alpha0)
            d_min.append(ev.d_min)
            active.append(ev.active)
            if ev.active:
                if flat_a is False:
                    flat_a = _flat_ego(ego_drift, ego_input)
                lf[j], lg[j] = _row(ev, flat_a, ego_drift, obstacle_rates[j], ego_input, m)
        u, status, iters, slack, viol = self._chain(ur, h, lf, lg, active, u_brake)
        # One array for every float of the record (each np.array call costs ~0.5 µs on this path), sliced.
        flat = u + ur + h + alpha + alpha0 + d_min + lf + slack
        for row in lg:
            flat += row
        vals = np.array(flat, dtype=float)
        o = 2 * m
        rec = {
            "u": vals[:m], "u_ref": vals[m:o], "status": status, "iterations": iters,
            "h": vals[o:o + k], "alpha": vals[o + k:o + 2 * k], "alpha0": vals[o + 2 * k:o + 3 * k],
            "d_min": vals[o + 3 * k:o + 4 * k], "active": np.array(active, dtype=bool),
            "lf": vals[o + 4 * k:o + 5 * k], "slack": vals[o + 5 * k:o + 6 * k],
            "lg": vals[o + 6 * k:].reshape(k, m), "max_violation": viol, "barrier_time": barrier_time,
        }
        t_end = time.perf_counter()  # record assembly included: it is part of every step
        rec["qp_time"], rec["total_time"] = t_end - t_q, t_end - t_start
        return fast_record(StepRecord, rec)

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
        u, status, iters, slack, viol = self._chain(
            _as_list(u_ref, self.m), [float(x) for x in h], [float(x) for x in lf], lg_list,
            [bool(a) for a in active], u_brake)
        return QpSolution(np.array(u, dtype=float), status, iters, np.array(slack, dtype=float), viol)

    # --- internals ----------------------------------------------------------------------------------------
    # The hot path works on Python floats: for m = 2 and a handful of rows, NumPy's per-call overhead
    # (several µs per reduction) would dominate the step time.
    def _chain(self, ur: list[float], h: list[float], lf: list[float], lg: list[list[float]],
               active: list[bool], u_brake: Sequence[float] | Array | None) -> _Chained:
        for x in ur:
            if not math.isfinite(x):
                raise NonFiniteInputError("u_ref must be finite", u_ref=ur)
        gam, floor, isfinite = self.gamma, self.lg_floor, math.isfinite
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
            nrm = math.sqrt(_dot(g, g))
            if not (isfinite(rhs) and isfinite(nrm)):
                raise NonFiniteInputError("non-finite CBF row", row=j, h=h[j], lf=lf[j], lg=g)
            if nrm < floor:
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
            # u is clipped to the box (_accept), so only the rows can fail the check
            ok = u is not None and _row_violation(u, gn, bn) <= self.accept_tol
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
            d = (bn[i] - _dot(gn[i], u)) * norms[i]
            if d > worst:
                worst = d
        return worst

    def _done(self, u: list[float], status: str, iters: int, slack: list[float], viol: float) -> _Chained:
        self._stats.counts[status] += 1
        return u, status, iters, slack, viol

    def _solve_hard(self, ur: list[float], gn: list[list[float]], bn: list[float]) -> tuple[_Maybe, bool,
                                                                                              int]:
        res = self._hard.solve(self._q_of(ur), *_pack_rows(gn, bn, self.k_max, self.m))
        return (*self._accept(res, self.m), res.iterations)

    def _solve_relaxed(self, ur: list[float], gn: list[list[float]], bn: list[float]) -> tuple[_Maybe, bool,
                                                                                                 int]:
        res = self._relax.solve(self._q_of(ur), *_pack_rows(gn, bn, self.k_max, self.m))
        return (*self._accept(res, self.m), res.iterations)

    def _q_of(self, ur: list[float]) -> list[float]:
        # ‖u − u_ref‖²_W = ½ uᵀ(2W)u − (2W u_ref)ᵀu + const
        return [-2.0 * _dot(row, ur) for row in self._w_rows]

    def _accept(self, res: _Result, m: int) -> tuple[_Maybe, bool]:
        """(u clipped to the box, converged) from an OSQP result, or (None, False) if there is no usable x."""
        status = res.status
        if status not in _USABLE:
            return None, False
        x = res.x
        if x is None or len(x) < m:
            return None, False
        lo, hi = self._lo, self._hi
        u = []
        for i in range(m):
            v = x[i]
            if not math.isfinite(v):
                return None, False
            # ADMM meets the bounds only to eps_abs; the box is hard, so clip.
            u.append(lo[i] if v < lo[i] else hi[i] if v > hi[i] else v)
        return u, status == _CONVERGED


#: What the fallback chain hands back before any array is made: u, status, OSQP iterations, slack, violation.
_Chained = tuple[list[float], str, int, list[float], float]


class _Result(NamedTuple):
    status: int  # osqp.SolverStatus value
    iterations: int
    x: list[float] | None


def _flat_ego(drift: BodyRates, inp: BodyRates) -> tuple[list[float], list[tuple[float, ...]]] | None:
    """A's rates in plain-float form (once per step), or None where they are not plain arrays."""
    try:
        return flat_drift(drift), flat_input(inp)
    except (TypeError, ValueError):
        return None


def _row(ev: CbfEvaluation, flat_a: tuple[list[float], list[tuple[float, ...]]] | None, drift_a: BodyRates,
         drift_b: BodyRates, input_a: BodyRates, m: int) -> tuple[float, list[float]]:
    """(L_f h, L_g h) of one active row: plain floats, or NumPy for rates that are not plain arrays."""
    try:
        if flat_a is None:
            raise TypeError("rates of A are not plain arrays")
        lf, lg = lie_derivatives_flat(ev, flat_a[0], flat_drift(drift_b), flat_a[1])
    except (TypeError, ValueError, AttributeError):
        lf, lg_arr = lie_derivatives(ev, drift_a, drift_b, input_a)
        lg = lg_arr.tolist()
    if len(lg) != m:
        raise ValueError(f"L_g h has {len(lg)} entries, the controller has m = {m} inputs")
    return lf, lg


def _pack_rows(gn: list[list[float]], bn: list[float], k: int, m: int) -> tuple[list[float], list[float]]:
    """The CBF rows as OSQP sees them: l of the k row slots (−inf for unused ones) and the u-column values
    of A in CSC order (column j: G[0, j] … G[k−1, j], then its bound row's 1)."""
    r = len(bn)
    lo = bn + [-_INF] * (k - r) if r < k else bn
    a: list[float] = []
    for j in range(m):
        a.extend([g[j] for g in gn])
        if r < k:
            a.extend([0.0] * (k - r))
        a.append(1.0)
    return lo, a


class _Osqp:
    """One OSQP problem, set up once; each ``solve`` updates q and, where they changed, the CBF rows of l and
    the variable values of A (the leading ``k`` entries of l, the leading columns of A passed to ``solve``),
    then solves. u and everything else stay as set up.

    The per-step path calls the solver object under ``osqp.OSQP`` directly when it is there (osqp ≥ 1.0):
    the Python wrapper's ``update``/``solve`` add ~13 µs per step (bound clipping, a derivative cache, a
    SimpleNamespace of every info field, a warning), more than the solve itself on these problems. The
    wrapper's own methods are used otherwise. Bounds must already be within ±OSQP_INFTY.
    """

    def __init__(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, lo: Array, hi: Array,
                 settings: dict[str, Any], k: int, m: int) -> None:
        self._q, self._l, self._u = np.array(q, dtype=float), np.array(lo, dtype=float), np.array(hi, float)
        self._ax = np.array(A.data, dtype=float)
        self._prob = osqp.OSQP()
        self._prob.setup(P, self._q, A, self._l, self._u, **settings)
        low = getattr(self._prob, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._low = low if low is not None and all(hasattr(low, n) for n in needed) else None
        # What OSQP holds now (the set-up values of the k CBF rows of l and of the m u-columns of A): parts
        # equal to these are not sent again.
        self._sent_l: list[float] = self._l[:k].tolist()
        self._sent_a: list[float] = self._ax[:m * (k + 1)].tolist()

    def solve(self, q_head: list[float], l_rows: list[float], a_head: list[float]) -> _Result:
        """Solve with q[:len(q_head)] = q_head, the CBF rows of l and the leading values of A (the lists are
        kept as the record of what OSQP holds: the caller must not modify them afterwards)."""
        self._q[:len(q_head)] = q_head
        new_l = l_rows != self._sent_l
        if new_l:
            self._l[:len(l_rows)] = l_rows
        new_a = a_head != self._sent_a
        if new_a:
            self._ax[:len(a_head)] = a_head
        low = self._low
        if low is not None:
            if low.update_data_vec(self._q, self._l if new_l else None, None) == 0 and new_l:
                self._sent_l = l_rows
            if new_a and low.update_data_mat(None, None, self._ax, None) == 0:
                self._sent_a = a_head
            low.solve()
            info, x = low.info, low.solution.x
            return _Result(int(info.status_val), int(info.iter), None if x is None else x.tolist())
        self._prob.update(q=self._q, l=self._l, u=self._u, Ax=self._ax)
        self._sent_l, self._sent_a = l_rows, a_head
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
    n = len(a)
    if len(b) != n:
        raise ValueError(f"cannot contract lengths {n} and {len(b)}")
    if n == 2:  # m = 2 (the unicycle): same sum, without the loop
        return a[0] * b[0] + a[1] * b[1]
    s = 0.0
    for i in range(n):
        s += a[i] * b[i]
    return s


def _violation(u: list[float], gn: list[list[float]], bn: list[float], lo: list[float],
               hi: list[float]) -> float:
    """Largest violation of the normalised rows and the box at u (input units); ≤ 0 means feasible."""
    worst = -math.inf
    for i, x in enumerate(u):
        d = lo[i] - x
        if d > worst:
            worst = d
        d = x - hi[i]
        if d > worst:
            worst = d
    d = _row_violation(u, gn, bn)
    return d if d > worst else worst


def _row_violation(u: list[float], gn: list[list[float]], bn: list[float]) -> float:
    """Largest violation of the normalised rows at u (input units), −inf without rows."""
    worst = -math.inf
    for i, g in enumerate(gn):
        d = bn[i] - _dot(g, u)
        if d > worst:
            worst = d
    return worst


def _as_list(v: Sequence[float] | Array, m: int) -> list[float]:
    if type(v) is np.ndarray and v.ndim == 1 and v.dtype == np.float64:
        out = v.tolist()  # the per-step case, without the conversions below
    else:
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
