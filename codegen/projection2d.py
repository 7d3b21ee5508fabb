"""Symbolic 2D directional projection scaling factor α (paper section VI-A, eq. 42) and its gradient.

In 2D the projection "plane" of section V is the line through the world origin with unit normal along
v_rel = v_B − v_A (eq. 33); equivalently, every vertex w is mapped to the scalar s = ⟨n, w⟩ with

    n = perp(v_rel / |v_rel|),  perp(x, y) = (−y, x),

so each polygon becomes a segment [min s, max s] of centre c and length L, and (eq. 42)

    α = 2 d / (L_A + L_B),  d = |c_B − c_A|.

α is the common factor by which both segments, scaled about their centres, just touch: α > 1 means the
projected segments are disjoint, hence (a separating axis) the polygons are disjoint.

Conventions (world frame W, SI units): body-frame vertices [m] (a (2, n_max) matrix, any winding; the
runtime pads a polygon of N < n_max vertices by repeating its last vertex and passes a 0/1 vertex mask that
removes the copies from the min and max); position p of the body-frame origin in W [m]; heading θ [rad],
world vertex w = p + R(θ) v; velocity v of the reference point in W [m/s]. Gradients are with respect to
(p (2), θ (1), v (2)) of each body.

Documented choices
------------------
* Smoothing of d: |·| has a kink at c_B = c_A (head-on approach), so the emitted function uses

      d_ε = sqrt(Δc² + ε²) − ε = Δc² / (sqrt(Δc² + ε²) + ε),  Δc = c_B − c_A,

  with ε > 0 [m] a run-time input (the second form avoids cancellation for |Δc| ≪ ε). It is C^∞, never
  larger than |Δc| and within ε of it: α_ε ≤ α ≤ α_ε + 2ε/(L_A + L_B). So α_ε > 1 still proves the polygons
  disjoint (the safety meaning is kept, conservatively). A signed distance was rejected: its sign flips with
  the side B passes on, which would make h < 0 for a safe configuration. Near Δc = 0 the gradient of d_ε
  fades to 0 instead of jumping between ±1; this happens only deep inside the unsafe set (α ≈ 0 < α0),
  and the slope on the boundary α = α0 is within a factor 1 − O((ε / (α0 (L_A + L_B)))²) of the exact one.
* Min/max vertex choice: the extreme vertices are piecewise constant in the direction of v_rel; they switch
  when v_rel is parallel to an edge (e.g. a unicycle driving along its long side towards a static
  obstacle). α is continuous there but its gradient jumps. CasADi differentiates fmax/fmin at an exact tie
  as the average of both branches; with padded vertices masked out of the balanced reduction tree, two tied
  real vertices meet at exactly one node, so the emitted gradient at a two-way tie is the average of the
  two one-sided gradients (a Clarke subgradient, of minimum norm in the symmetric case).
* |v_rel| = 0 makes n undefined (0/0). The emitted function does not guard it: below its speed floor the
  runtime (:mod:`runtime.barriers.cbf2d`) passes a unit-length v_rel of the same direction (α depends only
  on the
  direction of v_rel) and discards the gradient.
"""

from __future__ import annotations

import casadi as cs

from codegen.config import CodegenConfig

#: Order of the per-body gradient entries (output ``grad_a`` / ``grad_b``).
STATE_LAYOUT: tuple[str, ...] = ("px", "py", "heading", "vx", "vy")
# Stand-in projection of masked vertices [m]: far outside any real projection, finite so no inf·0 in AD.
_FAR = 1.0e30


def _reduce(op, xs: list[cs.SX]) -> cs.SX:
    """Balanced tree of a binary op (fmax/fmin): depth log2(n) instead of n in the generated C."""
    while len(xs) > 1:
        nxt = [op(xs[i], xs[i + 1]) for i in range(0, len(xs) - 1, 2)]
        if len(xs) % 2:
            nxt.append(xs[-1])
        xs = nxt
    return xs[0]


