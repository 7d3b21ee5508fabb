"""The whole CBF-QP control step of a planar body in one C call (issue 12 item 3): ``<model>_step2d_call``
(``codegen/csrc/step2d.c``) evaluates every obstacle's 2D DP-CBF (the dp2d pipeline, eqs. 36–38, 42), the
Lie derivatives (eq. 40), the normalised rows of eq. 41 and the fallback chain of
:mod:`runtime.control.chain` with the exact dense QP of ``codegen/csrc/dense_qp.c``.

The tested reference is the Python path :class:`~runtime.control.controller.CbfQpController` with
``qp_solver="exact"`` on the same barriers (same links, rows and checks; :mod:`runtime.control.dense_qp` is
the C solver's operation-for-operation twin). Against the default OSQP path the inputs agree to OSQP's
tolerances (eps 1e-6), and ``feasible_inexact`` cannot occur here.

Supported: :class:`~runtime.barriers.cbf2d.DirectionalProjectionCbf2D` barriers with eq. 36's trigger, or
all of them wrapped in :class:`~runtime.barriers.trigger.LatchedBarrier` (the latched trigger, evaluated in C
by the same rule; the latches stay the owners of their state: it is read before and written back after each
call), a linear Γ(h) = γh, at most 4 inputs and 6 obstacles. NumPy and ctypes only.
"""

from __future__ import annotations

import ctypes as C
import struct
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from runtime.barriers.abi import driver_error
from runtime.barriers.barrier import Array, BodyRates, fast_record
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.native import NativeDriver
from runtime.barriers.trigger import LatchedBarrier
from runtime.control import dense_qp, params
from runtime.control.class_k import linear_gamma
from runtime.control.records import STATUSES, BodyState, ObstacleTerm, StepRecord
from runtime.errors import InvalidParameterError
from runtime.native.artifacts import library_arg
from runtime.native.contract import current

_CONTRACT = current()
_DOUBLE = C.sizeof(C.c_double)
#: Doubles per obstacle in step2d_args.x (codegen/csrc/step2d.c).
OBS_SIZE = 13
_ROWS_SIZE = C.sizeof(_CONTRACT.struct("step2d_rows")) // _DOUBLE
_OUT_SIZE = C.sizeof(_CONTRACT.struct("step2d_result")) // _DOUBLE
_IDX = {f: _CONTRACT.offset("step2d_result", f) // _DOUBLE
        for f in ("u", "u_ref", "link", "max_violation", "hard_failure", "failed", "t_barrier", "t_qp")}
_ROW = {f: _CONTRACT.offset("step2d_rows", f) // _DOUBLE for f in ("h", "alpha", "alpha0", "d_min", "active",
                                                                    "lf", "slack", "lg")}
_I_U, _I_UREF, _I_LINK, _I_VIOL, _I_HARD, _I_TB, _I_TQ = (
    _IDX[f] for f in ("u", "u_ref", "link", "max_violation", "hard_failure", "t_barrier", "t_qp"))
Step2dArgs: type[C.Structure] = _CONTRACT.struct("step2d_args")
Dp2dArgs: type[C.Structure] = _CONTRACT.struct("dp2d_args")


