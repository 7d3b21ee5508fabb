"""The fallback chain that turns a :class:`~runtime.control.problem.CbfProblem` into an input (eqs. 6–7, 41).

Links, in order (the status says which one delivered u; counts are kept in ``stats``):

1. ``reference_feasible`` — u_ref already satisfies every active row and the bounds. It is then the exact
   minimiser (W ≻ 0), so OSQP is skipped. This is a verified optimum, not a pass-through.
2. ``optimal`` — the hard QP min ‖u − u_ref‖²_W s.t. ĝ_j·u ≥ b̂_j, u_min ≤ u ≤ u_max, solved by OSQP
   (converged) and checked: every row holds to ``accept_tol`` at the applied (box-clipped) input. Where OSQP
   does not deliver that (ADMM stalls when a row is nearly parallel to a bound, stops at max_iter, or reports
   a degenerate feasible set infeasible), the exact active-set solution around its iterate is tried
   (:func:`~runtime.control.refine.refine`, KKT-verified) before falling back.
   ``feasible_inexact`` — OSQP stopped early and no exact solution was found, but its iterate passes the
   check: safe, possibly not the minimum-deviation input.
3. ``relaxed`` — the hard QP is infeasible or its iterate fails the check: a second QP with one slack
   s_j ≥ 0 per row, ĝ_j·u + s_j ≥ b̂_j (i.e. L_f h_j + L_g h_j u + ‖L_g h_j‖ s_j ≥ −Γ(h_j)), cost
   ‖u − u_ref‖²_W + ρ1·Σ s_j + ρ2·Σ s_j². The box stays hard, so this QP is always feasible; the slack the
   applied input needs is reported per row (in units of dh/dt) and the remaining violation alongside.
4. ``brake`` — the relaxed QP returned no usable iterate either (an OSQP error or rejected data), or a
   violated row has no control authority: the caller's braking input (clipped to the bounds) is applied.
   Without one, :class:`~runtime.errors.QpInfeasibleError` is raised with the rows as context. u_ref is
   never passed through unchecked, and no link returns a non-finite or stale input.

With ``exact=True`` both QPs are solved by the exact dense active-set solver of
:mod:`runtime.control.dense_qp` instead of OSQP (same links, same checks; ``feasible_inexact`` cannot
occur and iterations are 0): the reference of the one-call C step (``codegen/csrc/step2d.c``,
:mod:`runtime.control.native_step`).

Both QPs are set up once with a fixed sparsity for ``k`` CBF rows; a row slot not used in a step gets
l = −inf, so the trigger can switch rows on and off without a new setup. Every solve updates q and, where
they changed, the CBF rows of l and the values of A, and warm-starts from the previous solution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from runtime.barriers.barrier import Array, dot
from runtime.control.dense_qp import DenseQp
from runtime.control.osqp_backend import CONVERGED, OSQP_INFTY, USABLE, OsqpBackend, OsqpResult
from runtime.control.problem import CbfProblem, feasible, max_violation, row_violation, slack
from runtime.control.records import (
    STATUS_BRAKE,
    STATUS_INEXACT,
    STATUS_OPTIMAL,
    STATUS_REFERENCE,
    STATUS_RELAXED,
    STATUSES,
    Status,
)
from runtime.control.refine import refine
from runtime.errors import InvalidParameterError, NonFiniteInputError, QpInfeasibleError

#: What the chain hands back before any array is made: u, status, OSQP iterations, slack (k,), violation.
Chained = tuple[list[float], Status, int, list[float], float]
_Maybe = list[float] | None
_F64 = np.dtype(np.float64)  # the native float64 dtype (other byte orders take the general path)


@dataclass
class ChainStats:
    """Steps per status, and steps where the hard QP did not deliver (relaxed or brake)."""

    counts: dict[str, int] = field(default_factory=lambda: {s: 0 for s in STATUSES})
    hard_failures: int = 0


def hard_qp(W: Array, lo: Array, hi: Array, k: int, settings: dict[str, Any],
            fast_path: bool | None) -> OsqpBackend:
    """The hard QP in x = u: P = 2W, A = [G; I] with G dense (k, m) and l = −inf in every row slot."""
    m = W.shape[0]
    # CSC column j holds G[:, j] then the bound row k + j.
    indices = np.concatenate([np.r_[np.arange(k), k + j] for j in range(m)])
    indptr = np.arange(m + 1) * (k + 1)
    ax = np.zeros((m, k + 1))
    ax[:, k] = 1.0
    A = sp.csc_matrix((ax.ravel(), indices, indptr), shape=(k + m, m))
    l_ = np.concatenate([np.full(k, -OSQP_INFTY), lo])
    u_ = np.concatenate([np.full(k, OSQP_INFTY), hi])
    return OsqpBackend(sp.csc_matrix(2.0 * np.triu(W)), np.zeros(m), A, l_, u_, settings, k, m,
                       fast_path=fast_path)


def relaxed_qp(W: Array, lo: Array, hi: Array, k: int, rho1: float, rho2: float, settings: dict[str, Any],
               fast_path: bool | None) -> OsqpBackend:
    """The relaxed QP in x = (u, s): P = blkdiag(2W, 2ρ2·I), q = (−2W u_ref, ρ1·1), rows ĝ·u + s ≥ b̂, the
    box, s ≥ 0. The u-columns of A have the hard QP's layout, so the same updates apply."""
    m = W.shape[0]
    n = m + k
    cols_idx: list[Array] = [np.r_[np.arange(k), k + j] for j in range(m)]
    cols_idx += [np.array([i, k + m + i]) for i in range(k)]  # s_i: its CBF row and its bound row
    indices = np.concatenate(cols_idx)
    indptr = np.concatenate([[0], np.cumsum([c.size for c in cols_idx])])
    u_ax = np.zeros((m, k + 1))
    u_ax[:, k] = 1.0
    s_ax = np.ones((k, 2))  # slack coefficient 1 in its (normalised) row, and s_i ≥ 0
    data = np.concatenate([u_ax.ravel(), s_ax.ravel()])
    A = sp.csc_matrix((data, indices, indptr), shape=(k + m + k, n))
    P = np.zeros((n, n))
    P[:m, :m] = 2.0 * W
    P[m:, m:] = 2.0 * rho2 * np.eye(k)
    l_ = np.concatenate([np.full(k, -OSQP_INFTY), lo, np.zeros(k)])
    u_ = np.concatenate([np.full(k, OSQP_INFTY), hi, np.full(k, OSQP_INFTY)])
    q = np.concatenate([np.zeros(m), np.full(k, rho1)])
    return OsqpBackend(sp.csc_matrix(np.triu(P)), q, A, l_, u_, settings, k, m, fast_path=fast_path)


