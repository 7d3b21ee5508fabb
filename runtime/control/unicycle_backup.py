"""Certification of unicycle backup plans in one C call (``<model>_backup2d_call``, csrc/backup2d.c).

The kernel of Simulation 1's certified backup (``sims.mobile.gatekeeper.Gatekeeper.filter``, a departure
from the paper, README): the three candidate phases (the CBF-QP input followed by the preferred policies,
then by the others, then a backup started now), each plan rolled out with the unicycle's exact-to-O(dt⁵)
Simpson step and checked against the obstacles' constant-speed, constant-turn-rate prediction by SAT gaps
with the inter-sample allowance. The NumPy code of ``sims.mobile.backup`` is the tested reference (same
operations in the same order; ``tests/test_unicycle_backup.py``). World frame W; m, s, rad.

NumPy and ctypes only. One object per control loop (its buffers are reused every call).
"""

from __future__ import annotations

import ctypes as C
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.barriers.barrier import Array
from runtime.barriers.native import NativeDriver
from runtime.errors import InvalidParameterError
from runtime.native.artifacts import library_arg
from runtime.native.contract import current

_CONTRACT = current()
_DOUBLE = C.sizeof(C.c_double)
BackupArgs: type[C.Structure] = _CONTRACT.struct("backup2d_args")
_OUT_SIZE = C.sizeof(_CONTRACT.struct("backup2d_result")) // _DOUBLE
_I_PHASE, _I_POLICY, _I_CAND, _I_TIME = (_CONTRACT.offset("backup2d_result", f) // _DOUBLE
                                         for f in ("phase", "policy", "candidates", "t_total"))
#: Obstacles one call takes at most (csrc/backup2d.c BACKUP_K_MAX).
K_MAX = 8


@dataclass(frozen=True)
class Certified:
    """A certified plan: ``phase`` 1 or 2 (after the CBF-QP input) or 3 (a backup started now), the index
    of its policy, its (n, 2) inputs (a copy; first row = the next step's), the plans tried and the seconds
    spent in C."""

    phase: int
    policy: int
    plan: Array
    candidates: int
    c_time: float


class UnicycleBackupCertifier:
    """The certification kernel of ``sims.mobile.gatekeeper`` for one robot (module docstring).

    Parameters
    ----------
    half : (2,) robot half length and half width [m]
    r_a : robot circumradius [m] (the caller's ``math.hypot(*half)``, so both paths use one value)
    dt : control step [s]; n : plan length [steps]; stride : samples between checked ones
    u_min, u_max : (2,) input box
    policies : (P, 3) backup policies (``sims.mobile.backup.family``)
    margin : clearance a plan must keep [m]; velocity_uncertainty : ε ≥ 0 of the prediction's spread
    library : the core library (default :func:`runtime.native.library.load_library`)

    Raises
    ------
    InvalidParameterError
        A size or value out of range (also raised by C for what reaches it).
    """

    def __init__(self, half: Array, r_a: float, dt: float, n: int, stride: int, u_min: Array, u_max: Array,
                 policies: Array, margin: float, velocity_uncertainty: float, library: Any = None) -> None:
        pol = np.ascontiguousarray(policies, dtype=float)
        if pol.ndim != 2 or pol.shape[1] != 3 or pol.shape[0] < 1:
            raise InvalidParameterError("policies must be a (P, 3) array", shape=pol.shape)
        if not (type(n) is int and n >= 1 and type(stride) is int and stride >= 1):
            raise InvalidParameterError("n and stride must be positive integers", n=n, stride=stride)
        self.n, self.stride, self.n_policies = n, stride, pol.shape[0]
        self.n_checked = n // stride + (n % stride != 0)
        lib = library_arg(library)
        self._driver = NativeDriver(lib, "backup2d", BackupArgs)
        self._cfn, self._cptr = self._driver.bound_call()
        self._policies = pol
        self._half = np.array(half, dtype=float).reshape(2)
        self._lo = np.array(u_min, dtype=float).reshape(2)
        self._hi = np.array(u_max, dtype=float).reshape(2)
        self._s, self._u = np.zeros(4), np.zeros(2)
        self._order = (C.c_int * self.n_policies)()
        self._last_order: tuple[int, ...] = ()
        self._obs, self._obs_half = np.zeros((K_MAX, 6)), np.zeros((K_MAX, 2))
        self._pred = np.zeros(K_MAX * self.n_checked * 3)  # (k, T, 3) scratch of csrc/backup2d.c
        self._plan = np.zeros((n, 2))
        self._out = np.zeros(_OUT_SIZE)
        a = self._driver.args
        a.s, a.u_qp, a.lo, a.hi, a.half_a = (x.ctypes.data for x in (self._s, self._u, self._lo, self._hi,
                                                                     self._half))
        a.policies, a.order = self._policies.ctypes.data, C.addressof(self._order)
        a.obstacles, a.obstacle_half = self._obs.ctypes.data, self._obs_half.ctypes.data
        a.pred, a.plan, a.out = self._pred.ctypes.data, self._plan.ctypes.data, self._out.ctypes.data
        a.dt, a.dt_check, a.r_a = float(dt), float(stride * dt), float(r_a)
        a.margin, a.velocity_uncertainty = float(margin), float(velocity_uncertainty)
        a.n, a.stride, a.n_policies = n, stride, self.n_policies

    def certify(self, s: Array, u_qp: Array, order: Sequence[int], n_quick: int, obstacles: Array,
                halves: Array) -> Certified | None:
        """The first certified plan of the three phases, or None.

        Parameters
        ----------
        s : (4,) state x, y, θ, v; u_qp : (2,) the CBF-QP input
        order : (P,) policy indices in the order tried; n_quick : how many of them phase 1 tries
        obstacles : (k, 6) x, y, heading, velocity (2) to predict with, heading rate; halves : (k, 2)

        Raises
        ------
        InvalidParameterError
            Wrong sizes, k outside 1 … 8, or an order entry out of range.
        NonFiniteInputError
            NaN or inf in s, u_qp or an obstacle.
        """
        obs = np.asarray(obstacles, dtype=float)
        hv = np.asarray(halves, dtype=float)
        if np.shape(s) != (4,) or np.shape(u_qp) != (2,):
            raise InvalidParameterError("s must be the state (x, y, θ, v) and u_qp a 2-vector",
                                        s=np.shape(s), u_qp=np.shape(u_qp))
        k = obs.shape[0] if obs.ndim == 2 else -1
        if not (1 <= k <= K_MAX and obs.shape == (k, 6) and hv.shape == (k, 2)):
            raise InvalidParameterError(f"obstacles must be (k, 6) and halves (k, 2) with 1 <= k <= {K_MAX}",
                                        obstacles=obs.shape, halves=hv.shape)
        if len(order) != self.n_policies:
            raise InvalidParameterError("order must list every policy once", n=len(order))
        self._s[:] = s
        self._u[:] = u_qp
        if type(order) is not tuple:
            order = tuple(int(i) for i in order)
        if order != self._last_order:  # the preferred policy rarely changes
            self._order[:] = order
            self._last_order = tuple(order)
        self._obs[:k] = obs
        self._obs_half[:k] = hv
        a = self._driver.args
        a.k, a.n_quick = k, int(n_quick)
        st = self._cfn(self._cptr)
        if st:
            raise self._driver.error(st, k=k, n_quick=int(n_quick))
        out = self._out.tolist()
        phase = int(out[_I_PHASE])
        if phase == 0:
            return None
        return Certified(phase, int(out[_I_POLICY]), self._plan.copy(), int(out[_I_CAND]), out[_I_TIME])
