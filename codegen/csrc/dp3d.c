/* 3D directional projection CBF pipeline; see dp3d.h, codegen/projection3d.py and runtime/barriers/cbf3d.py. */
#include <math.h>
#include <string.h>

#include "common.h"
#include "dp3d.h"
#include "hull2d.h"
#include "min_scaling.h"

#define KMAX DP_K_MAX
#define NMAX DP_N_MAX

#ifdef DP_HAVE_PROJ3D /* defined by the generated header when codegen.projection3d is registered */

typedef struct {
    double p2[2 * KMAX];     /* projected vertices, (k, 2) row-major */
    double jac[2 * KMAX * 9]; /* column-major (2 KMAX, 9): d p2 / d (r, omega, v_rel) */
    int hull[KMAX], nh;      /* exact hull of p2, CCW */
    int kept[KMAX], nk;      /* hull edges whose half-planes bound the outline (hull2d.h) */
    double poly[2 * NMAX];   /* outline polygon (contains the hull), CCW, row-major */
} Projected;

/* One body through the generated projection, then its hull and outline. Returns 0 or a DP3D code. */
static int project(const double *q, int k, const double *r, const double *rot, const double *v_rel,
                   double hull_tol, Projected *pr) {
    double qbuf[3 * KMAX], rot_cm[9];
    memset(qbuf, 0, sizeof qbuf); /* unused slots: any finite value; their rows are never read */
    memcpy(qbuf, q, sizeof(double) * 3 * k);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rot_cm[3 * j + i] = rot[3 * i + j]; /* row-major -> column-major */
    const double *in[] = {qbuf, r, rot_cm, v_rel};
    double *out[] = {pr->p2, pr->jac};
    DP_CALL(DP_SYM(proj3d), in, out);
    pr->nh = DP_SYM(hull2d_outline)(pr->p2, k, hull_tol, pr->hull, pr->kept, &pr->nk);
    if (pr->nh == DPCBF_HULL2D_NONFINITE) return DPCBF_DP3D_NONFINITE;
    if (pr->nh < 3) return DPCBF_DP3D_HULL_DEGENERATE;
    if (pr->nk > NMAX) return DPCBF_DP3D_HULL_TOO_MANY;
    for (int j = 0; j < pr->nk; ++j) DP_SYM(hull2d_vertex)(pr->p2, pr->hull, pr->nh, pr->kept, pr->nk, j, pr->poly + 2 * j);
    return 0;
}

/* Back-propagate g = dalpha/dv through v = intersection of line (P1, P2) with line (P3, P4): with
 * n = perp(P2 - P1) = J d, v solves n1.v = n1.P1, n2.v = n2.P3; mu = A^-T g (A = [n1^T; n2^T]) and
 * dalpha = mu1 [J^T(P1 - v).(dP2 - dP1) + n1.dP1] + mu2 [J^T(P3 - v).(dP4 - dP3) + n2.dP3]. */
static void intersection_vjp(const double *p2, const int ip[4], const double v[2], const double g[2],
                             double *gp) {
    const double *p1 = p2 + 2 * ip[0], *pb = p2 + 2 * ip[1], *p3 = p2 + 2 * ip[2], *pd = p2 + 2 * ip[3];
    double n1[2] = {pb[1] - p1[1], -(pb[0] - p1[0])}, n2[2] = {pd[1] - p3[1], -(pd[0] - p3[0])};
    double det = n1[0] * n2[1] - n2[0] * n1[1];
    double mu[2] = {(n2[1] * g[0] - n2[0] * g[1]) / det, (-n1[1] * g[0] + n1[0] * g[1]) / det};
    const double *base[2] = {p1, p3}, *nn[2] = {n1, n2};
    for (int l = 0; l < 2; ++l) {
        double w[2] = {base[l][0] - v[0], base[l][1] - v[1]};
        double jw[2] = {-w[1], w[0]}; /* J^T w */
        int a = ip[2 * l], b = ip[2 * l + 1];
        gp[2 * a] += mu[l] * (nn[l][0] - jw[0]);
        gp[2 * a + 1] += mu[l] * (nn[l][1] - jw[1]);
        gp[2 * b] += mu[l] * jw[0];
        gp[2 * b + 1] += mu[l] * jw[1];
    }
}

/* g[c] = sum over projected points k of dalpha/dp2_k . d p2_k / d state_c (chain rule, hull and outline fixed);
 * dalpha/dp2_k collects the outline vertices that are hull points and those that are line intersections. */
static void chain(const Projected *pr, const double *gpoly, double g[9]) {
    double gp[2 * KMAX];
    memset(gp, 0, sizeof gp);
    int m = pr->nh, nk = pr->nk;
    for (int j = 0; j < nk; ++j) {
        int k0 = pr->kept[(j + nk - 1) % nk], k1 = pr->kept[j];
        if ((k0 + 1) % m == k1) {
            gp[2 * pr->hull[k1]] += gpoly[2 * j];
            gp[2 * pr->hull[k1] + 1] += gpoly[2 * j + 1];
        } else {
            int ip[4] = {pr->hull[k0], pr->hull[(k0 + 1) % m], pr->hull[k1], pr->hull[(k1 + 1) % m]};
            intersection_vjp(pr->p2, ip, pr->poly + 2 * j, gpoly + 2 * j, gp);
        }
    }
    for (int c = 0; c < 9; ++c) {
        const double *col = pr->jac + c * 2 * KMAX;
        double s = 0;
        for (int j = 0; j < m; ++j) {
            int k = pr->hull[j];
            s += gp[2 * k] * col[2 * k] + gp[2 * k + 1] * col[2 * k + 1];
        }
        g[c] = s;
    }
}

