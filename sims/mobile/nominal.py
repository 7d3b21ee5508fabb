"""Nominal line-tracking controller and braking law for the unicycle (section VI-A).

The task is to track the straight line through ``origin`` with direction angle ``line_heading`` (45° in the
paper) at speed ``v_des``. The nominal controller is a look-ahead guidance law:

    e      = ⟨n, p − origin⟩,  n = (−sin ψ, cos ψ)          cross-track error [m] (positive left of the line)
    θ_des  = ψ − atan(e / L)                                 aim at the line point L metres ahead [rad]
    u1_ref = k_θ · wrap(θ_des − θ)                           turning speed [rad/s]
    u2_ref = k_v · (v_des − v)                               forward acceleration [m/s²]

Linearised about the line (φ = θ − ψ small, u1 unsaturated): ė = v φ and φ̇ = −k_θ (e/L + φ), so
ë + k_θ ė + (k_θ v / L) e = 0, with ω_n = sqrt(k_θ v / L) and damping ratio ζ = sqrt(k_θ L / (4 v)). The
defaults (k_θ = 2 /s, L = 2 m, v = 1 m/s) are critically damped. The law knows nothing about obstacles:
driven alone, it collides with both obstacles of the shipped scenario.

The braking law (last link of the CBF-QP fallback chain) holds the heading and decelerates:
u = (0, −k_b v), clipped by the controller to the input bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array


def wrap_angle(a: float) -> float:
    """Angle in [−π, π) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class LineTracker:
    """Look-ahead line tracker (module docstring).

    Parameters
    ----------
    origin : (2,) point of the line in W [m]
    line_heading : ψ, direction angle of the line [rad]
    v_des : desired forward speed [m/s]
    lookahead : L [m]
    k_heading : k_θ [1/s]
    k_speed : k_v [1/s]
    k_brake : k_b of the braking law [1/s]
    """

    origin: tuple[float, float]
    line_heading: float
    v_des: float = 1.0
    lookahead: float = 2.0
    k_heading: float = 2.0
    k_speed: float = 1.0
    k_brake: float = 2.0

    def cross_track_error(self, position: Array) -> float:
        """Signed distance e of ``position`` from the line [m], positive on its left."""
        dx, dy = position[0] - self.origin[0], position[1] - self.origin[1]
        return -math.sin(self.line_heading) * dx + math.cos(self.line_heading) * dy

    def __call__(self, s: Array) -> Array:
        """u_ref = (u1, u2) for unicycle state s = (x, y, θ, v)."""
        e = self.cross_track_error(s)
        theta_des = self.line_heading - math.atan(e / self.lookahead)
        return np.array((self.k_heading * wrap_angle(theta_des - s[2]), self.k_speed * (self.v_des - s[3])))

    def brake(self, s: Array) -> Array:
        """Braking input (0, −k_b v) for state s."""
        return np.array((0.0, -self.k_brake * s[3]))