class FallbackChain:
    """Links 1–4 of the module docstring for problems of up to ``k`` rows in m inputs.

    Parameters
    ----------
    W : (m, m) array
        SPD weight of ‖u − u_ref‖²_W.
    lo, hi : (m,) arrays
        The input box (finite).
    k : int
        Row slots of both QPs (``max_constraints``).
    rho1, rho2 : float
        ρ1, ρ2 of the relaxed QP.
    accept_tol : float
        Largest normalised row violation (input units) accepted from OSQP.
    shortcut_reference : bool
        Link 1 on or off.
    settings : dict
        OSQP settings of both QPs.
    fast_path : bool or None
        See :class:`~runtime.control.osqp_backend.OsqpBackend`.
    exact : bool
        Solve both QPs with :class:`~runtime.control.dense_qp.DenseQp` instead of OSQP (module docstring).
    """

    def __init__(self, W: Array, lo: Array, hi: Array, k: int, rho1: float, rho2: float, accept_tol: float,
                 shortcut_reference: bool, settings: dict[str, Any], fast_path: bool | None = None,
                 exact: bool = False) -> None:
        self.W, self.m, self.k = W, W.shape[0], k
        self._w_rows: list[list[float]] = W.tolist()
        self._lo: list[float] = lo.tolist()
        self._hi: list[float] = hi.tolist()
        self.accept_tol, self.shortcut_reference = accept_tol, shortcut_reference
        self.rho1, self.rho2, self.exact = rho1, rho2, exact
        self.stats = ChainStats()
        self.hard = hard_qp(W, lo, hi, k, settings, fast_path)
        self.relaxed = relaxed_qp(W, lo, hi, k, rho1, rho2, settings, fast_path)

    def run(self, p: CbfProblem, u_brake: Sequence[float] | Array | None) -> Chained:
        """The input for problem ``p`` (built for this chain's box) and how it was found."""
        ur, gn, bn = p.u_ref, p.g, p.b
        iters = 0
        if not p.no_authority:
            if self.shortcut_reference and feasible(ur, gn, bn, self._lo, self._hi):
                self.stats.counts[STATUS_REFERENCE] += 1  # _done inlined on the most frequent link
                return ur, STATUS_REFERENCE, 0, [0.0] * p.k, 0.0
            if not p.beyond_reach:  # a row out of every admissible input's reach: the hard QP is infeasible
                if self.exact:
                    u = self._dense(p, relaxed=False)
                    exact, it = u is not None, 0
                else:
                    u, exact, it = self._solve(self.hard, ur, gn, bn)
                iters += it
                # u is clipped to the box (_accept), so only the rows can fail the check
                ok = u is not None and row_violation(u, gn, bn) <= self.accept_tol
                if not (ok and exact) and not self.exact:
                    # ADMM stalls on nearly parallel rows/bounds or a degenerate feasible set: try the exact
                    # active-set solution around its iterate before settling for it or relaxing.
                    u_exact = refine(ur, self.W, gn, bn, self._lo, self._hi, u)
                    if u_exact is not None:
                        u, ok, exact = u_exact, True, True
                if ok and u is not None:
                    return self._done(u, STATUS_OPTIMAL if exact else STATUS_INEXACT, iters, [0.0] * p.k,
                                      max_violation(p, u))
            self.stats.hard_failures += 1
            if self.exact:
                u, it = self._dense(p, relaxed=True), 0
            else:
                u, _, it = self._solve(self.relaxed, ur, gn, bn)
            iters += it
            if u is not None:
                return self._done(u, STATUS_RELAXED, iters, slack(p, u), max_violation(p, u))
        else:
            self.stats.hard_failures += 1  # a violated row no input can influence: no QP can help
        return self._brake(p, u_brake, iters)

    def _brake(self, p: CbfProblem, u_brake: Sequence[float] | Array | None, iters: int) -> Chained:
        rows, dead = p.rows, list(p.no_authority)
        if u_brake is None:
            raise QpInfeasibleError(
                "no input satisfies the CBF rows (QP and slack relaxation failed, or a violated row has no "
                "control authority) and no braking input was given; pass u_brake",
                rows=rows, h=[p.h[j] for j in rows], rhs=[b * n for b, n in zip(p.b, p.norms, strict=True)],
                lg=[p.lg[j] for j in rows], u_ref=p.u_ref, rows_without_authority=dead,
            )
        ub = as_list("u_brake", u_brake, self.m)
        for x in ub:
            if not math.isfinite(x):
                raise NonFiniteInputError("u_brake must be finite (the last link of the fallback chain)",
                                          u_brake=ub)
        u = [min(max(x, lo), hi) for x, lo, hi in zip(ub, self._lo, self._hi, strict=True)]
        viol = max([max_violation(p, u), *(r for _, r in dead)])
        return self._done(u, STATUS_BRAKE, iters, [0.0] * p.k, viol)

    def _done(self, u: list[float], status: Status, iters: int, slack_: list[float], viol: float) -> Chained:
        self.stats.counts[status] += 1
        return u, status, iters, slack_, viol

    def _dense(self, p: CbfProblem, relaxed: bool) -> _Maybe:
        """The exact hard or relaxed QP of ``p`` (:mod:`runtime.control.dense_qp`), or None."""
        return DenseQp(self._w_rows, p.u_ref, p.g, p.b, self._lo, self._hi, self.rho1, self.rho2,
                       relaxed).solve()

    def _solve(self, qp: OsqpBackend, ur: list[float], gn: list[list[float]],
               bn: list[float]) -> tuple[_Maybe, bool, int]:
        # ‖u − u_ref‖²_W = ½ uᵀ(2W)u − (2W u_ref)ᵀu + const
        q = [-2.0 * dot(row, ur) for row in self._w_rows]
        res = qp.solve(q, *_pack_rows(gn, bn, self.k, self.m))
        return (*self._accept(res), res.iterations)

    def _accept(self, res: OsqpResult) -> tuple[_Maybe, bool]:
        """(u clipped to the box, converged) from an OSQP result, or (None, False) if there is no usable x."""
        status = res.status
        if status not in USABLE:
            return None, False
        x, m = res.x, self.m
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
        return u, status == CONVERGED


