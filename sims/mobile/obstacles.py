"""Obstacle motions of section VI-A, in closed form (exact at every sample time).

Each obstacle is a rigid rectangle whose long side stays along its velocity (the paper's convention for all
three rectangles). Frames and units: world frame W, positions [m], headings [rad], velocities [m/s],
heading rates [rad/s], accelerations [m/s²].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array, BodyRates
from runtime.control import BodyState


@dataclass(frozen=True)
class ObstacleSample:
    """Pose, velocity, heading rate and acceleration of an obstacle at one instant."""

    position: Array
    heading: float
    velocity: Array
    heading_rate: float
    acceleration: Array

    def body_state(self) -> BodyState:
        return BodyState(position=self.position, orientation=self.heading, velocity=self.velocity)

    def rates(self) -> BodyRates:
        """Actual state rates of the obstacle (drift of body B in eq. 40)."""
        return BodyRates(position=self.velocity, orientation=np.array((self.heading_rate,)),
                         velocity=self.acceleration)


@dataclass(frozen=True)
class CircularArcMotion:
    """Motion on a circular arc: v(t) = R(ω t) v0, so the speed |v0| is constant and the path has radius
    |v0|/|ω|. ω = 0 gives constant-velocity motion.

    p(t) = p0 + ∫₀ᵗ R(ω s) v0 ds = p0 + (1/ω) [[sin ωt, cos ωt − 1], [1 − cos ωt, sin ωt]] v0,
    θ(t) = atan2(v0) + ω t, a(t) = ω perp(v(t)), perp(x, y) = (−y, x).

    Parameters
    ----------
    p0 : (2,) initial centroid [m]
    v0 : (2,) initial velocity [m/s] (non-zero: it fixes the heading)
    omega : angular velocity of the velocity vector and of the body [rad/s]
    """

    p0: tuple[float, float]
    v0: tuple[float, float]
    omega: float = 0.0

    def __post_init__(self) -> None:
        if math.hypot(*self.v0) == 0.0:
            raise ValueError("obstacle initial velocity must be non-zero (it defines the heading)")

    def at(self, t: float) -> ObstacleSample:
        """State at time t [s]."""
        w = self.omega
        vx, vy = self.v0
        c, s = math.cos(w * t), math.sin(w * t)
        if abs(w * t) < 1e-9:  # series of sin(ωt)/ω and (1 − cos ωt)/ω, avoids 0/0
            si, co = t, 0.5 * w * t * t
        else:
            si, co = s / w, (1.0 - c) / w
        pos = np.array((self.p0[0] + si * vx - co * vy, self.p0[1] + co * vx + si * vy))
        vel = np.array((c * vx - s * vy, s * vx + c * vy))
        return ObstacleSample(position=pos, heading=math.atan2(vy, vx) + w * t, velocity=vel,
                              heading_rate=w, acceleration=w * np.array((-vel[1], vel[0])))
