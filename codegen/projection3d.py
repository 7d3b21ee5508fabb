"""Symbolic 3D directional projection and its Jacobians (paper eqs. 33–35, 46), emitted to C.

A body's vertices q_k (body frame, relative to its centroid) are placed in the world by the pose (r, R),
p_k = r + R q_k, and projected along the unit relative velocity u = v_rel/|v_rel| (eq. 33):
p'_k = ᵂR_P(u)ᵀ p_k, of which the plane coordinates (p'_x, p'_y) are kept (text after eq. 35).

The frame ᵂR_P(u) is eq. 34 for u_z ≥ −1/2 and the flipped form D·R₃₄(D u), D = diag(1, −1, −1), below
(the printed eq. 35 is not a rotation with third column u; see ``runtime/geometry/rotation.py`` for the
derivation).
The branch is a CasADi ``if_else``; each branch's denominator is clamped to the branch's own range
(1 + max(c, −1/2), 1 − min(c, −1/2)) so the unused branch never divides by zero — SX ``if_else`` evaluates
both sides.

Jacobians are with respect to the state of the body in the convention of ``runtime/barriers/barrier.py``:
position r [m], a world-frame rotation perturbation ω (R ← exp([ω]×) R, eq. 46: ∂p_k/∂ω = −[R q_k]×)
and the relative velocity v_rel [m/s] (∂/∂v_A = −∂/∂v_rel, ∂/∂v_B = +∂/∂v_rel).

Emitted functions (k_max vertex slots; unused slots may hold anything, their rows are ignored):

- ``<model>_proj_frame(v_rel) -> rot_wp (3, 3)``
- ``<model>_proj3d(q (3, k_max), r (3), rot (3, 3), v_rel (3)) -> p2 (2, k_max), jac (2·k_max, 9)``
  with row 2k + i of ``jac`` = ∂p'_{k,i}/∂(r, ω, v_rel). The (3, k_max) and (2, k_max) column-major
  layouts are the row-major (k, 3) and (k, 2) NumPy layouts.
"""

from __future__ import annotations

import casadi as cs

from codegen.config import CodegenConfig

#: Branch threshold on u_z (same as runtime.geometry.rotation.BRANCH_SWITCH).
BRANCH_SWITCH = -0.5


def skew(w: cs.SX) -> cs.SX:
    """[w]× such that [w]× x = w × x."""
    return cs.vertcat(
        cs.horzcat(0, -w[2], w[1]),
        cs.horzcat(w[2], 0, -w[0]),
        cs.horzcat(-w[1], w[0], 0),
    )


def rotation_from_unit(u: cs.SX) -> cs.SX:
    """ᵂR_P(u) for a unit u = (a, b, c): eq. 34 for c ≥ −1/2, D·R₃₄(D u) below. Third column = u."""
    a, b, c = u[0], u[1], u[2]
    sa = 1 + cs.fmax(c, BRANCH_SWITCH)  # = 1 + c on the eq. 34 branch, ≥ 1/2 everywhere
    sb = 1 - cs.fmin(c, BRANCH_SWITCH)  # = 1 − c on the flipped branch, ≥ 3/2 everywhere
    r34 = cs.vertcat(
        cs.horzcat(1 - a * a / sa, -a * b / sa, a),
        cs.horzcat(-a * b / sa, 1 - b * b / sa, b),
        cs.horzcat(-a, -b, c),
    )
    flip = cs.vertcat(
        cs.horzcat(1 - a * a / sb, a * b / sb, a),
        cs.horzcat(-a * b / sb, -(1 - b * b / sb), b),
        cs.horzcat(a, -b, c),
    )
    return cs.if_else(c >= BRANCH_SWITCH, r34, flip)


def unit(v: cs.SX) -> cs.SX:
    """v/|v|; the runtime guarantees |v| above its speed floor before calling."""
    return v / cs.sqrt(cs.dot(v, v))


def projected_vertices(q: cs.SX, r: cs.SX, rot: cs.SX, v_rel: cs.SX, omega: cs.SX) -> cs.SX:
    """Plane coordinates (2, K) of p_k = r + (I + [ω]×) R q_k along v_rel.

    ``omega`` enters to first order only: exact for the derivative at ω = 0, which is all that is used.
    """
    k = q.shape[1]
    p_w = cs.repmat(r, 1, k) + (cs.SX.eye(3) + skew(omega)) @ rot @ q
    basis = rotation_from_unit(unit(v_rel))[:, :2]
    return basis.T @ p_w


def functions(cfg: CodegenConfig) -> list[cs.Function]:
    """The projection frame and the per-vertex projection Jacobians for ``cfg.k_max`` vertex slots."""
    kmax = cfg.k_max
    v_rel = cs.SX.sym("v_rel", 3)
    q = cs.SX.sym("q", 3, kmax)
    r = cs.SX.sym("r", 3)
    rot = cs.SX.sym("rot", 3, 3)
    omega = cs.SX.sym("omega", 3)

    frame = cs.Function(
        cfg.name("proj_frame"), [v_rel], [rotation_from_unit(unit(v_rel))], ["v_rel"], ["rot_wp"]
    )
    p2 = projected_vertices(q, r, rot, v_rel, omega)
    jac = cs.jacobian(cs.vec(p2), cs.vertcat(r, omega, v_rel))
    zero = cs.SX.zeros(3)
    p2_0, jac_0 = cs.substitute([p2, jac], [omega], [zero])
    proj = cs.Function(
        cfg.name("proj3d"),
        [q, r, rot, v_rel],
        [p2_0, jac_0],
        ["q", "r", "rot", "v_rel"],
        ["p2", "jac"],
    )
    return [frame, proj]
