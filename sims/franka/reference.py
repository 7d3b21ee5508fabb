"""Nominal task of Simulation 2: the block centre on a circular arc, turned into joint references q_d.

Task space. x_d(t) = c + r (cos θ(t), sin θ(t), 0) in W with c = p0 − r x̂_W, so the arc starts at the
block's initial centre p0 and lies in the horizontal plane z = p0_z; θ(t) = θ_f s(t/T) with the quintic
s(u) = 10u³ − 15u⁴ + 6u⁵ (zero velocity and acceleration at both ends), held at θ_f for t > T. The block's
orientation reference is its initial orientation R0.

Joint space (input to eq. 43). Closed-loop differential IK with the generated kinematics, on the control
grid t_k = k·dt:

    q̇_d = J⁺ (ẋ_d + K e) + (I − J⁺J) k_p (q0 − q_d),      e = (x_d − p(q_d), ½ Σ_i r_i × r_d,i),

J⁺ the Moore–Penrose inverse of the 6×7 Jacobian (non-singular along this path), r_i / r_d,i the columns of
R(q_d) / R0, K = clik_gain, k_p = posture_gain (the one redundant degree of freedom stays near q0). q_d is
integrated with explicit Euler; q̈_d is the central difference of q̇_d (one-sided at the ends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array
from runtime.robots.franka import FrankaModel
from sims.franka.scenario import Scenario


@dataclass(frozen=True)
class Arc:
    """The block-centre path (module docstring). centre: (3,) [m], radius [m], sweep θ_f [rad], T [s]."""

    centre: Array
    radius: float
    sweep: float
    move_time: float

    def angle(self, t: float) -> tuple[float, float, float]:
        """(θ [rad], θ̇ [rad/s], θ̈ [rad/s²]) at time t [s]."""
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= self.move_time:
            return self.sweep, 0.0, 0.0
        T = self.move_time
        u = t / T
        s = u ** 3 * (10 - 15 * u + 6 * u * u)
        ds = 30 * u * u * (1 - u) ** 2 / T
        dds = 60 * u * (1 - 3 * u + 2 * u * u) / T ** 2
        return self.sweep * s, self.sweep * ds, self.sweep * dds

    def at(self, t: float) -> tuple[Array, Array]:
        """(x_d [m], ẋ_d [m/s]) in W."""
        th, dth, _ = self.angle(t)
        c, s = math.cos(th), math.sin(th)
        return (self.centre + self.radius * np.array([c, s, 0.0]),
                self.radius * dth * np.array([-s, c, 0.0]))


@dataclass(frozen=True)
class JointReference:
    """q_d, q̇_d, q̈_d on the control grid (n + 1 samples), and the task references x_d, ẋ_d."""

    t: Array
    q: Array
    dq: Array
    ddq: Array
    x: Array
    dx: Array
    rot0: Array

    def at(self, k: int) -> tuple[Array, Array, Array]:
        return self.q[k], self.dq[k], self.ddq[k]


def make_arc(sc: Scenario, p0: Array) -> Arc:
    """The arc through the initial block centre p0 (module docstring)."""
    return Arc(np.asarray(p0, dtype=float) - np.array([sc.task.radius, 0.0, 0.0]), sc.task.radius, sc.sweep,
               sc.task.move_time)


def orientation_error(rot: Array, rot_d: Array) -> Array:
    """½ Σ_i r_i × r_d,i [rad], the world-frame rotation from R to R_d to first order."""
    return 0.5 * (np.cross(rot[:, 0], rot_d[:, 0]) + np.cross(rot[:, 1], rot_d[:, 1])
                  + np.cross(rot[:, 2], rot_d[:, 2]))


def joint_reference(sc: Scenario, model: FrankaModel) -> JointReference:
    """Differential IK of the arc on the control grid (module docstring)."""
    n, dt = sc.steps, sc.dt
    p0, rot0, _ = model.pose(sc.q0)
    arc = make_arc(sc, p0)
    t = np.arange(n + 1) * dt
    qs, dqs = np.empty((n + 1, 7)), np.empty((n + 1, 7))
    xs, dxs = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    q = sc.q0.copy()
    for k in range(n + 1):
        x_d, dx_d = arc.at(t[k])
        pos, rot, jac = model.pose(q)
        err = np.r_[x_d - pos, orientation_error(rot, rot0)]
        pinv = np.linalg.pinv(jac)
        dq = pinv @ (np.r_[dx_d, 0.0, 0.0, 0.0] + sc.task.clik_gain * err) \
            + (np.eye(7) - pinv @ jac) @ (sc.task.posture_gain * (sc.q0 - q))
        qs[k], dqs[k], xs[k], dxs[k] = q, dq, x_d, dx_d
        q = q + dt * dq
    ddqs = np.gradient(dqs, dt, axis=0)
    return JointReference(t, qs, dqs, ddqs, xs, dxs, rot0)


_CACHE: dict[tuple[object, ...], JointReference] = {}  # per process (one Dask worker runs many scenes)


def shared_joint_reference(sc: Scenario, model: FrankaModel) -> JointReference:
    """:func:`joint_reference`, computed once per process for each (q0, task, dt, duration): it does not
    depend on the obstacles or the CBF settings, so the runs of a sweep or a suite share it."""
    key = (tuple(float(x) for x in sc.robot.q0_deg), tuple(sorted(vars(sc.task).items())), sc.dt,
           sc.duration)
    if key not in _CACHE:
        _CACHE[key] = joint_reference(sc, model)
    return _CACHE[key]
