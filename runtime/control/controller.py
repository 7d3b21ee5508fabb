"""CBF-QP safety filter (paper eqs. 3–4, 6–7, 40–41): the minimum-deviation input subject to one CBF row
per obstacle whose trigger is active, solved with OSQP through a fallback chain.

    min_u  ‖u − u_ref‖²_W
    s.t.   L_f h_j + L_g h_j u ≥ −Γ(h_j)      for every obstacle j whose trigger is active (eq. 41)
           u_min ≤ u ≤ u_max

with Γ an extended class-K function (linear Γ(h) = γ·h by default, eq. 3). One path for every entry point:
the rows are built into a :class:`~runtime.control.problem.CbfProblem` (normalised rows, dropped and
authority-less rows, the box), which :class:`~runtime.control.chain.FallbackChain` solves (statuses and their
meaning there). :meth:`CbfQpController.step` evaluates the barriers first, :meth:`~CbfQpController.
step_evaluations` takes evaluations, :meth:`~CbfQpController.solve` takes explicit rows;
:meth:`~CbfQpController.build_problem` and :meth:`~CbfQpController.solve_problem` expose the two halves.

Only numpy, scipy.sparse (the matrix format OSQP takes; a dependency of osqp) and osqp are imported.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from runtime.barriers.barrier import (
    Array,
    BodyRates,
    CbfEvaluation,
    flat_drift,
    flat_input,
    lie_derivatives,
    lie_derivatives_flat,
)
from runtime.control import dense_qp, params
from runtime.control.chain import Chained, FallbackChain, as_list
from runtime.control.class_k import GammaFn, as_gamma
from runtime.control.osqp_backend import DEFAULT_OSQP_SETTINGS
from runtime.control.problem import CbfProblem, build_problem
from runtime.control.records import BodyState, ObstacleTerm, QpSolution, StepRecord
from runtime.errors import InvalidParameterError

_FlatA = tuple[list[float], list[tuple[float, ...]]] | None
_new_object = object.__new__
#: Slices of a step record's flat array and the shape of L_g h (:meth:`CbfQpController._record_cuts`).
_Cuts = tuple[slice, slice, slice, slice, slice, slice, slice, slice, slice, tuple[int, int]]


class CbfQpController:
    """Minimum-deviation CBF safety filter over up to ``max_constraints`` obstacles (eq. 41).

    Parameters
    ----------
    u_min, u_max : (m,) array_like
        Input bounds (finite, |bound| ≤ 1e15, u_min ≤ u_max), in the plant's input units.
    weights : (m,) or (m, m) array_like, optional
        W in ‖u − u_ref‖²_W: a positive diagonal or a symmetric positive definite matrix. Identity by default.
    gamma : float or callable
        Linear gain γ > 0 [1/s] or an extended class-K function Γ(h) (Γ(0) = 0, increasing).
    max_constraints : int
        Number of CBF rows the QP is built for (≥ 1); more rows in a step raise ``InvalidParameterError``.
    slack_linear, slack_quadratic : float
        ρ1, ρ2 ≥ 0 of the relaxed QP (per unit of normalised row violation, input units), not both 0.
    accept_tol : float
        Largest normalised row violation (input units, ≥ 0) accepted from OSQP before falling back.
    lg_floor : float
        ‖L_g h‖ (≥ 0) below which a row is treated as having no control authority.
    shortcut_reference : bool
        Skip OSQP when u_ref is feasible (status ``reference_feasible``).
    osqp_settings : dict, optional
        Overrides of :data:`~runtime.control.osqp_backend.DEFAULT_OSQP_SETTINGS`.
    osqp_fast_path : bool or None
        Call OSQP's compiled solver directly (None: where available, True: required, False: never); see
        :mod:`runtime.control.osqp_backend`.
    qp_solver : {"osqp", "exact"}
        OSQP with the exact active-set refinement (default), or the exact dense active-set solver of
        :mod:`runtime.control.dense_qp` for both QPs (at most 4 inputs and 6 rows; the reference of the
        one-call C step, :mod:`runtime.control.native_step`).

    Raises
    ------
    InvalidParameterError
        Any argument out of its range; the message names it.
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
        osqp_fast_path: bool | None = None,
        qp_solver: str = "osqp",
    ) -> None:
        self.u_min, self.u_max = params.input_bounds(u_min, u_max)
        self.m = m = self.u_min.size
        self.k_max = params.positive_int("max_constraints", max_constraints)
        self.W = params.weight_matrix(weights, m)
        self.gamma: GammaFn = as_gamma(gamma)
        self.slack_linear = params.non_negative("slack_linear", slack_linear)
        self.slack_quadratic = params.non_negative("slack_quadratic", slack_quadratic)
        if self.slack_linear == 0.0 and self.slack_quadratic == 0.0:
            raise InvalidParameterError("slack_linear and slack_quadratic must not both be 0 (the relaxed QP "
                                        "would ignore every row)", slack_linear=0.0, slack_quadratic=0.0)
        self.accept_tol = params.non_negative("accept_tol", accept_tol)
        self.lg_floor = params.non_negative("lg_floor", lg_floor)
        self.shortcut_reference = bool(shortcut_reference)
        if osqp_settings is not None and not isinstance(osqp_settings, dict):
            raise InvalidParameterError("osqp_settings must be a dict", osqp_settings=osqp_settings)
        settings = {**DEFAULT_OSQP_SETTINGS, **(osqp_settings or {})}
        if osqp_fast_path is not None and not isinstance(osqp_fast_path, bool):  # `in` fails on arrays
            raise InvalidParameterError("osqp_fast_path must be None, True or False",
                                        osqp_fast_path=osqp_fast_path)
        if qp_solver not in ("osqp", "exact"):
            raise InvalidParameterError("qp_solver must be 'osqp' or 'exact'", qp_solver=qp_solver)
        if qp_solver == "exact" and (m > dense_qp.M_MAX or self.k_max > dense_qp.R_MAX):
            raise InvalidParameterError(f"qp_solver='exact' supports at most {dense_qp.M_MAX} inputs and "
                                        f"{dense_qp.R_MAX} rows", m=m, max_constraints=self.k_max)
        self.qp_solver = qp_solver
        self._lo, self._hi = self.u_min.tolist(), self.u_max.tolist()
        self._cuts: dict[int, _Cuts] = {}
        self._chain = FallbackChain(self.W, self.u_min, self.u_max, self.k_max, self.slack_linear,
                                    self.slack_quadratic, self.accept_tol, self.shortcut_reference, settings,
                                    osqp_fast_path, exact=qp_solver == "exact")

    def _record_cuts(self, k: int) -> _Cuts:
        """The slices of a step record's flat array for k obstacles (u, u_ref, h, α*, α0, d_min, L_f h,
        slack, L_g h) and the shape of L_g h: built once per k, so a step makes no slice objects."""
        m, o = self.m, 2 * self.m
        s = [slice(o + i * k, o + (i + 1) * k) for i in range(6)]  # the six per-obstacle vectors
        cuts = (slice(0, m), slice(m, o), s[0], s[1], s[2], s[3], s[4], s[5], slice(o + 6 * k, None), (k, m))
        self._cuts[k] = cuts  # a dict item store: atomic, and any thread computes the same value
        return cuts

    @property
    def stats(self) -> dict[str, int]:
        """Steps per status, plus ``hard_failures`` (steps where the hard QP did not deliver)."""
        s = self._chain.stats
        return {**s.counts, "hard_failures": s.hard_failures}

    # --- explicit rows --------------------------------------------------------------------------------------
    def build_problem(
        self,
        u_ref: Sequence[float] | Array,
        h: Sequence[float] | Array,
        lf: Sequence[float] | Array,
        lg: Sequence[Sequence[float]] | Array,
        active: Sequence[bool] | Array,
    ) -> CbfProblem:
        """The QP of explicit rows: h (k,), L_f h (k,) [1/s], L_g h (k, m), active (k,); see
        :mod:`runtime.control.problem`.

        Raises
        ------
        InvalidParameterError
            Lengths that do not agree (u_ref not m, h / lf / lg / active not one k, lg not (k, m)), or more
            rows to send than ``max_constraints``.
        NonFiniteInputError
            A non-finite u_ref or row.
        """
        hv, lfv = params.vector("h", h), params.vector("lf", lf)
        k = hv.size
        try:
            lga = np.asarray(lg, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError("lg must be a (k, m) matrix of numbers", lg=lg) from exc
        if k == 0 and lga.size == 0:
            lga = lga.reshape(0, self.m)
        try:
            act = np.asarray(active)
        except (TypeError, ValueError) as exc:  # ragged nesting
            raise InvalidParameterError("active must be a length-k vector of booleans",
                                        active=active) from exc
        if lfv.size != k or act.shape != (k,) or lga.shape != (k, self.m):
            raise InvalidParameterError(f"h, lf, active need one length k and lg the shape (k, {self.m})",
                                        h=hv.shape, lf=lfv.shape, active=act.shape, lg=lga.shape)
        if act.dtype != bool and not np.all((act == 0) | (act == 1)):
            raise InvalidParameterError("active must hold booleans", active=act.tolist())
        return build_problem(as_list("u_ref", u_ref, self.m), hv.tolist(), lfv.tolist(), lga.tolist(),
                             act.astype(bool).tolist(), self.gamma, self.lg_floor, self.k_max, self._lo,
                             self._hi)

    def solve_problem(self, problem: CbfProblem, *,
                      u_brake: Sequence[float] | Array | None = None) -> QpSolution:
        """Run the fallback chain on a problem from :meth:`build_problem` of this controller."""
        if problem.lo != self._lo or problem.hi != self._hi or len(problem.u_ref) != self.m:
            raise InvalidParameterError("problem was built for another controller (box or inputs differ)")
        return _solution(self._chain.run(problem, u_brake))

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
        """:meth:`solve_problem` of :meth:`build_problem` (explicit rows h, L_f h, L_g h, active)."""
        return _solution(self._chain.run(self.build_problem(u_ref, h, lf, lg, active), u_brake))

    # --- barrier evaluations --------------------------------------------------------------------------------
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
        obstacles = _obstacle_terms(ego, obstacles)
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
        rows only; A's rates are converted to plain floats once per step
        (:func:`runtime.barriers.barrier.flat_input`).
        """
        t_q = time.perf_counter()
        t_start = t_q if t_start is None else t_start
        k, m = len(evaluations), self.m
        if len(obstacle_rates) != k:
            raise InvalidParameterError(f"{k} evaluations but {len(obstacle_rates)} obstacle rates",
                                        evaluations=k, obstacle_rates=len(obstacle_rates))
        ur = as_list("u_ref", u_ref, m)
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
        problem = build_problem(ur, h, lf, lg, active, self.gamma, self.lg_floor, self.k_max, self._lo,
                                self._hi)
        u, status, iters, slack, viol = self._chain.run(problem, u_brake)
        # One array for every float of the record (each np.array call costs ~0.5 µs on this path), sliced;
        # the list built by one display (seven ``+`` would copy it seven times).
        flat = [*u, *ur, *h, *alpha, *alpha0, *d_min, *lf, *slack]
        for row in lg:
            flat += row
        vals = np.array(flat, dtype=float)
        cuts = self._cuts.get(k) or self._record_cuts(k)
        c_u, c_ur, c_h, c_al, c_a0, c_d, c_lf, c_s, c_lg, shape_lg = cuts
        rec = {
            "u": vals[c_u], "u_ref": vals[c_ur], "status": status, "iterations": iters,
            "h": vals[c_h], "alpha": vals[c_al], "alpha0": vals[c_a0], "d_min": vals[c_d],
            "active": np.array(active, dtype=bool), "lf": vals[c_lf], "slack": vals[c_s],
            "lg": vals[c_lg].reshape(shape_lg), "max_violation": viol, "barrier_time": barrier_time,
        }
        t_end = time.perf_counter()  # record assembly included: it is part of every step
        rec["qp_time"], rec["total_time"] = t_end - t_q, t_end - t_start
        out = _new_object(StepRecord)  # fast_record inlined: one call less per step
        out.__dict__.update(rec)
        return out


def _obstacle_terms(ego: Any, obstacles: Any) -> Sequence[ObstacleTerm]:
    """``obstacles`` as a sequence of ObstacleTerm and ``ego`` a BodyState, or InvalidParameterError."""
    if not isinstance(ego, BodyState):
        raise InvalidParameterError("ego must be a BodyState", ego=type(ego).__name__)
    if not isinstance(obstacles, (list, tuple)):
        try:
            obstacles = list(obstacles)
        except TypeError:
            raise InvalidParameterError("obstacles must be a sequence of ObstacleTerm",
                                        obstacles=type(obstacles).__name__) from None
    for o in obstacles:
        if not isinstance(o, ObstacleTerm):
            raise InvalidParameterError("obstacles must hold ObstacleTerm records", obstacle=type(o).__name__)
    return obstacles  # type: ignore[no-any-return]


def _solution(c: Chained) -> QpSolution:
    u, status, iters, slack, viol = c
    return QpSolution(np.array(u, dtype=float), status, iters, np.array(slack, dtype=float), viol)


def _flat_ego(drift: BodyRates, inp: BodyRates) -> _FlatA:
    """A's rates in plain-float form (once per step), or None where they are not plain arrays."""
    try:
        return flat_drift(drift), flat_input(inp)
    except (TypeError, ValueError):
        return None


def _row(ev: CbfEvaluation, flat_a: _FlatA, drift_a: BodyRates, drift_b: BodyRates, input_a: BodyRates,
         m: int) -> tuple[float, list[float]]:
    """(L_f h, L_g h) of one active row: plain floats, or NumPy for rates that are not plain arrays."""
    try:
        if flat_a is None:
            raise TypeError("rates of A are not plain arrays")
        lf, lg = lie_derivatives_flat(ev, flat_a[0], flat_drift(drift_b), flat_a[1])
    except (TypeError, ValueError, AttributeError):
        lf, lg_arr = lie_derivatives(ev, drift_a, drift_b, input_a)
        lg = lg_arr.tolist()
    if len(lg) != m:
        raise InvalidParameterError(f"L_g h has {len(lg)} entries, the controller has m = {m} inputs",
                                    lg=lg, m=m)
    return lf, lg
