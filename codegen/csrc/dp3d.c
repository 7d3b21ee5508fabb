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
    int hull[KMAX], nh;
    double poly[2 * NMAX];   /* hull polygon, CCW, row-major */
} Projected;

/* One body through the generated projection, then its hull. Returns 0 or a DP3D code. */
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
    pr->nh = DP_SYM(hull2d)(pr->p2, k, hull_tol, pr->hull);
    if (pr->nh == DPCBF_HULL2D_NONFINITE) return DPCBF_DP3D_NONFINITE;
    if (pr->nh < 3) return DPCBF_DP3D_HULL_DEGENERATE;
    if (pr->nh > NMAX) return DPCBF_DP3D_HULL_TOO_MANY;
    for (int j = 0; j < pr->nh; ++j) {
        pr->poly[2 * j] = pr->p2[2 * pr->hull[j]];
        pr->poly[2 * j + 1] = pr->p2[2 * pr->hull[j] + 1];
    }
    return 0;
}

/* g[c] = sum over hull vertices j of dalpha/dp2_j . d p2_j / d state_c (chain rule, hull fixed). */
static void chain(const Projected *pr, const double *gpoly, double g[9]) {
    for (int c = 0; c < 9; ++c) {
        const double *col = pr->jac + c * 2 * KMAX;
        double s = 0;
        for (int j = 0; j < pr->nh; ++j) {
            int k = pr->hull[j];
            s += gpoly[2 * j] * col[2 * k] + gpoly[2 * j + 1] * col[2 * k + 1];
        }
        g[c] = s;
    }
}

static int dp3d_alpha(const double *qa, int ka, const double *ra, const double *rot_a,
                      const double *qb, int kb, const double *rb, const double *rot_b,
                      const double *v_rel, double kappa, const double *warm, int max_iter, double tol,
                      double hull_tol, DP_SYM(dp3d_result) *out, double *grad, int *hull_a, int *hull_b) {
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
    int st = DP_SYM(min_scaling_pp)(pa.poly, pa.nh, pb.poly, pb.nh, kappa, warm, max_iter, tol, (double *)&ms,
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
                      double hull_tol, DP_SYM(dp3d_result) *out, double *grad, int *hull_a, int *hull_b) {
    (void)qa; (void)ka; (void)ra; (void)rot_a; (void)qb; (void)kb; (void)rb; (void)rot_b; (void)v_rel;
    (void)kappa; (void)warm; (void)max_iter; (void)tol; (void)hull_tol; (void)out; (void)grad;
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
    return dp3d_alpha(a->qa, a->ka, x, x + 3, a->qb, a->kb, x + 12, x + 15, x + 24, a->kappa, a->warm,
                      a->max_iter, a->tol, a->hull_tol, a->out, a->grad, a->hull_a, a->hull_b);
}
