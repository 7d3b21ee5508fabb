/* Envelope gradient of α* for a polygon, written out (issue 12: the generated reverse-mode envelope through
 * the polygon preparation was a third of a warm solve). At the optimum d(α*)/dθ_A = λ ∂F_A/∂θ_A (the
 * Lagrangian's θ-derivative; the same values as <model>_pp_envelope, which stays the reference in tests).
 *
 * F = LSE_κ(s_i) (eq. 23), s_i = a_i·u = cross(u, w_{i+1} − w_i) / b_i with w_k = v_k − c, u = z − c,
 * b_i = cross(w_i, w_{i+1}) (eqs. 14, 17), c the centroid (eq. 16). With the softmax weights p_i = ∂F/∂s_i,
 *   G_k = ∂F/∂w_k |_u = p_k (−K(u) − s_k J(w_{k+1})) / b_k + p_{k−1} (K(u) − s_{k−1} K(w_{k−1})) / b_{k−1},
 *   ∂F/∂u = ∇F = Σ p_i a_i,   J(x, y) = (y, −x), K(x, y) = (−y, x),
 * and through the centroid (Σ_j w_j terms vanish about c itself), R = −Σ_j G_j − ∇F,
 *   dF/dv_k = G_k + (∂c/∂v_k)ᵀ R,  3A₂ (∂c/∂v_k)ᵀ R = (cr_{k−1} + cr_k) R + J(w_{k+1}) (w_k + w_{k+1})·R
 *                                                     + K(w_{k−1}) (w_{k−1} + w_k)·R,   cr_i = b_i, A₂ = Σ b_i. */
#include <math.h>
#include <string.h>

#include "ms_core.h"

void DP_SYM(ms_poly_envelope)(const double *th, const double *prep, const double z[2], double kappa,
                              double weight, double *g_pad) {
    int n = 0;
    for (int q = 0; q < NMAX; ++q) n += prep[2 * NMAX + 2 + q] > 0.5;
    memset(g_pad, 0, sizeof(double) * 2 * NMAX);
    if (n < 3 || n > NMAX) return;
    const double c[2] = {prep[2 * NMAX], prep[2 * NMAX + 1]}, u[2] = {z[0] - c[0], z[1] - c[1]};
    double w[NMAX][2], b[NMAX], s[NMAX], p[NMAX], a2 = 0, m = -INFINITY, sum = 0, gf[2] = {0, 0};
    for (int k = 0; k < n; ++k) { w[k][0] = th[2 * k] - c[0]; w[k][1] = th[2 * k + 1] - c[1]; }
    for (int i = 0; i < n; ++i) {
        int e = i < n - 1 ? i : NMAX - 1, j = (i + 1) % n;
        b[i] = w[i][0] * w[j][1] - w[i][1] * w[j][0];
        a2 += b[i];
        s[i] = prep[e] * u[0] + prep[NMAX + e] * u[1]; /* a_i·u with the solver's own a_i */
        if (s[i] > m) m = s[i];
    }
    for (int i = 0; i < n; ++i) { p[i] = exp(kappa * (s[i] - m)); sum += p[i]; }
    for (int i = 0; i < n; ++i) {
        int e = i < n - 1 ? i : NMAX - 1;
        p[i] /= sum;
        gf[0] += p[i] * prep[e]; gf[1] += p[i] * prep[NMAX + e];
    }
    double G[NMAX][2], R[2] = {-gf[0], -gf[1]};
    for (int k = 0; k < n; ++k) {
        int h = (k + n - 1) % n, j = (k + 1) % n;
        double f0 = p[k] / b[k], f1 = p[h] / b[h];
        /* edge k (w_k first): −K(u) − s_k J(w_{k+1}); edge k−1 (w_k second): K(u) − s_{k−1} K(w_{k−1}) */
        G[k][0] = f0 * (u[1] - s[k] * w[j][1]) + f1 * (-u[1] + s[h] * w[h][1]);
        G[k][1] = f0 * (-u[0] + s[k] * w[j][0]) + f1 * (u[0] - s[h] * w[h][0]);
        R[0] -= G[k][0]; R[1] -= G[k][1];
    }
    double inv3a = 1.0 / (3.0 * a2);
    for (int k = 0; k < n; ++k) {
        int h = (k + n - 1) % n, j = (k + 1) % n;
        double t1 = (w[k][0] + w[j][0]) * R[0] + (w[k][1] + w[j][1]) * R[1];
        double t2 = (w[h][0] + w[k][0]) * R[0] + (w[h][1] + w[k][1]) * R[1];
        double cx = (b[h] + b[k]) * R[0] + w[j][1] * t1 - w[h][1] * t2;
        double cy = (b[h] + b[k]) * R[1] - w[j][0] * t1 + w[h][0] * t2;
        g_pad[2 * k] = weight * (G[k][0] + inv3a * cx);
        g_pad[2 * k + 1] = weight * (G[k][1] + inv3a * cy);
    }
}
