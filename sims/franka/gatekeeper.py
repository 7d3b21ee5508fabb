"""A certified brake-and-hold backup for the CBF-QP of Simulation 2 (a departure from the paper; README).

The suite's avoidability witness (:mod:`sims.franka.suite.avoid`) is "hold the arm still": a scene counts
as avoidable when the resting arm is clear of every obstacle's whole motion. This filter keeps that option
open at every step, after the idea of Simulation 1's gatekeeper (:mod:`sims.mobile.gatekeeper`):

1. the CBF-QP torque τ_qp for one step, then the backup (brake to rest and hold), is certified clear →
   τ_qp is applied (status ``qp``);
2. else braking now is certified → the braking torque (status ``backup``);
3. else the braking torque anyway: status ``plan`` if a certified plan was committed earlier (braking
   continues it), ``uncertified`` if none ever was (counted: the guarantee is void there).

Backup law: computed-torque braking τ_b = n(q, q̇) − M(q) k q̇, so q̈ = −k q̇ and, from (q_0, q̇_0),
q(s) = q_0 + q̇_0 (1 − e^{−k s})/k in closed form (k = ``gain`` [1/s]); a plan whose braking torque exceeds
the effort limits at its start is not certified.

Certificate, for ``horizon`` seconds ahead: every guarded body's oriented box (the controller's geometry,
:mod:`sims.franka.bodies`) keeps ``margin`` from every obstacle's predicted box, at samples ``sample_dt``
apart while braking (until e^{−k s} < 1 %) and ``hold_dt`` apart while holding, with the inter-sample
allowance L·Δ/2, L a bound on how fast a body–obstacle distance can shrink: the body's speed bound plus the
obstacle's speed. A point p of body b moves at |ṗ| ≤ Σ_i |q̇_i| |p − o_i| over the joints i that carry it
(o_i on joint i's axis), and |p − o_i| ≤ D_bi + r_b, D_bi the sum of the rigid offsets along the chain from
joint i to the box centre and r_b the box's bounding radius: a configuration-free bound, with
|q̇_i(s)| = |q̇_0,i| e^{−k s} taken at each interval's start. The residual motion after the braking samples
(≤ Σ_i (D_bi + r_b) |q̇_0,i| e^{−k s_b}/k) is added to the hold phase's margin. Distances: the bounding
spheres first, coal's exact box–box distance where they do not suffice.

Prediction: each obstacle keeps its current speed and turn rate about W z (:mod:`sims.franka.motion`'s
motion from its current position, velocity and ω = (v × a)_z / |v_xy|²), exact for the suite's static,
moving and arc motions; the controller never reads the scripted future. The backup reads the true current
state (the velocity noise of issue 11 perturbs the barriers only). Units: m, s, rad, N m; frame W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from runtime.barriers.barrier import Array
from runtime.errors import InvalidParameterError
from runtime.geometry.distance3d import PairDistance
from runtime.geometry.polytope import ConvexPolytope
from runtime.robots.franka import FrankaTerms
from runtime.robots.urdf import EE_FRAME
from sims.franka.bodies import ArmBodies
from sims.franka.motion import ObstacleState

STATUS_QP = "qp"
STATUS_BACKUP = "backup"
STATUS_PLAN = "plan"
STATUS_UNCERTIFIED = "uncertified"
GUARD_STATUSES = (STATUS_QP, STATUS_BACKUP, STATUS_PLAN, STATUS_UNCERTIFIED)
_EYE = np.eye(3)


def turn_rate(state: ObstacleState) -> float:
    """ω about W z [rad/s] of a motion with velocity v and acceleration a = ω e_z × v (0 if |v_xy| ≈ 0)."""
    v, a = state.velocity, state.acceleration
    vv = float(v[0] * v[0] + v[1] * v[1])
    return float(v[0] * a[1] - v[1] * a[0]) / vv if vv > 1e-12 else 0.0


@dataclass
class ArmGatekeeper:
    """Certified brake-and-hold plans for the arm (module docstring).

    Parameters
    ----------
    arm : the guarded bodies (their boxes and Pinocchio model)
    obstacle_sizes : (k, 3) sides of each obstacle box [m], axis-aligned in W
    effort_limit : (7,) joint torque limits [N m]
    dt : control step [s]
    horizon : how long a plan must stay clear [s]
    margin : clearance a plan must keep [m]
    gain : braking gain k [1/s]
    sample_dt, hold_dt : sample spacing while braking and while holding [s]
    """

    arm: ArmBodies
    obstacle_sizes: Array
    effort_limit: Array
    dt: float
    horizon: float = 4.0
    margin: float = 0.01
    gain: float = 10.0
    sample_dt: float = 0.02
    hold_dt: float = 0.05
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GUARD_STATUSES, 0))

    def __post_init__(self) -> None:
        for name in ("dt", "horizon", "gain", "sample_dt", "hold_dt"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise InvalidParameterError(f"{name} must be positive and finite", **{name: v})
        if not (self.margin >= 0 and math.isfinite(self.margin)):
            raise InvalidParameterError("margin must be a finite clearance >= 0 [m]", margin=self.margin)
        self._model = self.arm.model
        self._data = self._model.createData()
        self._ee = self._model.getFrameId(EE_FRAME)
        sizes = np.asarray(self.obstacle_sizes, dtype=float).reshape(-1, 3)
        self._obs_radius = 0.5 * np.linalg.norm(sizes, axis=1)
        shapes = [ConvexPolytope.box(*s) for s in sizes]
        self._pairs = [[PairDistance(b.shape, o) for o in shapes] for b in self.arm.bodies]
        self._radius = np.array([b.radius for b in self.arm.bodies])
        self._lever = self._levers()
        s_b = math.log(100.0) / self.gain  # braking samples until e^{-k s} < 1 %
        self._s_brake = np.arange(0.0, s_b + 0.5 * self.sample_dt, self.sample_dt)
        self._s_hold = np.arange(self._s_brake[-1], self.horizon + 0.5 * self.hold_dt, self.hold_dt)
        self.committed = False

    def _levers(self) -> Array:
        """(n, 7) D_bi + r_b [m] for the joints i that carry body b, 0 for the others (module docstring)."""
        model = self._model
        hops = [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(model.njoints)]
        ee = model.frames[self._ee]
        out = np.zeros((len(self.arm.bodies), model.nv))
        for b_i, b in enumerate(self.arm.bodies):
            if b.ee_pos is not None:
                parent, centre = ee.parentJoint, float(np.linalg.norm(ee.placement.act(b.ee_pos)))
            else:
                f = model.frames[b.frame]
                parent, centre = f.parentJoint, float(np.linalg.norm(f.placement.translation))
            for i in range(1, parent + 1):  # a serial chain: joints 1 … parent carry the body
                out[b_i, i - 1] = sum(hops[i + 1:parent + 1]) + centre + b.radius
        return out

    # --- kinematics of a pose -----------------------------------------------------------------------------
    def _poses(self, q: Array) -> tuple[Array, Array]:
        """(n, 3) box centres and (n, 3, 3) box axes of every guarded body at q, in W."""
        pos, rot = self.arm.box_poses(q, self._data)
        return pos, cast(Array, rot)  # axes=True: never None

    def _centres(self, qs: Array) -> Array:
        """(S, n, 3) box centres of every guarded body at each of the S poses ``qs`` (S, 7)."""
        return np.stack([self.arm.box_poses(q, self._data, axes=False)[0] for q in qs])

    # --- the certificate --------------------------------------------------------------------------------
    def _predict(self, obstacles: list[ObstacleState], times: Array) -> Array:
        """(T, k, 3) obstacle centres at ``times`` [s] after their states were read (module docstring)."""
        out = np.empty((times.size, len(obstacles), 3))
        for j, o in enumerate(obstacles):
            p0, v0 = o.position, o.velocity
            w = turn_rate(o)
            wt = w * times
            if abs(w) * float(times.max(initial=0.0)) < 1e-9:
                si, co = times, 0.5 * w * times * times
            else:
                si, co = np.sin(wt) / w, (1.0 - np.cos(wt)) / w
            out[:, j, 0] = p0[0] + si * v0[0] - co * v0[1]
            out[:, j, 1] = p0[1] + co * v0[0] + si * v0[1]
            out[:, j, 2] = p0[2] + times * v0[2]
        return out

    def _clear(self, qs: Array, centres: Array, obs: Array, need: Array) -> bool:
        """Every body at every sample ``need`` (S, n, k) clear of every obstacle (spheres, then coal)."""
        gap = (np.linalg.norm(centres[:, :, None, :] - obs[:, None, :, :], axis=-1)
               - self._radius[None, :, None] - self._obs_radius[None, None, :])
        close = np.argwhere(gap < need)
        if close.size == 0:
            return True
        rot: dict[int, tuple[Array, Array]] = {}
        memo: dict[tuple[int, int, bytes, bytes], float] = {}  # a held pose and a static obstacle repeat
        for si, i, j in close:  # in sample order
            c = obs[si, j]
            key = (int(i), int(j), qs[si].tobytes(), c.tobytes())
            d = memo.get(key)
            if d is None:
                if si not in rot:
                    rot[si] = self._poses(qs[si])
                pos, axes = rot[si]
                d = memo[key] = self._pairs[i][j].signed_distance(pos[i], axes[i], c, _EYE)
            if d < need[si, i, j]:
                return False
        return True

    def certify(self, q0: Array, dq0: Array, ahead: float, obstacles: list[ObstacleState]) -> bool:
        """Whether braking from (q0, q̇0), ``ahead`` seconds after the obstacles' states were read, then
        holding, keeps every body ``margin`` clear for ``horizon`` seconds (module docstring)."""
        if len(obstacles) != self._obs_radius.size:
            raise InvalidParameterError("one ObstacleState per obstacle of obstacle_sizes",
                                        obstacles=len(obstacles), expected=self._obs_radius.size)
        k = self.gain
        speed0 = self._lever @ np.abs(dq0)  # (n,) each body's speed bound at s = 0
        v_obs = np.array([float(np.linalg.norm(o.velocity)) for o in obstacles])
        s_b = self._s_brake
        decay = np.exp(-k * s_b)
        qs = q0[None, :] + ((1.0 - decay) / k)[:, None] * dq0[None, :]  # q(s) in closed form
        prev = np.concatenate(([1.0], decay[:-1]))[:, None] * speed0[None, :]  # over the interval before s_i
        need = self.margin + 0.5 * self.sample_dt * (prev[:, :, None] + v_obs[None, None, :])
        if not self._clear(qs, self._centres(qs), self._predict(obstacles, ahead + s_b), need):
            return False
        residual = speed0 * float(decay[-1]) / k  # (n,) the motion left after the last braking sample
        q_stop = (q0 + dq0 / k)[None, :]
        s_h = self._s_hold
        n_h = s_h.size
        need_h = np.broadcast_to(self.margin + residual[:, None] + 0.5 * self.hold_dt * v_obs[None, :],
                                 (n_h, len(self.arm.bodies), len(obstacles)))
        held = np.broadcast_to(self._centres(q_stop), (n_h, len(self.arm.bodies), 3))
        obs_h = self._predict(obstacles, ahead + s_h)
        return self._clear(np.broadcast_to(q_stop, (n_h, 7)), held, obs_h, need_h)

    # --- one step -------------------------------------------------------------------------------------------
    def brake_torque(self, terms: FrankaTerms, dq: Array) -> Array:
        """τ_b = n(q, q̇) − M(q) k q̇ [N m] (module docstring)."""
        out: Array = terms.nle - terms.mass @ (self.gain * dq)
        return out

    def filter(self, q: Array, dq: Array, terms: FrankaTerms, tau_qp: Array,
               obstacles: list[ObstacleState]) -> tuple[Array, str]:
        """The torque to apply at (q, q̇) with the model terms at that state, and its status."""
        lim = self.effort_limit
        tau_c = np.clip(tau_qp, -lim, lim)  # what the plant applies
        ddq = np.linalg.solve(terms.mass, tau_c - terms.nle)
        dq1 = dq + self.dt * ddq
        q1 = q + self.dt * dq + 0.5 * self.dt * self.dt * ddq
        if self._brake_ok(terms, dq1) and self.certify(q1, dq1, self.dt, obstacles):
            self.committed = True
            self.counts[STATUS_QP] += 1
            return tau_qp, STATUS_QP
        tau_b = self.brake_torque(terms, dq)
        if self._brake_ok(terms, dq) and self.certify(q, dq, 0.0, obstacles):
            self.committed = True
            status = STATUS_BACKUP
        else:
            status = STATUS_PLAN if self.committed else STATUS_UNCERTIFIED
        self.counts[status] += 1
        return tau_b, status

    def _brake_ok(self, terms: FrankaTerms, dq: Array) -> bool:
        """The braking torque at the plan's start is within the effort limits (M and n taken at the
        current state: one step away at most)."""
        return bool(np.all(np.abs(self.brake_torque(terms, dq)) <= self.effort_limit))