class NativeCbfStep2D:
    """:meth:`CbfQpController.step <runtime.control.controller.CbfQpController.step>` for fixed 2D barriers,
    in one C call (module docstring).

    Parameters
    ----------
    barriers : sequence of DirectionalProjectionCbf2D or of LatchedBarrier
        One barrier per obstacle (1 … 6), in the order the obstacles are passed to :meth:`step`: all plain
        (eq. 36), or all latches over a ``DirectionalProjectionCbf2D`` with one release rule (the same
        ``mode``, ``release_cosine`` and ``release_speed``).
    u_min, u_max : (m,) array_like
        Input box (m ≤ 4), as for ``CbfQpController``.
    weights, slack_linear, slack_quadratic, accept_tol, lg_floor, shortcut_reference
        As for ``CbfQpController``.
    gamma : float
        Linear class-K gain γ > 0 [1/s] (a callable Γ is not supported in C).
    library : Library, optional
        The core library (default: :func:`runtime.native.library.load_library`).

    Notes
    -----
    The C call reads only the barriers' shape buffers (never written after construction); the object's own
    buffers are reused every step, so one object serves one control loop (as ``CbfQpController`` does).

    Raises
    ------
    InvalidParameterError
        A parameter out of range, a barrier that is not a ``DirectionalProjectionCbf2D``, or too many inputs
        or obstacles.
    """

    def __init__(self, barriers: Sequence[DirectionalProjectionCbf2D], u_min: Sequence[float] | Array,
                 u_max: Sequence[float] | Array, *, weights: Sequence[float] | Array | None = None,
                 gamma: float = 1.0, slack_linear: float = 1e3, slack_quadratic: float = 1e3,
                 accept_tol: float = 1e-5, lg_floor: float = 1e-9, shortcut_reference: bool = True,
                 library: Any = None) -> None:
        self.u_min, self.u_max = params.input_bounds(u_min, u_max)
        self.m = m = self.u_min.size
        bars = list(barriers) if isinstance(barriers, (list, tuple)) else None
        if bars is None or not 1 <= len(bars) <= dense_qp.R_MAX or m > dense_qp.M_MAX:
            raise InvalidParameterError(f"the one-call step takes 1 … {dense_qp.R_MAX} barriers (a list) and "
                                        f"at most {dense_qp.M_MAX} inputs", m=m,
                                        barriers=None if bars is None else len(bars))
        inner, self._latches, latch = _unwrap(bars)
        self.k = k = len(bars)
        self.W = params.weight_matrix(weights, m)
        linear_gamma(gamma)  # the checks and message of CbfQpController
        rho1 = params.non_negative("slack_linear", slack_linear)
        rho2 = params.non_negative("slack_quadratic", slack_quadratic)
        if rho1 == 0.0 and rho2 == 0.0:
            raise InvalidParameterError("slack_linear and slack_quadratic must not both be 0",
                                        slack_linear=0.0, slack_quadratic=0.0)
        self._barriers = bars
        self._couple = [1.0 if b._couple else 0.0 for b in inner]
        lib = library_arg(library)
        for j, b in enumerate(inner):
            if b.n_max != lib.n_max or b._args.__class__ is not Dp2dArgs:
                raise InvalidParameterError("barrier built for another library (n_max or contract differ)",
                                            obstacle=j, n_max=b.n_max, library_n_max=lib.n_max)
        self._driver = NativeDriver(lib, "step2d", Step2dArgs)
        self._cfn, self._cptr = self._driver.bound_call()
        self._bars = (Dp2dArgs * k)()
        for j, b in enumerate(inner):
            self._bars[j] = b._args  # a copy: pointers into the barrier's shape buffers (kept alive by it)
        self._n_head = 7 * m + 10
        self._nx = self._n_head + OBS_SIZE * k
        self._x: Any = (C.c_double * self._nx)()
        # one pack_into per step; a value that is not a real number is a struct.error (never parsed)
        self._fill = struct.Struct(f"{self._nx}d").pack_into
        self._w = np.ascontiguousarray(self.W, dtype=float).ravel().copy()
        self._lo, self._hi = self.u_min.copy(), self.u_max.copy()
        # the result and the rows in one buffer: one copy per step, the record's arrays are slices of it
        self._buf = np.zeros(_OUT_SIZE + _ROWS_SIZE)
        self._out = self._buf[:_OUT_SIZE]
        self._rows = self._buf[_OUT_SIZE:]
        o = _OUT_SIZE
        self._slices = tuple(slice(o + _ROW[f], o + _ROW[f] + k)
                             for f in ("h", "alpha", "alpha0", "d_min", "active", "lf", "slack"))
        self._lg = slice(o + _ROW["lg"], o + _ROW["lg"] + k * m)
        self._has_brake = False
        a = self._driver.args
        a.bars = C.addressof(self._bars)
        a.x, a.weights, a.lo, a.hi = (C.addressof(self._x), self._w.ctypes.data, self._lo.ctypes.data,
                                      self._hi.ctypes.data)
        a.out, a.rows = self._out.ctypes.data, self._rows.ctypes.data
        a.gamma, a.rho1, a.rho2 = float(gamma), rho1, rho2
        a.lg_floor = params.non_negative("lg_floor", lg_floor)
        a.accept_tol = params.non_negative("accept_tol", accept_tol)
        a.m, a.k, a.shortcut = m, k, 1 if shortcut_reference else 0
        self._imposed: Any = (C.c_double * k)()  # the latch's state, in and out (step2d_args.imposed)
        a.imposed = C.addressof(self._imposed)
        if latch is not None:
            a.latch, a.release_cosine, a.release_speed = 1, latch.release_cosine, latch.release_speed
        self._zero = [0.0] * m
        #: C seconds of the last step (barriers and Lie derivatives + rows and chain), timed inside the call.
        self.c_time = 0.0
        self._counts: dict[str, int] = {s: 0 for s in STATUSES}
        self._hard_failures = 0
        self._status = STATUSES[0]
        self._last_total: float | None = None  # total_time of the last completed step (None: none)

    @property
    def stats(self) -> dict[str, int]:
        """Steps per status, plus ``hard_failures`` (as ``CbfQpController.stats``)."""
        return {**self._counts, "hard_failures": self._hard_failures}

    def step(self, u_ref: Sequence[float] | Array, ego: BodyState, ego_drift: BodyRates,
             ego_input: BodyRates, obstacles: Sequence[ObstacleTerm], *,
             u_brake: Sequence[float] | Array | None = None) -> StepRecord:
        """One control step; arguments and record as ``CbfQpController.step`` (``iterations`` is 0,
        ``barrier_time`` is the C time of the barriers and Lie derivatives, ``qp_time`` the rest). The
        states' positions and velocities and every ``BodyRates`` field are NumPy arrays (as
        :mod:`sims.mobile.unicycle` builds them); u_ref and u_brake may be sequences.

        Raises
        ------
        InvalidParameterError
            Wrong sizes or types, or obstacles whose barriers are not the ones given at construction.
        NonFiniteInputError
            NaN or inf in u_ref, a state or a rate (or in u_brake when the chain reaches it).
        QpInfeasibleError
            The chain is exhausted and no ``u_brake`` was given.
        """
        t0 = time.perf_counter()
        self._run(u_ref, ego, ego_drift, ego_input, obstacles, u_brake)
        rec = self._record(None, t0)
        self._last_total = rec.total_time
        return rec

    def step_input(self, u_ref: Sequence[float] | Array, ego: BodyState, ego_drift: BodyRates,
                   ego_input: BodyRates, obstacles: Sequence[ObstacleTerm], *,
                   u_brake: Sequence[float] | Array | None = None) -> Array:
        """:meth:`step` without building its record: the applied input u (m,) only, for a real-time loop.

        The same C call, checks, errors, latch updates and ``stats`` as :meth:`step`; the record of this
        step is :meth:`last_record` (built on demand, its ``total_time`` is this call's).
        """
        t0 = time.perf_counter()
        self._run(u_ref, ego, ego_drift, ego_input, obstacles, u_brake)
        u: Array = self._out[_I_U:_I_U + self.m].copy()
        self._last_total = time.perf_counter() - t0
        return u

    def last_record(self) -> StepRecord:
        """The record of the last successful :meth:`step_input` (or :meth:`step`) call.

        Raises
        ------
        InvalidParameterError
            No step has succeeded yet, or the last call raised (its buffers are not a step's result).
        """
        if self._last_total is None:
            raise InvalidParameterError("no completed step to report: call step_input first")
        return self._record(self._last_total)

    def _run(self, u_ref: Any, ego: BodyState, drift: BodyRates, inp: BodyRates,
             obstacles: Sequence[ObstacleTerm], u_brake: Any) -> None:
        """Pack, read the latches, call C, write the latches back, count the status (the step's work)."""
        self._last_total = None
        try:
            self._fill(self._x, 0, *self._pack(u_ref, ego, drift, inp, obstacles, u_brake))
        except (TypeError, ValueError, AttributeError, IndexError, struct.error):
            raise self._input_error(u_ref, ego, obstacles) from None
        latches = self._latches
        if latches:
            self._imposed[:] = [1.0 if b.imposed else 0.0 for b in latches]
            st = self._cfn(self._cptr)
            for b, v in zip(latches, self._imposed[:], strict=True):  # C writes up to a failing obstacle
                b.imposed, b.latched_only = v != 0.0, v == 2.0
        else:
            st = self._cfn(self._cptr)
        if st:
            raise self._error(st)
        out = self._out
        self._status = status = STATUSES[int(out[_I_LINK])]
        self._counts[status] += 1
        if out[_I_HARD]:
            self._hard_failures += 1

    def _record(self, total: float | None, t0: float = 0.0) -> StepRecord:
        """The StepRecord of the last call, from a copy of the result buffer; ``total_time`` is ``total``
        or, when that is None, the time since ``t0`` (the record included)."""
        m = self.m
        buf = self._buf.copy()
        tb, tq, viol = buf.item(_I_TB), buf.item(_I_TQ), buf.item(_I_VIOL)
        sh, sa, sa0, sd, sact, slf, ssl = self._slices
        rec = {
            "u": buf[_I_U:_I_U + m], "u_ref": buf[_I_UREF:_I_UREF + m], "status": self._status,
            "iterations": 0, "h": buf[sh], "alpha": buf[sa], "alpha0": buf[sa0], "d_min": buf[sd],
            "active": buf[sact] != 0.0, "lf": buf[slf], "slack": buf[ssl],
            "lg": buf[self._lg].reshape(self.k, m), "max_violation": viol, "barrier_time": tb,
        }
        self.c_time = tb + tq
        t = time.perf_counter() - t0 if total is None else total
        rec["qp_time"], rec["total_time"] = t - tb, t
        return fast_record(StepRecord, rec)

    def _pack(self, u_ref: Any, ego: BodyState, drift: BodyRates, inp: BodyRates,
              obstacles: Sequence[ObstacleTerm], u_brake: Any) -> list[float]:
        """step2d_args.x as one list (layout in codegen/csrc/step2d.c); ValueError on a wrong size (the
        per-step path: NumPy's ``tolist`` and list concatenation only)."""
        ur: list[float] = u_ref.tolist() if type(u_ref) is np.ndarray else list(u_ref)
        if u_brake is None:
            ub: list[float] = self._zero
            has_brake = False
        else:
            ub = u_brake.tolist() if type(u_brake) is np.ndarray else list(u_brake)
            has_brake = True
        if has_brake is not self._has_brake:
            self._driver.args.has_brake = 1 if has_brake else 0
            self._has_brake = has_brake
        pa, va = ego.position.tolist(), ego.velocity.tolist()
        ip, io, iv = inp.position.tolist(), inp.orientation.tolist(), inp.velocity.tolist()
        m = self.m
        if (len(ur) != m or len(ub) != m or len(pa) != 2 or len(va) != 2 or len(ip) != 2 or len(io) != 1
                or len(iv) != 2 or len(obstacles) != self.k):
            raise ValueError("sizes")
        flat: list[float] = [*ur, *ub, *pa, ego.orientation, *va, *drift.position.tolist(),
                             *drift.orientation.tolist(), *drift.velocity.tolist(), *ip[0], *ip[1], *io[0],
                             *iv[0], *iv[1]]
        if len(flat) != self._n_head:
            raise ValueError("rates of A")
        bars, couple = self._barriers, self._couple
        j = 0
        for o in obstacles:
            s, rt, kw = o.state, o.rates, o.evaluate_kwargs
            pb, vb = s.position.tolist(), s.velocity.tolist()
            if o.barrier is not bars[j] or len(pb) != 2 or len(vb) != 2:
                raise ValueError("obstacle")
            flat += [*pb, s.orientation, *vb, kw.get("heading_rate_b", 0.0), kw.get("heading_rate_a", 0.0),
                     *rt.position.tolist(), *rt.orientation.tolist(), *rt.velocity.tolist(), couple[j]]
            j += 1
        if len(flat) != self._nx:
            raise ValueError("rates of an obstacle")
        return flat

    def _input_error(self, u_ref: Any, ego: Any, obstacles: Any) -> InvalidParameterError:
        """The typed error for inputs that do not fit the layout (slow path only)."""
        if not isinstance(ego, BodyState):
            return InvalidParameterError("ego must be a BodyState", ego=type(ego).__name__)
        try:
            n = len(obstacles)
        except TypeError:
            return InvalidParameterError("obstacles must be a sequence of ObstacleTerm")
        if n != self.k:
            return InvalidParameterError(f"the step was built for {self.k} obstacles, got {n}", obstacles=n)
        for j, o in enumerate(obstacles):
            if not isinstance(o, ObstacleTerm) or o.barrier is not self._barriers[j]:
                return InvalidParameterError("obstacle j must be an ObstacleTerm with the j-th barrier given "
                                             "at construction", obstacle=j)
        return InvalidParameterError(f"u_ref, u_brake (length m = {self.m}), the 2D states (p, θ, v) and "
                                     "the rates (NumPy 5-vectors, input matrix 5 x m) must be real numbers "
                                     "of these sizes", u_ref=u_ref)

    def _error(self, status: int) -> Exception:
        """The typed error of a nonzero status, with the obstacle and the rows it concerns."""
        failed = int(self._out[_IDX["failed"]])
        ctx: dict[str, Any] = {"obstacle": failed} if failed >= 0 else {}
        if status == _CONTRACT.status["STEP2D_INFEASIBLE"]:
            ctx.update(h=self._buf[self._slices[0]].tolist(), lf=self._buf[self._slices[5]].tolist(),
                       u_ref=self._x[:self.m])
        return driver_error("step2d", status, ctx)