def project_polygon(
    verts: cs.SX, mask: cs.SX, pos: cs.SX, heading: cs.SX, n: cs.SX
) -> tuple[cs.SX, cs.SX]:
    """Centre and length of the projection of a rigid polygon onto the unit direction n.

    Parameters
    ----------
    verts : SX (2, k)
        Body-frame vertices [m].
    mask : SX (k, 1)
        1 for real vertices, 0 for padding (excluded from the min and max).
    pos : SX (2, 1)
        Body origin in W [m].
    heading : SX scalar
        θ [rad]; world vertex w = pos + R(θ) v.
    n : SX (2, 1)
        Unit projection direction in W.

    Returns
    -------
    centre, length : SX scalars [m]
        (max + min)/2 and max − min of ⟨n, w_i⟩ over the vertices.
    """
    c, s = cs.cos(heading), cs.sin(heading)
    # ⟨n, R v⟩ = ⟨Rᵀ n, v⟩: rotate n into the body frame once instead of rotating every vertex.
    nb0 = c * n[0] + s * n[1]
    nb1 = -s * n[0] + c * n[1]
    proj = [nb0 * verts[0, i] + nb1 * verts[1, i] for i in range(verts.shape[1])]
    # Masked copies are pushed out of the reduction so they never tie with a real extreme vertex (which would
    # skew the tie weights below); the runtime still pads by repetition, so an all-ones mask is also correct.
    real = [mask[i] > 0.5 for i in range(len(proj))]
    hi = _reduce(cs.fmax, [cs.if_else(r, p, -_FAR) for r, p in zip(real, proj, strict=True)])
    lo = _reduce(cs.fmin, [cs.if_else(r, p, _FAR) for r, p in zip(real, proj, strict=True)])
    base = n[0] * pos[0] + n[1] * pos[1]
    return base + (hi + lo) / 2, hi - lo


def smoothed_abs(x: cs.SX, eps: cs.SX) -> cs.SX:
    """sqrt(x² + ε²) − ε, written without cancellation; 0 ≤ |x| − result ≤ ε."""
    return x * x / (cs.sqrt(x * x + eps * eps) + eps)


def segment_alpha(cfg: CodegenConfig) -> cs.Function:
    """``<model>_seg2d``: α (eq. 42), its gradients and the projected segments.

    Inputs: ``verts_a`` (2, n_max) [m], ``mask_a`` (n_max) (1 real vertex, 0 padding), ``pos_a`` (2) [m],
    ``heading_a`` [rad], ``vel_a`` (2) [m/s], the same five for B, ``eps`` [m] (> 0, smoothing of d).
    Outputs: ``alpha``; ``grad_a``, ``grad_b`` (5) = ∂α/∂(p [1/m], θ [1/rad], v [s/m]) in
    :data:`STATE_LAYOUT` order; ``seg`` (4) = (c_A, L_A, c_B, L_B) [m]; ``normal`` (2) = n.
    """
    k = cfg.n_max
    va, vb = cs.SX.sym("verts_a", 2, k), cs.SX.sym("verts_b", 2, k)
    ma, mb = cs.SX.sym("mask_a", k), cs.SX.sym("mask_b", k)
    pa, pb = cs.SX.sym("pos_a", 2), cs.SX.sym("pos_b", 2)
    tha, thb = cs.SX.sym("heading_a"), cs.SX.sym("heading_b")
    wa, wb = cs.SX.sym("vel_a", 2), cs.SX.sym("vel_b", 2)
    eps = cs.SX.sym("eps")

    vrel = wb - wa  # eq. 33
    speed = cs.sqrt(vrel[0] ** 2 + vrel[1] ** 2)
    n = cs.vertcat(-vrel[1], vrel[0]) / speed
    ca_, la = project_polygon(va, ma, pa, tha, n)
    cb_, lb = project_polygon(vb, mb, pb, thb, n)
    alpha = 2 * smoothed_abs(cb_ - ca_, eps) / (la + lb)  # eq. 42

    xa = cs.vertcat(pa, tha, wa)
    xb = cs.vertcat(pb, thb, wb)
    grad_a = cs.jacobian(alpha, xa).T
    grad_b = cs.jacobian(alpha, xb).T
    return cs.Function(
        cfg.name("seg2d"),
        [va, ma, pa, tha, wa, vb, mb, pb, thb, wb, eps],
        [alpha, grad_a, grad_b, cs.vertcat(ca_, la, cb_, lb), n],
        ["verts_a", "mask_a", "pos_a", "heading_a", "vel_a"]
        + ["verts_b", "mask_b", "pos_b", "heading_b", "vel_b", "eps"],
        ["alpha", "grad_a", "grad_b", "seg", "normal"],
    )


def functions(cfg: CodegenConfig) -> list[cs.Function]:
    """All 2D directional projection functions emitted to C."""
    return [segment_alpha(cfg)]