static int dp3d_alpha(const double *qa, int ka, const double *ra, const double *rot_a,
                      const double *qb, int kb, const double *rb, const double *rot_b,
                      const double *v_rel, double kappa, const double *warm, int max_iter, double tol,
                      double hull_tol, int padding, DP_SYM(dp3d_result) *out, double *grad, int *hull_a, int *hull_b) {
    if (ka < 4 || ka > KMAX || kb < 4 || kb > KMAX) return DPCBF_DP3D_BAD_COUNT;
    if (!dp_all_finite(ra, 3) || !dp_all_finite(rb, 3) || !dp_all_finite(rot_a, 9) ||
        !dp_all_finite(rot_b, 9) || !dp_all_finite(v_rel, 3) || !dp_all_finite(qa, 3 * ka) ||
        !dp_all_finite(qb, 3 * kb) || !(hypot(hypot(v_rel[0], v_rel[1]), v_rel[2]) > 0))
        return DPCBF_DP3D_NONFINITE;
    Projected pa, pb;
    int code;
    if ((code = project(qa, ka, ra, rot_a, v_rel, hull_tol, &pa))) return code;
    if ((code = project(qb, kb, rb, rot_b, v_rel, hull_tol, &pb))) return code;
    if (hull_a) memcpy(hull_a, pa.hull, sizeof(int) * pa.nh);
    if (hull_b) memcpy(hull_b, pb.hull, sizeof(int) * pb.nh);
    DP_SYM(ms_result) ms; /* packed doubles: the solver's double[7] */
    double ga[2 * NMAX], gb[2 * NMAX];
    int st = DP_SYM(min_scaling_pp_padded)(pa.poly, pa.nk, pb.poly, pb.nk, kappa, padding, warm, max_iter, tol,
                                           (double *)&ms,
                                    grad ? ga : NULL, grad ? gb : NULL, NULL, NULL);
    *out = (DP_SYM(dp3d_result)){.alpha = ms.alpha, .z = {ms.z[0], ms.z[1]}, .lam = ms.lam,
                                 .iterations = ms.iterations, .residual = ms.residual, .flags = ms.flags,
                                 .n_hull_a = pa.nh, .n_hull_b = pb.nh};
    if (st != 0 || !grad) return st;
    double da[9], db[9];
    chain(&pa, ga, da);
    chain(&pb, gb, db);
    for (int i = 0; i < 6; ++i) { /* position and orientation of each body */
        grad[i] = da[i];
        grad[9 + i] = db[i];
    }
    for (int i = 0; i < 3; ++i) { /* both projections depend on v_rel = v_B - v_A */
        double dv = da[6 + i] + db[6 + i];
        grad[6 + i] = -dv;
        grad[15 + i] = dv;
    }
    return 0;
}

#else /* projection functions not generated: the entry point exists but reports it */

static int dp3d_alpha(const double *qa, int ka, const double *ra, const double *rot_a,
                      const double *qb, int kb, const double *rb, const double *rot_b,
                      const double *v_rel, double kappa, const double *warm, int max_iter, double tol,
                      double hull_tol, int padding, DP_SYM(dp3d_result) *out, double *grad, int *hull_a, int *hull_b) {
    (void)qa; (void)ka; (void)ra; (void)rot_a; (void)qb; (void)kb; (void)rb; (void)rot_b; (void)v_rel;
    (void)kappa; (void)warm; (void)max_iter; (void)tol; (void)hull_tol; (void)padding; (void)out; (void)grad;
    (void)hull_a; (void)hull_b;
    return DPCBF_MISSING;
}

#endif

/* Largest entry of |R R^T - I| and |det R - 1| for a row-major R (runtime/barriers/state3d.py, same formula). */
static double rotation_deviation(const double *r) {
    double a = r[0], b = r[1], c = r[2], d = r[3], e = r[4], f = r[5], g = r[6], h = r[7], k = r[8];
    double dev[7] = {a * a + b * b + c * c - 1.0, d * d + e * e + f * f - 1.0, g * g + h * h + k * k - 1.0,
                     a * d + b * e + c * f, a * g + b * h + c * k, d * g + e * h + f * k,
                     a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g) - 1.0};
    double worst = 0.0;
    for (int i = 0; i < 7; ++i) worst = fmax(worst, fabs(dev[i]));
    return worst;
}

#define ROTATION_TOL 1e-6 /* runtime/barriers/state3d.py ROTATION_TOL */

int DP_SYM(dp3d_call)(const DP_SYM(dp3d_args) *a) {
    const double *x = a->state;
    /* !(<=): a NaN deviation is rejected too */
    if (!(rotation_deviation(x + 3) <= ROTATION_TOL) || !(rotation_deviation(x + 15) <= ROTATION_TOL))
        return DPCBF_DP3D_BAD_ROTATION;
    if (a->padding != DP_PADDING_UNIFORM && a->padding != DP_PADDING_WEIGHTED) return DPCBF_DP3D_BAD_PADDING;
    return dp3d_alpha(a->qa, a->ka, x, x + 3, a->qb, a->kb, x + 12, x + 15, x + 24, a->kappa, a->warm,
                      a->max_iter, a->tol, a->hull_tol, a->padding, a->out, a->grad, a->hull_a, a->hull_b);
}
