"""A certified backup for the CBF-QP of Simulation 1 (a departure from the paper; README, issue 14).

The DP-CBF-QP alone cannot promise safety under the input box: the constraint of eq. 41 can become
infeasible (the relaxed QP then lets h fall), its trigger can release too early, and its linear model
misses the barrier's kinks. The gatekeeper (after Agrawal & Panagou's *gatekeeper* and the backup-set
idea of Gurriet et al.) keeps one *committed plan*, an input sequence over ``horizon`` seconds that is
certified clear of every obstacle's predicted motion by :func:`sims.mobile.backup.clearance`. Per step:

1. the CBF-QP's input u_qp followed by each backup policy (:func:`sims.mobile.backup.family`) is a
   candidate; the first certified one is committed and u_qp is applied (status ``qp``);
2. else a backup policy started now is tried the same way (status ``backup``, its first input applied);
3. else the committed plan's next input is applied (status ``plan``); it was certified when committed;
4. with no plan left, the braking input (status ``uncertified``, counted: the guarantee is void there).

The prediction is the obstacles' current speed and turn rate (:func:`sims.mobile.backup.predict`); where it
holds and the plan was certified, the robot stays ``margin`` clear for the plan's horizon. Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from runtime.barriers.barrier import Array
from runtime.errors import InvalidParameterError
from sims.mobile.backup import ObstaclePrediction, clearance, family, policy_inputs, predict, rollout

STATUS_QP = "qp"
STATUS_BACKUP = "backup"
STATUS_PLAN = "plan"
STATUS_UNCERTIFIED = "uncertified"
GUARD_STATUSES = (STATUS_QP, STATUS_BACKUP, STATUS_PLAN, STATUS_UNCERTIFIED)


@dataclass(frozen=True)
class ObstacleNow:
    """What the gatekeeper reads of one obstacle at the current time (world frame W)."""

    position: Array  # (2,) centroid [m]
    heading: float  # [rad], long side along the velocity
    velocity: Array  # (2,) [m/s]
    heading_rate: float  # [rad/s]
    half: Array  # (2,) half length and half width [m]


@dataclass
class Gatekeeper:
    """Certified backup plans for the unicycle (module docstring).

    Parameters
    ----------
    half : (2,) robot half length and half width [m]
    dt : control step [s]; plans are sequences of inputs held for dt each
    u_min, u_max : (2,) input box (u1 [rad/s], u2 [m/s²])
    horizon : length of a plan [s]
    margin : clearance a plan must keep [m]
    stride : samples between the checked ones (the inter-sample allowance grows with it)
    velocity_window : perceived obstacle velocities are averaged over this many seconds before predicting
        (0: the latest; a tracker's estimate under white velocity noise)
    velocity_uncertainty : ε, the predicted obstacle position is trusted only within ε·|v_B|·t at time t
        ahead (dimensionless, ≥ 0; 0 trusts the prediction exactly)
    backend : "numpy" (this module and :mod:`sims.mobile.backup`, the reference) or "native" (the three
        candidate phases in one C call, :class:`runtime.control.unicycle_backup.UnicycleBackupCertifier`:
        the same operations in the same order, the same plans; ``tests/test_unicycle_backup.py``)
    """

    half: Array
    dt: float
    u_min: Array
    u_max: Array
    horizon: float = 10.0
    margin: float = 0.05
    stride: int = 2
    velocity_window: float = 0.0
    velocity_uncertainty: float = 0.0
    backend: str = "numpy"
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GUARD_STATUSES, 0))

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise InvalidParameterError("dt must be a positive finite step [s]", dt=self.dt)
        if not (self.horizon >= self.dt and math.isfinite(self.horizon)):
            raise InvalidParameterError("horizon must be finite and at least one step dt [s]",
                                        horizon=self.horizon, dt=self.dt)
        if not (self.margin >= 0 and math.isfinite(self.margin)):
            raise InvalidParameterError("margin must be a finite clearance >= 0 [m]", margin=self.margin)
        if not (self.velocity_window >= 0 and math.isfinite(self.velocity_window)):
            raise InvalidParameterError("velocity_window must be a finite time >= 0 [s]",
                                        velocity_window=self.velocity_window)
        if not (self.velocity_uncertainty >= 0 and math.isfinite(self.velocity_uncertainty)):
            raise InvalidParameterError("velocity_uncertainty must be finite and >= 0",
                                        velocity_uncertainty=self.velocity_uncertainty)
        if type(self.stride) is not int or self.stride < 1:
            raise InvalidParameterError("stride must be a positive integer", stride=self.stride)
        if not np.all(np.asarray(self.u_min) < 0) or not np.all(np.asarray(self.u_max) > 0):
            raise InvalidParameterError("the input box must contain u = 0 strictly (braking and holding)",
                                        u_min=list(self.u_min), u_max=list(self.u_max))
        self.n = int(round(self.horizon / self.dt))
        self.checked = np.unique(np.r_[np.arange(self.stride, self.n + 1, self.stride), self.n])
        self.policies = family(float(min(-self.u_min[0], self.u_max[0])))
        self.plan: Array | None = None  # (r, 2) inputs still to apply, first = next step
        self._window = max(1, int(round(self.velocity_window / self.dt)))
        self._history: list[list[Array]] = []  # per obstacle, the last perceived velocities
        self.preferred = 0  # policy of the last certified plan, tried first
        if self.backend not in ("numpy", "native"):
            raise InvalidParameterError("backend must be 'numpy' or 'native'", backend=self.backend)
        self._native: Any = None
        self._orders: dict[int, tuple[int, ...]] = {}
        if self.backend == "native":
            from runtime.control.unicycle_backup import UnicycleBackupCertifier

            self._native = UnicycleBackupCertifier(
                self.half, math.hypot(*self.half), self.dt, self.n, self.stride, self.u_min, self.u_max,
                self.policies, self.margin, self.velocity_uncertainty)

    def _certify(self, s: Array, first: Array | None, policies: Array,
                 pred: ObstaclePrediction) -> tuple[int, Array] | None:
        """First policy (in the given order) whose plan is certified, and that plan's (n, 2) inputs."""
        p = policies.shape[0]
        lead = 0 if first is None else 1
        v_start = np.full(p, s[3] + (0.0 if first is None else first[1] * self.dt))
        u1, u2 = policy_inputs(v_start, policies, self.n - lead, self.dt, self.u_min, self.u_max)
        if first is not None:
            u1 = np.concatenate((np.full((p, 1), first[0]), u1), axis=1)
            u2 = np.concatenate((np.full((p, 1), first[1]), u2), axis=1)
        poses = rollout(s, u1, u2, self.dt)
        speeds = np.abs(s[3]) + self.dt * np.cumsum(np.abs(u2), axis=1).max(axis=1)
        turn = np.abs(u1).max(axis=1)
        growth = self.velocity_uncertainty * pred.speed if self.velocity_uncertainty > 0 else None
        clear = clearance(poses, speeds, turn, self.half, pred, self.checked, self.stride * self.dt,
                          need=self.margin, growth=growth, times=self.checked * self.dt)
        ok = np.flatnonzero(clear >= self.margin)
        if ok.size == 0:
            return None
        i = int(ok[0])
        return i, np.stack((u1[i], u2[i]), axis=1)

    def _estimate(self, obstacles: list[ObstacleNow]) -> Array:
        """(k, 2) velocities to predict with: the mean of the last ``velocity_window`` seconds of each
        obstacle's perceived velocity (the latest alone for a window of one step)."""
        if len(self._history) != len(obstacles):
            self._history = [[] for _ in obstacles]
        out = np.empty((len(obstacles), 2))
        for j, o in enumerate(obstacles):
            h = self._history[j]
            h.append(np.asarray(o.velocity, dtype=float))
            del h[:-self._window]
            out[j] = h[0] if len(h) == 1 else np.mean(h, axis=0)
        return out

    def filter(self, s: Array, u_qp: Array, obstacles: list[ObstacleNow]) -> tuple[Array, str]:
        """The input to apply at state s = (x, y, θ, v) and its status (module docstring)."""
        if not obstacles:
            self.plan = None
            self.counts[STATUS_QP] += 1
            return np.asarray(u_qp, dtype=float).copy(), STATUS_QP
        order, n_quick = self._order()
        if self._native is not None:
            return self._filter_native(self._native, s, u_qp, obstacles, order, n_quick)
        idx = np.array(order)
        quick = idx[:n_quick]
        pred = predict(np.array([o.position for o in obstacles]), np.array([o.heading for o in obstacles]),
                       self._estimate(obstacles),
                       np.array([o.heading_rate for o in obstacles]), np.array([o.half for o in obstacles]),
                       self.checked * self.dt)
        for first, subset in ((u_qp, quick), (u_qp, idx[n_quick:]), (None, idx)):
            found = self._certify(s, first, self.policies[subset], pred)
            if found is not None:
                i, plan = found
                return self._commit(int(subset[i]), plan, first is not None)
        return self._no_certificate(s)

    def _order(self) -> tuple[tuple[int, ...], int]:
        """Policies in the order tried (the preferred one first, then the others in family order) and how
        many phase 1 tries (the preferred one, and braking too when the preferred one is not braking)."""
        pref = self.preferred
        order = self._orders.get(pref)
        if order is None:
            order = self._orders[pref] = (pref, *(i for i in range(len(self.policies)) if i != pref))
        return order, 2 if pref != 0 else 1

    def _commit(self, policy: int, plan: Array, after_qp: bool) -> tuple[Array, str]:
        """Commit a certified plan (n, 2): its first input is applied now, the rest kept (step 1 or 2)."""
        self.preferred = policy
        self.plan = plan[1:]
        status = STATUS_QP if after_qp else STATUS_BACKUP
        self.counts[status] += 1
        return plan[0].copy(), status

    def _filter_native(self, native: Any, s: Array, u_qp: Array, obstacles: list[ObstacleNow],
                       order: tuple[int, ...], n_quick: int) -> tuple[Array, str]:
        """:meth:`filter`'s three phases in one C call (``backend="native"``; the same policy order)."""
        est = self._estimate(obstacles)
        obs = np.array([(o.position[0], o.position[1], o.heading, e[0], e[1], o.heading_rate)
                        for o, e in zip(obstacles, est, strict=True)], dtype=float)
        halves = np.array([o.half for o in obstacles], dtype=float)
        found = native.certify(s, u_qp, order, n_quick, obs, halves)
        if found is None:
            return self._no_certificate(s)
        return self._commit(found.policy, found.plan, found.phase < 3)

    def _no_certificate(self, s: Array) -> tuple[Array, str]:
        """Steps 3–4 of the module docstring: the committed plan's next input, else the braking input."""
        if self.plan is not None and len(self.plan) > 0:
            u, self.plan = self.plan[0].copy(), self.plan[1:]
            self.counts[STATUS_PLAN] += 1
            return u, STATUS_PLAN
        self.counts[STATUS_UNCERTIFIED] += 1
        return np.array((0.0, float(np.clip(-s[3] / self.dt, self.u_min[1], self.u_max[1])))), \
            STATUS_UNCERTIFIED
