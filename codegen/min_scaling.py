"""KKT residual, Jacobian and sensitivity of the minimum scaling problem (paper eqs. 8–13).

For two strictly convex scaling functions F_A(z; θ_A), F_B(z; θ_B), problem (8) min α s.t. F_A ≤ α,
F_B ≤ α has both constraints active (Lemma 2), so with λ = λ_A, λ_B = 1 − λ (eq. 10a) the KKT system is

    r_1 = λ ∇F_A + (1 − λ) ∇F_B = 0          (10b)
    r_2 = F_A − F_B = 0                       (10c, 10d with α = F_A = F_B)

in the unknowns (z, λ). Its Jacobian is N = [[M, c], [cᵀ, 0]] of eq. 12 with M (13a) and c (13b). These
functions are emitted to C and iterated by the hand-written driver ``csrc/min_scaling.c`` (early exit,
line search, fallbacks); nothing is unrolled symbolically.

Shape kinds: ``poly`` (θ = vertices (2, n_max), aux = edge mask (n_max)), ``wpoly`` (the same polygon with
the edge-length-weighted padding of ``codegen/polygon.py``; its weights depend on θ, and its sensitivities
include that dependence) and ``ell`` (θ = 5 ellipse parameters, aux unused). Pairs ``pp``, ``pe``
(A polygon, B ellipse), ``ee`` and ``ww`` (two weighted polygons, the 3D barrier's ``padding="weighted"``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as cs

from codegen.config import CodegenConfig
from codegen.ellipse import N_PARAMS as ELL_PARAMS
from codegen.ellipse import ellipse_scaling, ellipse_scaling_derivatives
from codegen.polygon import (
    edge_log_weights,
    lse_terms,
    polygon_scaling,
    prepare_polygon,
    prepared_scaling_derivatives,
    weighted_polygon_scaling,
)


@dataclass(frozen=True)
class ShapeKind:
    """Symbolic inputs and scaling function of one shape kind.

    ``prepare`` maps (θ, aux) to the per-solve constants P used by the per-iteration functions (for a
    polygon: its normalised half-planes, centroid and mask), so Newton iterations never recompute what
    depends on the vertices only; ``scaling`` is F(z; θ) itself, used for the sensitivities.
    """

    tag: str
    n_theta: int
    n_aux: int
    n_prep: int
    scaling: Callable[[cs.SX, cs.SX, cs.SX, cs.SX], cs.SX]  # (z, theta, aux, kappa) -> F
    prepare: Callable[[cs.SX, cs.SX], cs.SX]  # (theta, aux) -> P
    prepared: Callable[[cs.SX, cs.SX, cs.SX], tuple[cs.SX, cs.SX, cs.SX]]  # (z, P, kappa) -> F, ∇F, ∇²F


def shape_kinds(cfg: CodegenConfig) -> dict[str, ShapeKind]:
    n = cfg.n_max

    def poly(z: cs.SX, th: cs.SX, aux: cs.SX, kappa: cs.SX) -> cs.SX:
        return polygon_scaling(z, cs.reshape(th, 2, n), aux, kappa)

    def poly_prep(th: cs.SX, aux: cs.SX) -> cs.SX:
        a, c = prepare_polygon(cs.reshape(th, 2, n), aux)
        return cs.vertcat(a[:, 0], a[:, 1], c, aux)

    def poly_prepared(z: cs.SX, p: cs.SX, kappa: cs.SX) -> tuple[cs.SX, cs.SX, cs.SX]:
        a = cs.horzcat(p[:n], p[n:2 * n])
        return prepared_scaling_derivatives(z, a, p[2 * n:2 * n + 2], p[2 * n + 2:], kappa)

    def wpoly(z: cs.SX, th: cs.SX, aux: cs.SX, kappa: cs.SX) -> cs.SX:
        return weighted_polygon_scaling(z, cs.reshape(th, 2, n), aux, kappa)

    def wpoly_prep(th: cs.SX, aux: cs.SX) -> cs.SX:
        v = cs.reshape(th, 2, n)
        a, c = prepare_polygon(v, aux)
        return cs.vertcat(a[:, 0], a[:, 1], c, aux, edge_log_weights(v, aux))

    def wpoly_prepared(z: cs.SX, p: cs.SX, kappa: cs.SX) -> tuple[cs.SX, cs.SX, cs.SX]:
        a = cs.horzcat(p[:n], p[n:2 * n])
        return prepared_scaling_derivatives(z, a, p[2 * n:2 * n + 2], p[2 * n + 2:3 * n + 2], kappa,
                                            p[3 * n + 2:])

    def ell(z: cs.SX, th: cs.SX, aux: cs.SX, kappa: cs.SX) -> cs.SX:
        return ellipse_scaling(z, th)

    return {
        "p": ShapeKind("p", 2 * n, n, 3 * n + 2, poly, poly_prep, poly_prepared),
        "w": ShapeKind("w", 2 * n, n, 4 * n + 2, wpoly, wpoly_prep, wpoly_prepared),
        "e": ShapeKind("e", ELL_PARAMS, 1, ELL_PARAMS, ell, lambda th, aux: th,
                       lambda z, p, kappa: ellipse_scaling_derivatives(z, p)),
    }


PAIRS = ("pp", "pe", "ee", "ww")


def _inv_kkt(m: cs.SX, c: cs.SX) -> cs.SX:
    """Inverse of N = [[M, c], [cᵀ, 0]] (eq. 12) by its adjugate.

    Not by block elimination through M⁻¹: M is singular wherever both LSE functions mix only two terms with
    parallel directions (their Hessians are then rank one), while N stays regular (det N = −cᵀ adj(M) c).
    """
    a, b, d = m[0, 0], 0.5 * (m[0, 1] + m[1, 0]), m[1, 1]
    c1, c2 = c[0], c[1]
    det = -a * c2 * c2 + 2 * b * c1 * c2 - d * c1 * c1
    adj = cs.vertcat(
        cs.horzcat(-c2 * c2, c1 * c2, b * c2 - c1 * d),
        cs.horzcat(c1 * c2, -c1 * c1, b * c1 - a * c2),
        cs.horzcat(b * c2 - c1 * d, b * c1 - a * c2, a * d - b * b),
    )
    return adj / det


def pair_functions(cfg: CodegenConfig, pair: str) -> list[cs.Function]:
    """Merit, KKT and sensitivity functions for one shape pair (A kind, B kind)."""
    kinds = shape_kinds(cfg)
    ka, kb = kinds[pair[0]], kinds[pair[1]]
    z = cs.SX.sym("z", 2)
    lam = cs.SX.sym("lam")
    tha = cs.SX.sym("theta_a", ka.n_theta)
    auxa = cs.SX.sym("aux_a", ka.n_aux)
    thb = cs.SX.sym("theta_b", kb.n_theta)
    auxb = cs.SX.sym("aux_b", kb.n_aux)
    kappa = cs.SX.sym("kappa")
    fa = ka.scaling(z, tha, auxa, kappa)
    fb = kb.scaling(z, thb, auxb, kappa)
    shape_in = [tha, auxa, thb, auxb, kappa]
    shape_names = ["theta_a", "aux_a", "theta_b", "aux_b", "kappa"]

    ga = cs.gradient(fa, z)
    gb = cs.gradient(fb, z)

    # Per-iteration functions take the prepared constants P_A, P_B (one `prep` call per solve).
    pa = cs.SX.sym("prep_a", ka.n_prep)
    pb = cs.SX.sym("prep_b", kb.n_prep)
    fpa, gpa, hpa = ka.prepared(z, pa, kappa)
    fpb, gpb, hpb = kb.prepared(z, pb, kappa)
    m_p = lam * hpa + (1 - lam) * hpb  # (13a)
    c_p = gpa - gpb  # (13b)
    r = cs.vertcat(lam * gpa + (1 - lam) * gpb, fpa - fpb)
    jac = cs.vertcat(cs.horzcat(m_p, c_p), cs.horzcat(c_p.T, 0))
    prep_in, prep_names = [pa, pb, kappa], ["prep_a", "prep_b", "kappa"]
    merit = cs.Function(
        cfg.name(f"{pair}_merit"), [z, *prep_in], [fpa, fpb], ["z", *prep_names], ["f_a", "f_b"]
    )
    kkt = cs.Function(
        cfg.name(f"{pair}_kkt"),
        [z, lam, *prep_in],
        [r, jac, fpa, fpb, gpa, gpb],
        ["z", "lam", *prep_names],
        ["r", "jac", "f_a", "f_b", "g_a", "g_b"],
    )
    ha = cs.hessian(fa, z)[0]
    hb = cs.hessian(fb, z)[0]
    m = lam * ha + (1 - lam) * hb  # (13a)
    c = ga - gb  # (13b)

    # Sensitivity (eqs. 11–13): N [dz; dλ] = [Ω1; Ω2], N regular since c ≠ 0 (Lemma 2).
    theta = cs.vertcat(tha, thb)
    dfa = cs.jacobian(fa, theta)  # ∂F_A/∂θ, 1 × nθ
    dfb = cs.jacobian(fb, theta)
    omega1 = -(lam * cs.jacobian(ga, theta) + (1 - lam) * cs.jacobian(gb, theta))  # (13c)
    omega2 = -dfa + dfb  # (13d)
    sol = _inv_kkt(m, c) @ cs.vertcat(omega1, omega2)
    dz = sol[:2, :]
    dlam = sol[2, :]
    dalpha = ga.T @ dz + dfa  # (11)
    na = ka.n_theta
    sens = cs.Function(
        cfg.name(f"{pair}_sens"),
        [z, lam, *shape_in],
        [dalpha[:, :na].T, dalpha[:, na:].T, dz[:, :na], dz[:, na:], dlam[:, :na].T, dlam[:, na:].T],
        ["z", "lam", *shape_names],
        ["dalpha_dtheta_a", "dalpha_dtheta_b", "dz_dtheta_a", "dz_dtheta_b",
         "dlam_dtheta_a", "dlam_dtheta_b"],
    )
    # Envelope form: at the optimum dα*/dθ = ∂L/∂θ = λ ∂F_A/∂θ + (1 − λ) ∂F_B/∂θ (cheaper, no solve),
    # as a vector–Jacobian product through the shape's preparation: (∂P/∂θ)ᵀ (λ ∂F/∂P).
    env_a = _envelope_term(ka, z, tha, auxa, kappa, lam)
    env_b = _envelope_term(kb, z, thb, auxb, kappa, 1 - lam)
    envelope = cs.Function(
        cfg.name(f"{pair}_envelope"),
        [z, lam, *shape_in],
        [env_a, env_b],
        ["z", "lam", *shape_names],
        ["dalpha_dtheta_a", "dalpha_dtheta_b"],
    )
    return [merit, kkt, sens, envelope]


def _envelope_term(kind: ShapeKind, z: cs.SX, th: cs.SX, aux: cs.SX, kappa: cs.SX, weight: cs.SX) -> cs.SX:
    """weight · ∂F/∂θ for one shape, as (∂P/∂θ)ᵀ (weight · ∂F/∂P) by reverse mode through ``prepare``."""
    prep = kind.prepare(th, aux)
    if kind.tag not in ("p", "w"):
        return weight * cs.gradient(kind.scaling(z, th, aux, kappa), th)
    # Polygon: ∂F/∂a_i = p_i (z − c), ∂F/∂c = −∇F, with softmax weights p_i (eq. 24); mask is constant;
    # weighted padding: ∂F/∂(ln w_i) = p_i/κ (the weights' own dependence on θ goes through prepare).
    n = kind.n_aux
    a = cs.horzcat(prep[:n], prep[n:2 * n])
    c = prep[2 * n:2 * n + 2]
    _, g, _ = kind.prepared(z, prep, kappa)
    log_w = prep[3 * n + 2:] if kind.tag == "w" else None
    pw = cs.vertcat(*lse_terms(z, a, c, aux, kappa, log_w)[1])
    parts = [pw * (z[0] - c[0]), pw * (z[1] - c[1]), -g, cs.DM.zeros(n)]
    if log_w is not None:
        parts.append(pw / kappa)
    return cs.jtimes(prep, th, weight * cs.vertcat(*parts), True)


def prep_function(cfg: CodegenConfig, tag: str = "p") -> cs.Function:
    """``<model>_poly_prep(theta, mask) -> P``: a polygon's per-solve constants (half-planes, centroid);
    ``<model>_wpoly_prep`` (tag "w") adds the weighted padding's ln w_i."""
    kind = shape_kinds(cfg)[tag]
    th = cs.SX.sym("theta", kind.n_theta)
    aux = cs.SX.sym("mask", kind.n_aux)
    name = cfg.name("poly_prep" if tag == "p" else "wpoly_prep")
    return cs.Function(name, [th, aux], [kind.prepare(th, aux)], ["theta", "mask"], ["prep"])


def functions(cfg: CodegenConfig) -> list[cs.Function]:
    """All minimum-scaling functions emitted to C."""
    out: list[cs.Function] = [prep_function(cfg), prep_function(cfg, "w")]
    for pair in PAIRS:
        out += pair_functions(cfg, pair)
    return out
