"""Symbolic scaling function of a convex polygon (paper section IV, eqs. 14, 16, 19–23).

A polygon is passed as ``n_max`` vertices (a (2, n_max) matrix, CCW) plus an edge mask: the runtime pads a
polygon of N < n_max vertices by repeating its last vertex, so edges N−1 … n_max−2 are degenerate (mask 0)
and edge n_max−1 closes the polygon. Degenerate edges add nothing to the area and centroid sums (their cross
products vanish), and are removed from the LogSumExp by the mask, so one compiled function serves any
3 ≤ N ≤ n_max.
"""

from __future__ import annotations

import math

import casadi as cs

# Masked edges get this normalised value before exp; any value far below the max (which is ≥ 0) works.
_MASKED_VALUE = -1.0e3


def _next(k: int, n: int) -> int:
    return (k + 1) % n


def signed_area_and_centroid(v: cs.SX) -> tuple[cs.SX, cs.SX]:
    """Signed area A and centroid c of a polygon (eq. 16).

    Parameters
    ----------
    v : SX (2, n)
        Vertices in any frame [m], CCW for A > 0.

    Returns
    -------
    area : SX scalar [m²], signed (positive for CCW)
    c : SX (2, 1) [m]
    """
    n = v.shape[1]
    # Cross products about the first vertex: the same sums as eq. 16, better conditioned far from the origin.
    o = v[:, 0]
    area = 0
    cx = 0
    cy = 0
    for i in range(n):
        j = _next(i, n)
        xi, yi = v[0, i] - o[0], v[1, i] - o[1]
        xj, yj = v[0, j] - o[0], v[1, j] - o[1]
        cr = xi * yj - xj * yi
        area += cr
        cx += (xi + xj) * cr
        cy += (yi + yj) * cr
    area = area / 2
    c = cs.vertcat(cx / (6 * area) + o[0], cy / (6 * area) + o[1])
    return area, c


def halfplanes_about(v: cs.SX, c: cs.SX) -> tuple[cs.SX, cs.SX]:
    """Half-plane form F (z − c) ≤ b of eq. 14, written in coordinates centred at c (eq. 17).

    Returns
    -------
    F : SX (n, 2), rows F_i = (y_{i+1} − y_i, x_i − x_{i+1}) [m]
    b : SX (n, 1), b_i = x̃_i ỹ_{i+1} − x̃_{i+1} ỹ_i > 0 for a CCW polygon containing c (Lemma 3) [m²]
    """
    n = v.shape[1]
    rows_f = []
    rows_b = []
    for i in range(n):
        j = _next(i, n)
        xi, yi = v[0, i] - c[0], v[1, i] - c[1]
        xj, yj = v[0, j] - c[0], v[1, j] - c[1]
        rows_f.append(cs.horzcat(yj - yi, xi - xj))
        rows_b.append(xi * yj - xj * yi)
    return cs.vertcat(*rows_f), cs.vertcat(*rows_b)


def prepare_polygon(v: cs.SX, mask: cs.SX) -> tuple[cs.SX, cs.SX]:
    """Normalised half-planes a_i = F_i / b_i (eqs. 14, 17) and the centroid c (eq. 16).

    Everything that depends on the vertices only, so the solver computes it once per solve and not at every
    Newton iteration. Masked (padding) edges get a_i = 0.

    Returns
    -------
    a : SX (n, 2) [1/m]
    c : SX (2, 1) [m]
    """
    _, c = signed_area_and_centroid(v)
    f, b = halfplanes_about(v, c)
    n = v.shape[1]
    rows = []
    for i in range(n):
        b_safe = b[i] + (1 - mask[i])  # degenerate edges have b_i = 0; masked anyway
        rows.append(mask[i] * f[i, :] / b_safe)
    return cs.vertcat(*rows), c


