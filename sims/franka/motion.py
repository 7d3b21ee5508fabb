"""Closed-form obstacle motion of Simulation 2 (scenario keys ``velocity`` and ``omega`` of an obstacle).

The obstacle translates (it stays axis-aligned in W; no rotation) with its velocity turning about the W z
axis at the constant rate ω: v(t) = R_z(ω t) v0, so the horizontal speed is constant, the horizontal path
is a circle of radius |v0_xy|/|ω| and the vertical velocity v0_z is constant. With ω = 0 this is the
constant-velocity motion p0 + t v0. In the horizontal plane (x, y),

    p(t) = p0 + (1/ω) [[sin ωt, cos ωt − 1], [1 − cos ωt, sin ωt]] v0,   a(t) = ω e_z × v(t),

and p_z(t) = p0_z + t v0_z. The same function gives the pose to the controller (with v and a for the
barrier's drift, eq. 40), to the referees and to the figures, so all of them see one motion.

Units: m, s, rad; frame W (the robot base).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array


@dataclass(frozen=True)
class ObstacleState:
    """Centre [m], velocity [m/s] and acceleration [m/s²] of an obstacle in W at one instant."""

    position: Array
    velocity: Array
    acceleration: Array


def obstacle_state(position: Array, velocity: Array, omega: float, t: float) -> ObstacleState:
    """State at time t [s] of the motion in the module docstring, from the centre ``position`` (3,) [m]
    and ``velocity`` (3,) [m/s] at t = 0 and the turn rate ``omega`` [rad/s] (positive: counter-clockwise
    seen from above)."""
    p0, v0 = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
    wt = omega * t
    c, s = math.cos(wt), math.sin(wt)
    if abs(wt) < 1e-9:  # series of sin(ωt)/ω and (1 − cos ωt)/ω: no 0/0 at ω = 0
        si, co = t, 0.5 * omega * t * t
    else:
        si, co = s / omega, (1.0 - c) / omega
    vx, vy, vz = v0
    pos = p0 + np.array([si * vx - co * vy, co * vx + si * vy, t * vz])
    vel = np.array([c * vx - s * vy, s * vx + c * vy, vz])
    acc = omega * np.array([-vel[1], vel[0], 0.0])
    return ObstacleState(pos, vel, acc)