def _pack_rows(gn: list[list[float]], bn: list[float], k: int, m: int) -> tuple[list[float], list[float]]:
    """The CBF rows as OSQP sees them: l of the k row slots (−inf for unused ones) and the u-column values
    of A in CSC order (column j: G[0, j] … G[k−1, j], then its bound row's 1)."""
    r = len(bn)
    lo = bn + [-OSQP_INFTY] * (k - r) if r < k else bn
    a: list[float] = []
    for j in range(m):
        for g in gn:  # a plain loop: a comprehension is a function call in Python 3.11
            a.append(g[j])
        if r < k:
            a.extend([0.0] * (k - r))
        a.append(1.0)
    return lo, a


def as_list(name: str, v: Sequence[float] | Array, m: int) -> list[float]:
    """An input vector of length m as plain floats."""
    if type(v) is np.ndarray and v.dtype is _F64 and v.ndim == 1:  # `is`: ~0.1 µs less than `==`
        out: list[float] = v.tolist()  # the per-step case, without the conversions below
    else:
        try:
            out = np.asarray(v, dtype=float).ravel().tolist()
        except (TypeError, ValueError) as exc:
            raise InvalidParameterError(f"{name} must be a vector of numbers", **{name: v}) from exc
    if len(out) != m:
        raise InvalidParameterError(f"{name} must have length m = {m}", **{name: out})
    return out
