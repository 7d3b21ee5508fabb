"""Symbolic scaling function of an ellipse or ball (paper section III): F(z) = (z − c)ᵀ P (z − c).

Parameters are packed as θ = (c_x, c_y, P_11, P_12, P_22) with P symmetric positive definite [1/m²];
a ball of radius r has P = I/r². F is quadratic, so {F ≤ α} is the ellipse scaled by √α about c.
"""

from __future__ import annotations

import casadi as cs

N_PARAMS = 5


def ellipse_scaling(z: cs.SX, theta: cs.SX) -> cs.SX:
    """F(z) = (z − c)ᵀ P (z − c) for θ = (c_x, c_y, P_11, P_12, P_22)."""
    dx = z[0] - theta[0]
    dy = z[1] - theta[1]
    return theta[2] * dx * dx + 2 * theta[3] * dx * dy + theta[4] * dy * dy


def ellipse_scaling_derivatives(z: cs.SX, theta: cs.SX) -> tuple[cs.SX, cs.SX, cs.SX]:
    """F, ∇F = 2P(z − c) and ∇²F = 2P."""
    dx = z[0] - theta[0]
    dy = z[1] - theta[1]
    f = ellipse_scaling(z, theta)
    g = cs.vertcat(2 * (theta[2] * dx + theta[3] * dy), 2 * (theta[3] * dx + theta[4] * dy))
    h = 2 * cs.vertcat(cs.horzcat(theta[2], theta[3]), cs.horzcat(theta[3], theta[4]))
    return f, g, h
