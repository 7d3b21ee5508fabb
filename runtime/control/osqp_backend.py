"""One OSQP problem set up once and re-solved with new data each control step (the CBF-QP's QP backend).

The per-step path calls the solver object under ``osqp.OSQP`` directly (osqp ≥ 1.0 keeps it in the private
attribute ``_solver``; :func:`private_solver` is the only place that reaches for it): the Python wrapper's
``update``/``solve`` add ~13 µs per step (bound clipping, a derivative cache, a SimpleNamespace of every info
field, a warning), more than the solve itself on these problems. Where that object is missing or lacks a
method used here, the wrapper's public methods are used instead (``fast_path=None``); ``fast_path=True``
makes its absence an error, ``fast_path=False`` forces the public path. Both give identical results.

Every update is checked before OSQP sees it (finite q and A, bounds within ±OSQP_INFTY, l ≤ u) and every
return code after: data OSQP did not take would otherwise leave the previous problem in place and its
solution would be returned as if it were the new one. A rejected update gives :data:`REJECTED`, never a
stale or non-finite x.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol

import numpy as np
import osqp
import scipy.sparse as sp

from runtime.barriers.barrier import Array
from runtime.errors import InvalidParameterError, SolverError

#: OSQP's infinity: bounds at or beyond it are treated as infinite, and a lower bound above it is rejected.
OSQP_INFTY = float(osqp.constant("OSQP_INFTY"))
#: ``OsqpResult.status`` when the data never reached OSQP (not an OSQP status value).
REJECTED = -1000
CONVERGED = int(osqp.SolverStatus.OSQP_SOLVED)
#: Statuses with a usable iterate: solved (accurately or not), or stopped early at max_iter / time limit
#: (as plain ints: comparing an int with a pybind11 enum is slow on the per-step path).
USABLE = frozenset(int(s) for s in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
                                    osqp.SolverStatus.OSQP_MAX_ITER_REACHED,
                                    osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED))

# Control-loop settings. Tolerances well below an actuator's resolution; rho = 1 suits the normalised rows
# (fewer iterations than the default 0.1 in Simulation 1). rho adapts every 25 iterations instead of OSQP's
# default (0 = by measured setup time), which is not reproducible run to run and was seen to stall a feasible
# 2-variable QP at max_iter. Polishing is off: osqp 1.1 prints "Polishing not needed" from C, even with
# verbose=False; where ADMM does not deliver, :func:`runtime.control.refine.refine` finds the exact
# active-set solution instead.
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

_new = tuple.__new__
_NEEDED = ("update_data_vec", "update_data_mat", "solve", "info", "solution")


class OsqpResult(NamedTuple):
    """What one solve returned: OSQP status value (or :data:`REJECTED`), iterations, x (None if absent)."""

    status: int
    iterations: int
    x: list[float] | None


class LowLevelSolver(Protocol):
    """The methods of osqp's compiled solver object that the fast path uses (osqp 1.x bindings)."""

    def update_data_vec(self, q: Array | None, l: Array | None, u: Array | None) -> int: ...  # noqa: E741

    def update_data_mat(self, p_x: Array | None, p_i: Any, a_x: Array | None, a_i: Any) -> int: ...

    def solve(self) -> int: ...

    @property
    def info(self) -> Any: ...

    @property
    def solution(self) -> Any: ...


def private_solver(prob: osqp.OSQP) -> LowLevelSolver | None:
    """The compiled solver under a set-up ``osqp.OSQP`` (private ``_solver``), or None where it is missing or
    lacks a method the fast path calls."""
    low = getattr(prob, "_solver", None)
    if low is None or not all(hasattr(low, n) for n in _NEEDED):
        return None
    return low  # type: ignore[no-any-return]  # checked for the methods LowLevelSolver names


def _finite(values: list[float]) -> bool:
    """Every value finite (one C call: fsum is inf or NaN with any such entry, and raises on overflow)."""
    try:
        return math.isfinite(math.fsum(values))
    except OverflowError:  # finite entries whose sum overflows: too large for OSQP's arithmetic anyway
        return False


def _in_bounds(values: list[float]) -> bool:
    """Every value finite and within ±OSQP_INFTY."""
    return _finite(values) and -OSQP_INFTY <= min(values) and max(values) <= OSQP_INFTY