def _unwrap(bars: list[Any]) -> tuple[list[DirectionalProjectionCbf2D], list[LatchedBarrier], Any]:
    """The DP-CBFs under ``bars``, the latches (empty for plain barriers) and the latch whose release rule
    the C step applies (None for eq. 36: plain barriers, or latches in ``"centroid"`` mode)."""
    latches = [b for b in bars if isinstance(b, LatchedBarrier)]
    if latches and len(latches) != len(bars):
        raise InvalidParameterError("the one-call step takes plain barriers or latches, not both",
                                    latched=len(latches), barriers=len(bars))
    inner = [b.barrier for b in latches] if latches else bars
    for j, b in enumerate(inner):
        if type(b) is not DirectionalProjectionCbf2D:
            raise InvalidParameterError("the one-call step supports DirectionalProjectionCbf2D barriers, "
                                        "plain or in a LatchedBarrier", obstacle=j, barrier=type(b).__name__)
    rules = {(b.mode, b.release_cosine, b.release_speed) for b in latches}
    if len(rules) > 1:
        raise InvalidParameterError("the latches must share one release rule (mode, release_cosine, "
                                    "release_speed)", rules=sorted(rules))
    first = latches[0] if latches else None
    return inner, latches, first if first is not None and first.mode == "latched" else None
