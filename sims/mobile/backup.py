"""Backup manoeuvres of the unicycle and their certification against predicted obstacle motion.

A *backup policy* (c, T_turn, v*) holds the turn rate u1 = c for T_turn seconds (0 afterwards) and drives
the speed to v* with the largest admissible acceleration, reaching it exactly on the last step (a discrete
bang-bang law, so the predicted and the simulated speed agree to rounding). Applied after an optional first
input (the CBF-QP's), it gives an input sequence over the horizon; :func:`rollout` integrates it and
:func:`clearance` checks it against the obstacles' predicted poses.

Prediction: each obstacle keeps its current speed and heading rate (constant turn-rate motion, the
standard CTRV model of a tracker; exact for the constant-velocity and arc motions of Simulation 1), its
long side along its velocity. The controller reads the obstacle's current pose, velocity and heading
rate only, never its scripted future.

Certificate: at every checked sample the largest separating-axis gap of the two rectangles (a lower bound
of their distance) must be at least ``margin + L·Δ/2``, Δ the time between checked samples and L a bound
on how fast the distance can shrink (the relative speed of the centroids plus each body's turn rate times
its half diagonal); the distance then stays above ``margin`` between the samples too. Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array

Policies = Array  # (P, 3): turn rate c [rad/s], turn time T_turn [s], speed target v* [m/s]


def family(u1_max: float) -> Policies:
    """The backup policies tried, in order of preference: stop first, then reverse, go on, swerve.

    Turn rates are ±u1_max/2 for 1 s or 2 s; speed targets 0, ±1 and 2 m/s.
    """
    rows = [(0.0, 0.0, v) for v in (0.0, -1.0, 1.0, 2.0, -2.0)]
    for tt in (1.0, 2.0):
        for c in (0.5 * u1_max, -0.5 * u1_max):
            rows += [(c, tt, v) for v in (0.0, -1.0, 1.0)]
    return np.array(rows)


def policy_inputs(v_start: Array, policies: Policies, n: int, dt: float, u_min: Array,
                  u_max: Array) -> tuple[Array, Array]:
    """(P, n) turn rates and accelerations of each policy from speeds ``v_start`` (P,) [m/s]."""
    k = np.arange(n)[None, :]
    c = np.clip(policies[:, 0:1], u_min[0], u_max[0])
    u1 = np.where(k * dt < policies[:, 1:2] - 1e-12, c, 0.0)
    dv = policies[:, 2:3] - v_start[:, None]
    a = np.where(dv >= 0.0, u_max[1], -u_min[1])  # magnitude of the admissible acceleration
    full = np.floor(np.abs(dv) / (a * dt) + 1e-12)
    rem = (dv - np.sign(dv) * a * dt * full) / dt
    u2 = np.where(k < full, np.sign(dv) * a, np.where(k == full, rem, 0.0))
    return u1, u2


def rollout(s0: Array, u1: Array, u2: Array, dt: float) -> Array:
    """(P, n + 1, 3) poses (x, y, θ) from state s0 = (x, y, θ, v) under (P, n) inputs.

    Per step: v and θ are linear in time (zero-order hold), the position increment is Simpson's rule of
    v (cos θ, sin θ), which is what RK4 computes for this model to O(dt⁵).
    """
    p, n = u1.shape
    v = s0[3] + dt * np.concatenate((np.zeros((p, 1)), np.cumsum(u2, axis=1)), axis=1)
    th = s0[2] + dt * np.concatenate((np.zeros((p, 1)), np.cumsum(u1, axis=1)), axis=1)
    v0, v1, vm = v[:, :-1], v[:, 1:], 0.5 * (v[:, :-1] + v[:, 1:])
    t0, t1, tm = th[:, :-1], th[:, 1:], 0.5 * (th[:, :-1] + th[:, 1:])
    dx = dt / 6.0 * (v0 * np.cos(t0) + 4.0 * vm * np.cos(tm) + v1 * np.cos(t1))
    dy = dt / 6.0 * (v0 * np.sin(t0) + 4.0 * vm * np.sin(tm) + v1 * np.sin(t1))
    x = s0[0] + np.concatenate((np.zeros((p, 1)), np.cumsum(dx, axis=1)), axis=1)
    y = s0[1] + np.concatenate((np.zeros((p, 1)), np.cumsum(dy, axis=1)), axis=1)
    return np.stack((x, y, th), axis=-1)


@dataclass(frozen=True)
class ObstaclePrediction:
    """Poses of k obstacles at the checked times, from their current state (module docstring).

    Attributes
    ----------
    pose : (k, T, 3) centroid (x, y) [m] and heading [rad] at each checked time
    half : (k, 2) half length and half width [m]
    speed, turn : (k,) speed [m/s] and heading rate [rad/s]
    """

    pose: Array
    half: Array
    speed: Array
    turn: Array


def predict(position: Array, heading: Array, velocity: Array, heading_rate: Array, half: Array,
            times: Array) -> ObstaclePrediction:
    """Constant speed and turn rate from the current state: position (k, 2), heading (k,), velocity
    (k, 2), heading_rate (k,), half sides (k, 2), times (T,) ahead [s]."""
    w = heading_rate[:, None]
    t = times[None, :]
    wt = w * t
    small = np.abs(wt) < 1e-9
    safe_w = np.where(np.abs(w) < 1e-300, 1.0, w)
    si = np.where(small, t, np.sin(wt) / safe_w)  # ∫ cos(ωs) ds
    co = np.where(small, 0.5 * w * t * t, (1.0 - np.cos(wt)) / safe_w)  # ∫ sin(ωs) ds
    vx, vy = velocity[:, 0:1], velocity[:, 1:2]
    x = position[:, 0:1] + si * vx - co * vy
    y = position[:, 1:2] + co * vx + si * vy
    return ObstaclePrediction(pose=np.stack((x, y, heading[:, None] + wt), axis=-1), half=half,
                              speed=np.hypot(velocity[:, 0], velocity[:, 1]), turn=np.abs(heading_rate))


def sat_gap(pa: Array, ha: Array, pb: Array, hb: Array) -> Array:
    """Largest separating-axis gap [m] of rectangles A (poses pa (..., 3), half sides ha (2,)) and B (pb
    broadcastable, half sides hb (..., 2)); > 0 means disjoint, and it never exceeds their distance."""
    d = pb[..., :2] - pa[..., :2]
    dth = pb[..., 2] - pa[..., 2]
    c, s = np.abs(np.cos(dth)), np.abs(np.sin(dth))
    ea = np.stack((np.cos(pa[..., 2]), np.sin(pa[..., 2])), axis=-1)
    eb = np.stack((np.cos(pb[..., 2]), np.sin(pb[..., 2])), axis=-1)

    def proj(e: Array) -> Array:
        return np.abs(d[..., 0] * e[..., 0] + d[..., 1] * e[..., 1])

    def perp(e: Array) -> Array:
        return np.stack((-e[..., 1], e[..., 0]), axis=-1)

    hbx, hby = hb[..., 0], hb[..., 1]
    g1 = proj(ea) - ha[0] - (hbx * c + hby * s)
    g2 = proj(perp(ea)) - ha[1] - (hbx * s + hby * c)
    g3 = proj(eb) - hbx - (ha[0] * c + ha[1] * s)
    g4 = proj(perp(eb)) - hby - (ha[0] * s + ha[1] * c)
    return np.maximum(np.maximum(g1, g2), np.maximum(g3, g4))


def clearance(poses: Array, speeds: Array, turn: Array, half: Array, obstacles: ObstaclePrediction,
              checked: Array, dt_check: float, need: float = math.inf, growth: Array | None = None,
              times: Array | None = None) -> Array:
    """(P,) certified clearance [m] of each candidate: min over checked samples and obstacles of the SAT
    gap minus the inter-sample allowance L·Δ/2 (module docstring). ``poses`` (P, n + 1, 3), ``speeds``
    (P,) largest |v| of each candidate [m/s], ``turn`` (P,) largest |u1| [rad/s], ``checked`` indices
    into the n + 1 samples matching ``obstacles.pose``'s T samples.

    The centroid distance minus both circumradii is also a lower bound of the distance; the SAT gap is
    computed only at samples where that bound is below ``need`` (the value the caller compares with),
    so a returned value ≥ ``need`` is exact in what it certifies, and a smaller one may be a lower bound.

    ``growth`` (k,) [m/s] with ``times`` (T,) [s]: obstacle j's predicted position is trusted only to within
    growth_j·t at time t ahead (velocity uncertainty); that much more clearance is required there.
    """
    pa = poses[:, checked, :][:, None, :, :]  # (P, 1, T, 3)
    pb = obstacles.pose[None, :, :, :]  # (1, k, T, 3)
    r_a = math.hypot(*half)
    r_b = np.hypot(obstacles.half[:, 0], obstacles.half[:, 1])
    lip = speeds[:, None] + obstacles.speed[None, :] + turn[:, None] * r_a + obstacles.turn[None, :] * r_b
    allowance = 0.5 * dt_check * lip  # (P, k)
    d = pb[..., :2] - pa[..., :2]
    gap = np.hypot(d[..., 0], d[..., 1]) - r_a - r_b[None, :, None]  # (P, k, T)
    spread = 0.0 if growth is None or times is None else (growth[:, None] * times[None, :])[None, :, :]
    close = gap - spread - allowance[:, :, None] < need
    if close.any():
        idx = np.nonzero(close)
        pa_c = pa[idx[0], 0, idx[2]]
        pb_c = pb[0, idx[1], idx[2]]
        gap[idx] = np.maximum(gap[idx], sat_gap(pa_c, half, pb_c, obstacles.half[idx[1]]))
    return np.min((gap - spread).min(axis=2) - allowance, axis=1)