class OsqpBackend:
    """One OSQP problem min ½xᵀPx + qᵀx s.t. l ≤ Ax ≤ u, set up once; each :meth:`solve` updates the leading
    entries of q, the leading ``k`` entries of l and the leading values of A (CSC order), then solves.

    Parameters
    ----------
    P, A : scipy.sparse.csc_matrix
        Upper triangle of P, and A, with the sparsity every later solve keeps.
    q, lo, hi : arrays
        Initial q, l, u; u and the entries of l beyond ``k`` are never updated.
    settings : dict
        OSQP settings (see :data:`DEFAULT_OSQP_SETTINGS`).
    k, m : int
        Number of updatable rows of l, and of leading CSC columns of A whose values are updated (m·(k+1)
        values: each column holds k row entries and one more, e.g. its bound row).
    fast_path : bool or None
        Use the compiled solver object directly (None: where available; True: required; False: never).

    Raises
    ------
    InvalidParameterError
        ``fast_path=True`` but the installed osqp has no usable private solver object, or OSQP rejects a
        setting.
    SolverError
        OSQP rejected the setup (e.g. P not positive semidefinite).
    """

    def __init__(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, lo: Array, hi: Array,
                 settings: dict[str, Any], k: int, m: int, *, fast_path: bool | None = None) -> None:
        self._q, self._l, self._u = np.array(q, dtype=float), np.array(lo, dtype=float), np.array(hi, float)
        self._ax = np.array(A.data, dtype=float)
        self._prob = osqp.OSQP()
        try:
            self._prob.setup(P, self._q, A, self._l, self._u, **settings)
        except osqp.OSQPException as exc:
            raise SolverError("OSQP rejected the QP setup", osqp_error=exc.args) from exc
        except (ValueError, TypeError) as exc:  # the wrapper's checks of the settings
            raise InvalidParameterError(f"osqp_settings rejected by OSQP: {exc}",
                                        osqp_settings=settings) from exc
        low = private_solver(self._prob) if fast_path is not False else None
        if fast_path and low is None:
            raise InvalidParameterError(
                f"fast_path=True needs osqp's compiled solver object (osqp.OSQP()._solver with "
                f"{', '.join(_NEEDED)}); this osqp has none: pass fast_path=None",
                fast_path=fast_path, osqp_version=osqp.__version__)
        self._low = low
        self._k, self._m = k, m
        # What OSQP holds now (the set-up values of the k CBF rows of l and of the m leading columns of A):
        # parts equal to these are not sent again. None: unknown (after a failed update), send again.
        self._sent_l: list[float] | None = self._l[:k].tolist()
        self._sent_a: list[float] | None = self._ax[:m * (k + 1)].tolist()

    @property
    def fast_path(self) -> bool:
        """Whether solves call the compiled solver object directly."""
        return self._low is not None

    def solve(self, q_head: list[float], l_rows: list[float], a_head: list[float]) -> OsqpResult:
        """Solve with q[:len(q_head)] = q_head, l[:k] = l_rows and the leading values of A = a_head.

        The lists are kept as the record of what OSQP holds: the caller must not modify them afterwards.
        Data that fails the checks in the module docstring, or that OSQP refuses, gives a :data:`REJECTED`
        result and is sent again in full next time.
        """
        new_l = l_rows != self._sent_l
        new_a = a_head != self._sent_a
        if (len(l_rows) != self._k or len(a_head) != self._m * (self._k + 1) or not _finite(q_head)
                or (new_l and not _in_bounds(l_rows)) or (new_a and not _finite(a_head))):
            return OsqpResult(REJECTED, 0, None)
        self._q[:len(q_head)] = q_head
        if new_l:
            self._l[:len(l_rows)] = l_rows
        if new_a:
            self._ax[:len(a_head)] = a_head
        low = self._low
        if low is None:
            return self._solve_public(l_rows if new_l else None, a_head if new_a else None)
        if low.update_data_vec(self._q, self._l if new_l else None, None) != 0:
            self._sent_l = None
            return OsqpResult(REJECTED, 0, None)
        self._sent_l = l_rows
        if new_a:
            if low.update_data_mat(None, None, self._ax, None) != 0:
                self._sent_a = None
                return OsqpResult(REJECTED, 0, None)
            self._sent_a = a_head
        if low.solve() != 0:
            return OsqpResult(REJECTED, 0, None)
        info, x = low.info, low.solution.x
        # tuple.__new__ directly: the NamedTuple's generated __new__ is a Python-level call
        return _new(OsqpResult, (int(info.status_val), int(info.iter), None if x is None else x.tolist()))

    def _solve_public(self, l_rows: list[float] | None, a_head: list[float] | None) -> OsqpResult:
        # The same updates as the fast path (u is constant; l and A only when changed), through the wrapper.
        # It ignores the update return codes: the checks in solve() are what guard this path.
        update: dict[str, Array] = {"q": self._q}
        if l_rows is not None:
            update["l"] = self._l
            self._sent_l = None
        if a_head is not None:
            update["Ax"] = self._ax
            self._sent_a = None
        try:
            self._prob.update(**update)
            res = self._prob.solve(raise_error=False)
        except (osqp.OSQPException, ValueError):
            return OsqpResult(REJECTED, 0, None)
        if l_rows is not None:
            self._sent_l = l_rows
        if a_head is not None:
            self._sent_a = a_head
        x = None if res.x is None else res.x.tolist()
        return OsqpResult(int(res.info.status_val), int(res.info.iter), x)
