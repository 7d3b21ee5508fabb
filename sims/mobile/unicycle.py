"""Unicycle model of section VI-A and its coupling to the DP-CBF (eqs. 1, 5, 6, 40).

State s = (x, y, θ, v) in the world frame W: position of the robot centroid [m], heading θ [rad] (the long
side of the 3 m × 2 m rectangle points along θ), signed forward speed v [m/s]. Input u = (u1, u2) = (turning
speed θ̇ [rad/s], forward acceleration v̇ [m/s²]), the order of the paper:

    ẋ = v cos θ,   ẏ = v sin θ,   θ̇ = u1,   v̇ = u2.

Coupling to the barrier
-----------------------
The barrier's body state is (r_A, θ_A, x2) with r_A = (x, y), θ_A = θ and x2 = v_A = v (cos θ, sin θ) the
planar velocity of the centroid (eq. 5: ẋ1 = x2). Differentiating x2 along the model,

    ẋ2 = v̇ (cos θ, sin θ) + v θ̇ (−sin θ, cos θ) = [[cos θ, −v sin θ], [sin θ, v cos θ]] [u2, u1]ᵀ,

which carries no drift (f_2 = 0). The polygon also rotates with θ, so the input enters dh/dt twice:

    dh/dt = ∂α/∂r_A · v_A + ∂α/∂θ_A · u1 + ∂α/∂v_A · ẋ2 + (terms of the obstacle B) − α̇0      (eq. 40)
          = L_f h + L_g h u,

    L_f h = ∂α/∂r_A · v_A + (B terms) − α̇0,
    L_g h = [∂α/∂θ_A + ∂α/∂v_A · v (−sin θ, cos θ),   ∂α/∂v_A · (cos θ, sin θ)].

In :class:`runtime.barriers.barrier.BodyRates` form (columns u1, u2): position drift v_A with zero input
matrix,
orientation drift 0 with input row [1, 0], velocity drift 0 with input matrix [[−v sin θ, cos θ],
[v cos θ, sin θ]]. At v = 0 the turning input acts only through the heading term.

Integrator: classical RK4 with the input held constant over the step (zero-order hold), dt = 10 ms.
"""

from __future__ import annotations

import math

import numpy as np

from runtime.barriers.barrier import Array, BodyRates
from runtime.control import BodyState

_ZERO2x2 = np.zeros((2, 2))
_HEADING_INPUT = np.array([[1.0, 0.0]])


def dynamics(s: Array, u: Array) -> Array:
    """ṡ for s = (x, y, θ, v) and u = (u1, u2) (section VI-A)."""
    th, v = s[2], s[3]
    return np.array((v * math.cos(th), v * math.sin(th), u[0], u[1]))


def rk4_step(s: Array, u: Array, dt: float) -> Array:
    """One RK4 step of :func:`dynamics` with u held over [t, t + dt] [s]."""
    k1 = dynamics(s, u)
    k2 = dynamics(s + 0.5 * dt * k1, u)
    k3 = dynamics(s + 0.5 * dt * k2, u)
    k4 = dynamics(s + dt * k3, u)
    return s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def velocity(s: Array) -> Array:
    """Planar centroid velocity x2 = v (cos θ, sin θ) in W [m/s]."""
    return np.array((s[3] * math.cos(s[2]), s[3] * math.sin(s[2])))


def body_state(s: Array) -> BodyState:
    """The barrier's view of the robot: centroid [m], heading [rad], planar velocity [m/s]."""
    return BodyState(position=s[:2].copy(), orientation=float(s[2]), velocity=velocity(s))


def barrier_rates(s: Array) -> tuple[BodyRates, BodyRates]:
    """(drift, input) rates of the robot's barrier state (module docstring), input columns (u1, u2)."""
    c, sn, v = math.cos(s[2]), math.sin(s[2]), s[3]
    drift = BodyRates(position=np.array((v * c, v * sn)), orientation=np.zeros(1), velocity=np.zeros(2))
    inp = BodyRates(position=_ZERO2x2, orientation=_HEADING_INPUT,
                    velocity=np.array(((-v * sn, c), (v * c, sn))))
    return drift, inp
