/* Cold start of the α* solver for two polygons: the exact solution of the hard-max problem (κ → ∞).
 *
 * Why (issue 12): far from the shapes (κα ≫ 1) the LogSumExp of eq. 23 is piecewise linear to within
 * e^{−κΔs}: its Hessian (eq. 24) is zero except in bands of width ~1/κ (in s = a_i·(z − c)) around the
 * ridges s_i = s_j. A Newton iteration on the KKT system (10b–d) started away from those bands sees no
 * curvature, takes steps as long as the pair, drives λ to a bound and cycles there; those pairs needed the
 * dual fallback (ms, not µs). The minimiser of the smooth problem lies within O(1/κ) of the hard-max one,
 * inside the curvature band of the contact, so Newton from there converges in a handful of steps.
 *
 * The hard-max problem min α s.t. a_i·(z − c_A) ≤ α, b_j·(z − c_B) ≤ α (eqs. 19–20) is a gauge: the scaled
 * polygons c_A + α(A − c_A) and c_B + α(B − c_B) meet iff d = c_B − c_A ∈ α K with K = (A − c_A) ⊕ (c_B − B),
 * whose edge normals are those of A and of −B. So, with the edge-normalised a_i (a_i·(v − c_A) = 1 on edge i),
 *     α_LP = max( max_i a_i·d / (1 + max_k −a_i·(w_k − c_B)),  max_j −b_j·d / (1 + max_l −b_j·(v_l − c_A)) ),
 * O(n_A n_B) flops and no iteration. The maximising edge (of A, say) touches the scaled B at its vertex k:
 * z_LP = c_B + α_LP (w_k − c_B). The multiplier is the LP's: the subgradient p b_{k−1} + (1 − p) b_k of B at
 * its vertex that is antiparallel to a_i, and λ_A |a_i| = (1 − λ_A) |g_B| (eq. 10b). */
#include <math.h>

#include "ms_core.h"

/* A polygon's real vertices (relative to its centroid) and edges k: v_k → v_{k+1}, from the padded layout
 * (vertices q ≥ n − 1 repeat the last; edge NMAX − 1 closes the polygon) and its prepared constants. */
typedef struct {
    int n;
    double w[NMAX][2], a[NMAX][2], c[2];
} Hull;

static int load_hull(const double *th, const double *prep, Hull *h) {
    int n = 0;
    for (int q = 0; q < NMAX; ++q) n += prep[2 * NMAX + 2 + q] > 0.5;
    if (n < 3 || n > NMAX) return 0;
    h->n = n;
    h->c[0] = prep[2 * NMAX]; h->c[1] = prep[2 * NMAX + 1];
    for (int k = 0; k < n; ++k) {
        int e = k < n - 1 ? k : NMAX - 1;
        h->w[k][0] = th[2 * k] - h->c[0]; h->w[k][1] = th[2 * k + 1] - h->c[1];
        h->a[k][0] = prep[e]; h->a[k][1] = prep[NMAX + e];
    }
    return 1;
}

/* The best edge of `e` (moving the other shape `o`, centre difference d from e's centre to o's) against the
 * vertices of o: the largest α and its edge and vertex. */
static double best_edge(const Hull *e, const Hull *o, const double d[2], int *edge, int *vertex) {
    double best = -INFINITY;
    for (int i = 0; i < e->n; ++i) {
        const double *a = e->a[i];
        double q = -INFINITY;
        int kq = 0;
        for (int k = 0; k < o->n; ++k) {
            double t = -(a[0] * o->w[k][0] + a[1] * o->w[k][1]);
            if (t > q) { q = t; kq = k; }
        }
        double al = (a[0] * d[0] + a[1] * d[1]) / (1.0 + q);
        if (al > best) { best = al; *edge = i; *vertex = kq; }
    }
    return best;
}

static double cross(const double u[2], const double v[2]) { return u[0] * v[1] - u[1] * v[0]; }

/* λ of the edge's shape: the vertex's subgradient g = p u + (1 − p) v antiparallel to the edge normal a. */
static double edge_multiplier(const double a[2], const double u[2], const double v[2]) {
    double uv[2] = {u[0] - v[0], u[1] - v[1]}, den = cross(uv, a);
    double p = den != 0 ? -cross(v, a) / den : 0.5;
    p = p < 0 ? 0 : (p > 1 ? 1 : p);
    double g = hypot(p * u[0] + (1 - p) * v[0], p * u[1] + (1 - p) * v[1]), na = hypot(a[0], a[1]);
    return g / (g + na);
}

int DP_SYM(ms_lp_start)(const Ctx *c, double z[2], double *lam, double lam_min) {
    Hull A, B;
    if (!load_hull(c->tha, c->prepa, &A) || !load_hull(c->thb, c->prepb, &B)) return 0;
    double d[2] = {B.c[0] - A.c[0], B.c[1] - A.c[1]}, md[2] = {-d[0], -d[1]};
    int ia = 0, ka = 0, ib = 0, kb = 0;
    double aa = best_edge(&A, &B, d, &ia, &ka), ab = best_edge(&B, &A, md, &ib, &kb);
    double al = fmax(aa, ab);
    if (!(al > 0) || !isfinite(al)) return 0; /* coinciding centres: no contact direction */
    double l;
    if (aa >= ab) { /* edge ia of A against vertex ka of B */
        z[0] = B.c[0] + al * B.w[ka][0]; z[1] = B.c[1] + al * B.w[ka][1];
        l = edge_multiplier(A.a[ia], B.a[(ka + B.n - 1) % B.n], B.a[ka]);
    } else { /* edge ib of B against vertex kb of A */
        z[0] = A.c[0] + al * A.w[kb][0]; z[1] = A.c[1] + al * A.w[kb][1];
        l = 1.0 - edge_multiplier(B.a[ib], A.a[(kb + A.n - 1) % A.n], A.a[kb]);
    }
    if (!(l >= lam_min)) l = lam_min; /* also NaN */
    if (l > 1 - lam_min) l = 1 - lam_min;
    *lam = l;
    return isfinite(z[0]) && isfinite(z[1]);
}
