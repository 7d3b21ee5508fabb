"""Symbolic scaling function of a convex polygon (paper section IV, eqs. 14, 16, 19–23).

Two paddings (issue 9, item 2):

- ``uniform`` (the paper's eq. 23): F = (1/κ) ln Σ_i exp(κ s_i), s_i = a_i·(z − c). max ≤ F ≤ max + ln(N)/κ,
  so the polygon S ⊂ {F ≤ α + ln(N)/κ} (offset δ = ln N/κ, :func:`lse_offset`). An edge of zero length adds
  a full term: α* jumps where the projected hull gains or loses a vertex.
- ``weighted``: F_w = (1/κ) ln Σ_i w_i exp(κ s_i), w_i = ℓ_i / Σ_j ℓ_j (ℓ_i the length of edge i). Since
  Σ w_i = 1, F_w ≤ max_i s_i, so S ⊂ {F_w ≤ α}: containment with δ = 0. A vanishing edge has w_i → 0 and
  drops out continuously; when a vertex becomes collinear with its neighbours, its two edges have the same
  line (same a_i) and their weights add up to the merged edge's: F_w is continuous in the vertices through
  every hull change. Conservatism: F_w ≥ max_i (s_i + ln(w_i)/κ), so {F_w ≤ α} lies inside the polygon
  whose edge i is pushed out to level α + ln(1/w_i)/κ, and α*_w ≥ α*_polygon − ln(1/w_min)/κ (a bound that
  only the shortest edges, whose pushed-out lines are cut off by their neighbours', come close to).
  Convex in z (an LSE of affine functions with constant shifts ln(w_i)/κ); strictly convex as eq. 23.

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


def edge_log_weights(v: cs.SX, mask: cs.SX) -> cs.SX:
    """ln w_i, w_i = ℓ_i / Σ_j mask_j ℓ_j of the weighted padding (module docstring); 0 for masked edges.

    Masked edges have zero length; the (1 − mask) terms keep sqrt and log away from 0 there (their value is
    multiplied by mask, and their derivative would otherwise be NaN). Real edges have ℓ_i > 1e-9 · diagonal
    (the solver's ``check_polygon``), so ln w_i ≥ ln(1e-9/N) and no term underflows.
    """
    n = v.shape[1]
    lengths = []
    for i in range(n):
        j = _next(i, n)
        dx, dy = v[0, j] - v[0, i], v[1, j] - v[1, i]
        lengths.append(mask[i] * cs.sqrt(dx * dx + dy * dy + (1 - mask[i])))
    total = sum(lengths[1:], lengths[0])
    return cs.vertcat(*[mask[i] * cs.log((lengths[i] + (1 - mask[i])) / total) for i in range(n)])


def lse_terms(
    z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX, log_w: cs.SX | None = None
) -> tuple[cs.SX, list[cs.SX]]:
    """F of eq. 23 from prepared half-planes, in the overflow-free form, and the softmax weights p_i.

    F(z) = m + (1/κ) ln Σ_i mask_i exp(κ (s_i − m) + ln w_i), s_i = a_i·(z − c), m = max_i s_i (masked edges
    are set far below the max, which is ≥ 0 for a bounded polygon containing c); p_i = ∂F/∂s_i. ``log_w``
    None: the paper's uniform padding (ln w_i = 0); else the weighted padding's ln w_i.
    """
    n = a.shape[0]
    s = []
    for i in range(n):
        s_i = a[i, 0] * (z[0] - c[0]) + a[i, 1] * (z[1] - c[1])
        s.append(mask[i] * s_i + (1 - mask[i]) * _MASKED_VALUE)
    m = cs.mmax(cs.vertcat(*s))
    if log_w is None:
        e = [mask[i] * cs.exp(kappa * (s[i] - m)) for i in range(n)]
    else:
        e = [mask[i] * cs.exp(kappa * (s[i] - m) + log_w[i]) for i in range(n)]
    total = sum(e[1:], e[0])
    return m + cs.log(total) / kappa, [ei / total for ei in e]


def prepared_scaling(z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX) -> cs.SX:
    """LogSumExp scaling function (eq. 23) from prepared half-planes (see :func:`lse_terms`)."""
    return lse_terms(z, a, c, mask, kappa)[0]


def prepared_scaling_derivatives(
    z: cs.SX, a: cs.SX, c: cs.SX, mask: cs.SX, kappa: cs.SX, log_w: cs.SX | None = None
) -> tuple[cs.SX, cs.SX, cs.SX]:
    """F, ∇F and ∇²F of eq. 23 written out (eq. 24), cheaper than AD for the per-iteration KKT terms.

    With softmax weights p_i = mask_i e^{κ(s_i − m)} / Σ_j mask_j e^{κ(s_j − m)}: ∇F = Σ p_i a_i and
    ∇²F = κ (Σ p_i a_i a_iᵀ − ∇F ∇Fᵀ), positive definite by Theorem 2.
    """
    n = a.shape[0]
    f, p = lse_terms(z, a, c, mask, kappa, log_w)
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


def weighted_polygon_scaling(z: cs.SX, v: cs.SX, mask: cs.SX, kappa: cs.SX) -> cs.SX:
    """Edge-length-weighted LogSumExp scaling function F_w(z) (module docstring), about the centroid."""
    a, c = prepare_polygon(v, mask)
    return lse_terms(z, a, c, mask, kappa, edge_log_weights(v, mask))[0]


PADDINGS = ("uniform", "weighted")


def lse_offset(n_edges: int, kappa: float, padding: str = "uniform") -> float:
    """Offset δ so that the polygon S ⊂ S_s* = {F_Ss ≤ α + δ}: ln(N)/κ (eq. 22) uniform, 0 weighted.

    Uniform: LSE ≥ max gives S_s ⊂ S; LSE ≤ max + ln(N)/κ gives S ⊂ {F_Ss ≤ 1 + ln(N)/κ}. Weighted: the
    weights sum to 1, so LSE_w ≤ max and S ⊂ {F_w ≤ 1}. The paper leaves δ loose.
    """
    if n_edges < 3 or kappa <= 0 or padding not in PADDINGS:
        raise ValueError(f"need n_edges >= 3, kappa > 0 and padding in {PADDINGS}, got {n_edges}, {kappa}, "
                         f"{padding!r}")
    return 0.0 if padding == "weighted" else math.log(n_edges) / kappa