def lse_terms(z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX) -> tuple[cs.SX, list[cs.SX]]:
    """F of eq. 23 from prepared half-planes, in the overflow-free form, and the softmax weights p_i.

    F(z) = m + (1/κ) ln Σ_i mask_i exp(κ (s_i − m)), s_i = a_i·(z − c), m = max_i s_i (masked edges are set
    far below the max, which is ≥ 0 for a bounded polygon containing c); p_i = ∂F/∂s_i.
    """
    n = a.shape[0]
    s = []
    for i in range(n):
        s_i = a[i, 0] * (z[0] - c[0]) + a[i, 1] * (z[1] - c[1])
        s.append(mask[i] * s_i + (1 - mask[i]) * _MASKED_VALUE)
    m = cs.mmax(cs.vertcat(*s))
    e = [mask[i] * cs.exp(kappa * (s[i] - m)) for i in range(n)]
    total = sum(e[1:], e[0])
    return m + cs.log(total) / kappa, [ei / total for ei in e]


def prepared_scaling(z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX) -> cs.SX:
    """LogSumExp scaling function (eq. 23) from prepared half-planes (see :func:`lse_terms`)."""
    return lse_terms(z, a, c, mask, kappa)[0]


def prepared_scaling_derivatives(
    z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX
) -> tuple[cs.SX, cs.SX, cs.SX]:
    """F, ∇F and ∇²F of eq. 23 written out (eq. 24), cheaper than AD for the per-iteration KKT terms.

    With softmax weights p_i = mask_i e^{κ(s_i − m)} / Σ_j mask_j e^{κ(s_j − m)}: ∇F = Σ p_i a_i and
    ∇²F = κ (Σ p_i a_i a_iᵀ − ∇F ∇Fᵀ), positive definite by Theorem 2.
    """
    n = a.shape[0]
    f, p = lse_terms(z, a, c, mask, kappa)
    gx = sum((p[i] * a[i, 0] for i in range(1, n)), p[0] * a[0, 0])
    gy = sum((p[i] * a[i, 1] for i in range(1, n)), p[0] * a[0, 1])
    hxx = sum((p[i] * a[i, 0] * a[i, 0] for i in range(1, n)), p[0] * a[0, 0] * a[0, 0]) - gx * gx
    hxy = sum((p[i] * a[i, 0] * a[i, 1] for i in range(1, n)), p[0] * a[0, 0] * a[0, 1]) - gx * gy
    hyy = sum((p[i] * a[i, 1] * a[i, 1] for i in range(1, n)), p[0] * a[0, 1] * a[0, 1]) - gy * gy
    h = kappa * cs.vertcat(cs.horzcat(hxx, hxy), cs.horzcat(hxy, hyy))
    return f, cs.vertcat(gx, gy), h


def polygon_scaling(z: cs.SX, v: cs.SX, mask: cs.SX, kappa: cs.SX) -> cs.SX:
    """LogSumExp scaling function F_Ss(z) of eq. 23 about the centroid.

    Every exponent is ≤ 0, so κ of several hundred and coordinates of 1e3 never overflow. Strictly convex
    in z (Theorem 2) for N ≥ 3 edges that are not all parallel.

    Parameters
    ----------
    z : SX (2, 1), query point [m] in the frame of ``v``
    v : SX (2, n_max), CCW vertices [m]
    mask : SX (n_max, 1), 1 for real edges, 0 for padding
    kappa : SX scalar, sharpness κ > 0 (dimensionless)
    """
    a, c = prepare_polygon(v, mask)
    return prepared_scaling(z, a, c, mask, kappa)


def lse_offset(n_edges: int, kappa: float) -> float:
    """Offset δ = ln(N)/κ of eq. 22 so that the polygon S ⊂ S_s* = {F_Ss ≤ α + δ}.

    LSE ≥ max gives S_s ⊂ S; LSE ≤ max + ln(N)/κ gives S ⊂ {F_Ss ≤ 1 + ln(N)/κ}. The paper leaves δ loose.
    """
    if n_edges < 3 or kappa <= 0:
        raise ValueError(f"need n_edges >= 3 and kappa > 0, got {n_edges}, {kappa}")
    return math.log(n_edges) / kappa
