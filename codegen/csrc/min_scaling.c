/* Entry points of the alpha* driver (min_scaling.h): input checks and shape preparation (shapes.c), the
 * normalisation of the pair, the solve (ms_newton.c, where the method is described) and the gradients back
 * in the caller's frame. */
#include <math.h>
#include <string.h>

#include "min_scaling.h"
#include "ms_core.h"
#include "shapes.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define finite_all dp_all_finite

static const double ELL_AUX = 0.0;

static const double *local_warm(const double *warm, const double o[2], double s, double buf[3]) {
    if (!warm) return NULL;
    buf[0] = (warm[0] - o[0]) * s; buf[1] = (warm[1] - o[1]) * s; buf[2] = warm[2];
    return buf;
}

static double pair_scale(const double *ca, const double *cb, double ra, double rb) {
    return hypot(cb[0] - ca[0], cb[1] - ca[1]) + ra + rb;
}

/* Normalisation of a pair (the entry points below). α* is invariant under a common translation and scaling
 * of both shapes: with θ̂ = (θ − o)/L (vertices, ellipse centres), P̂ = L²P (ellipse matrices), F̂(ẑ; θ̂) =
 * F(o + Lẑ; θ), so α̂* = α*, λ̂* = λ*, z* = o + L ẑ*, and by the chain rule
 *     dα/dθ = (1/L) dα̂/dθ̂,  dα/dc = (1/L) dα̂/dĉ,  dα/dP = L² dα̂/dP̂,
 *     dz/dθ = dẑ/dθ̂,         dz/dc = dẑ/dĉ,        dz/dP = L³ dẑ/dP̂   (at the optimum).
 * The solve runs on the normalised pair: o is the midpoint of the centres, L the power of two nearest
 * above the pair scale |c_B − c_A| + r_A + r_B (size and distance). A power of two makes the scaling exact
 * in floating point, so the iterates are the scaled iterates of the raw pair (no roundoff is added), while
 * lengths, squared lengths (edge cross products, Hessians ~ 1/L²) and every tolerance stay O(1): shapes
 * of 1e-150 m or 1e150 m neither underflow nor overflow. */
static double pow2_above(double x) {
    int ex;
    (void)frexp(isfinite(x) && x > 0 ? x : 1.0, &ex);
    return ldexp(1.0, ex);
}

static void scale_poly(DP_SYM(poly) *p, double s) {
    for (int q = 0; q < 2 * NMAX; ++q) p->th[q] *= s;
    p->center[0] *= s; p->center[1] *= s; p->radius *= s;
}

/* Ellipse (c, P) in the normalised frame: ĉ = (c − o)·s, P̂ = P/s² with s = 1/L. */
static void scale_ellipse(double e[5], const double o[2], double s, double center[2], double *radius) {
    e[0] = (e[0] - o[0]) * s; e[1] = (e[1] - o[1]) * s;
    e[2] /= s * s; e[3] /= s * s; e[4] /= s * s;
    center[0] = e[0]; center[1] = e[1]; *radius *= s;
}

/* Back to the caller's frame: z* = o + L ẑ*; dα/dθ (polygon vertices, n_poly vertices) times 1/L. */
static void unscale_out(double *out, const double o[2], double L) {
    out[1] = out[1] * L + o[0]; out[2] = out[2] * L + o[1];
}

static void unscale_grad(double *g, int n, double s) {
    if (g) for (int k = 0; k < n; ++k) g[k] *= s;
}

/* An ellipse's (c, P) gradients and (2, 5) dz rows back to the caller's frame (see above). */
static void unscale_ellipse_sens(double *g, double *dz, double L) {
    if (g) { g[0] /= L; g[1] /= L; g[2] *= L * L; g[3] *= L * L; g[4] *= L * L; }
    if (dz) for (int r = 0; r < 2; ++r) for (int k = 2; k < 5; ++k) dz[5 * r + k] *= L * L * L;
}

/* min_scaling_pp with dλ/dθ (eq. 12) as well: (n, 2) per polygon, in the caller's frame (λ is invariant under
 * the normalisation, so dλ/dθ = (1/L) dλ̂/dθ̂ like dα/dθ). Computed only with dz (the same KKT solve).
 * padding: DP_PADDING_UNIFORM (eq. 21) or DP_PADDING_WEIGHTED (edge-length weights, codegen/polygon.py). */
static int solve_pp(const double *va, int na, const double *vb, int nb, double kappa, int padding,
                    const double *warm, int max_iter, double tol, double *out, double *grad_a, double *grad_b,
                    double *dz_a, double *dz_b, double *dlam_a, double *dlam_b) {
    if (!(kappa > 0) || !isfinite(kappa)) return DPCBF_BAD_KAPPA;
    DP_SYM(poly) pa, pb;
    int code;
    if ((code = DP_SYM(prep_polygon)(va, na, &pa))) return -10 - code;
    if ((code = DP_SYM(prep_polygon)(vb, nb, &pb))) return -20 - code;
    double o[2] = {0.5 * (pa.center[0] + pb.center[0]), 0.5 * (pa.center[1] + pb.center[1])}, wb[3];
    DP_SYM(shift_poly)(&pa, o); DP_SYM(shift_poly)(&pb, o);
    double L = pow2_above(pair_scale(pa.center, pb.center, pa.radius, pb.radius)), s = 1.0 / L;
    scale_poly(&pa, s); scale_poly(&pb, s);
    double prepa[DP_NPREP_W], prepb[DP_NPREP_W];
    int weighted = padding == DP_PADDING_WEIGHTED;
    DP_SYM(poly_constants)(&pa, weighted, prepa); DP_SYM(poly_constants)(&pb, weighted, prepb);
    Ctx c = {.merit = DP_SYM(pp_merit), .kkt = DP_SYM(pp_kkt), .sens = DP_SYM(pp_sens), .env = DP_SYM(pp_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = pb.th, .auxb = pb.mask, .kappa = kappa,
             .ell = pair_scale(pa.center, pb.center, pa.radius, pb.radius), .prepa = prepa, .prepb = prepb,
             .polygons = 1, .weighted = weighted};
    if (weighted) { /* the edge-length-weighted LogSumExp (codegen/polygon.py) */
        c.merit = DP_SYM(ww_merit); c.kkt = DP_SYM(ww_kkt); c.sens = DP_SYM(ww_sens); c.env = DP_SYM(ww_envelope);
    }
    KktEval e;
    int st = DP_SYM(ms_solve)(&c, pa.center, pb.center, local_warm(warm, o, s, wb), max_iter, tol, out, &e);
    int want_dz = dz_a || dz_b || dlam_a || dlam_b;
    if (st == 0 && (grad_a || grad_b || want_dz)) {
        double ga[2 * NMAX], gb[2 * NMAX], dza[4 * NMAX], dzb[4 * NMAX], dla[2 * NMAX], dlb[2 * NMAX];
        DP_SYM(ms_eval_sens)(&c, out, ga, gb, dza, dzb, dla, dlb, want_dz, 0);
        DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
        DP_SYM(fold_poly)(&pb, gb, dzb, grad_b, dz_b);
        if (want_dz) {
            DP_SYM(fold_poly)(&pa, dla, NULL, dlam_a, NULL);
            DP_SYM(fold_poly)(&pb, dlb, NULL, dlam_b, NULL);
        }
        unscale_grad(grad_a, 2 * na, s); unscale_grad(grad_b, 2 * nb, s);
        unscale_grad(dlam_a, 2 * na, s); unscale_grad(dlam_b, 2 * nb, s);
    }
    unscale_out(out, o, L);
    return st;
}

int DP_SYM(min_scaling_pp)(const double *va, int na, const double *vb, int nb, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b) {
    return solve_pp(va, na, vb, nb, kappa, DP_PADDING_UNIFORM, warm, max_iter, tol, out, grad_a, grad_b, dz_a,
                    dz_b, NULL, NULL);
}

int DP_SYM(min_scaling_pp_padded)(const double *va, int na, const double *vb, int nb, double kappa,
                                  int padding, const double *warm, int max_iter, double tol, double *out,
                                  double *grad_a, double *grad_b, double *dz_a, double *dz_b) {
    return solve_pp(va, na, vb, nb, kappa, padding, warm, max_iter, tol, out, grad_a, grad_b, dz_a, dz_b, NULL,
                    NULL);
}

int DP_SYM(min_scaling_pe)(const double *va, int na, const double *ell_b, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b) {
    if (!(kappa > 0) || !isfinite(kappa)) return DPCBF_BAD_KAPPA;
    DP_SYM(poly) pa;
    double cb[2], rb;
    int code;
    if ((code = DP_SYM(prep_polygon)(va, na, &pa))) return -10 - code;
    if ((code = DP_SYM(prep_ellipse)(ell_b, cb, &rb))) return -20 - code;
    double o[2] = {0.5 * (pa.center[0] + cb[0]), 0.5 * (pa.center[1] + cb[1])}, wb[3], eb[5];
    DP_SYM(shift_poly)(&pa, o);
    double cl[2] = {cb[0] - o[0], cb[1] - o[1]};
    double L = pow2_above(pair_scale(pa.center, cl, pa.radius, rb)), s = 1.0 / L;
    scale_poly(&pa, s);
    memcpy(eb, ell_b, sizeof eb);
    scale_ellipse(eb, o, s, cb, &rb);
    double prepa[DP_NPREP];
    DP_SYM(poly_constants)(&pa, 0, prepa);
    Ctx c = {.merit = DP_SYM(pe_merit), .kkt = DP_SYM(pe_kkt), .sens = DP_SYM(pe_sens), .env = DP_SYM(pe_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = eb, .auxb = &ELL_AUX, .kappa = kappa,
             .ell = pair_scale(pa.center, cb, pa.radius, rb), .prepa = prepa, .prepb = eb};
    KktEval e;
    int st = DP_SYM(ms_solve)(&c, pa.center, cb, local_warm(warm, o, s, wb), max_iter, tol, out, &e);
    if (st == 0 && (grad_a || grad_b || dz_a || dz_b)) {
        double ga[2 * NMAX], gb[5], dza[4 * NMAX], dzb[10];
        DP_SYM(ms_eval_sens)(&c, out, ga, gb, dza, dzb, NULL, NULL, dz_a || dz_b, 0);
        DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
        for (int k = 0; k < 5; ++k) {
            if (grad_b) grad_b[k] = gb[k];
            if (dz_b) { dz_b[k] = dzb[2 * k]; dz_b[5 + k] = dzb[2 * k + 1]; }
        }
        unscale_grad(grad_a, 2 * na, s);
        unscale_ellipse_sens(grad_b, dz_b, L);
    }
    unscale_out(out, o, L);
    return st;
}

int DP_SYM(min_scaling_ee)(const double *ell_a, const double *ell_b, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b) {
    double ca[2], cb[2], ra, rb;
    int code;
    if ((code = DP_SYM(prep_ellipse)(ell_a, ca, &ra))) return -10 - code;
    if ((code = DP_SYM(prep_ellipse)(ell_b, cb, &rb))) return -20 - code;
    if (!isfinite(kappa)) kappa = 1.0; /* unused by ellipses */
    double o[2] = {0.5 * (ca[0] + cb[0]), 0.5 * (ca[1] + cb[1])}, wb[3], ea[5], eb[5];
    double L = pow2_above(pair_scale(ca, cb, ra, rb)), s = 1.0 / L;
    memcpy(ea, ell_a, sizeof ea); memcpy(eb, ell_b, sizeof eb);
    scale_ellipse(ea, o, s, ca, &ra); scale_ellipse(eb, o, s, cb, &rb);
    Ctx c = {.merit = DP_SYM(ee_merit), .kkt = DP_SYM(ee_kkt), .sens = DP_SYM(ee_sens), .env = DP_SYM(ee_envelope),
             .tha = ea, .auxa = &ELL_AUX, .thb = eb, .auxb = &ELL_AUX, .kappa = kappa,
             .ell = pair_scale(ca, cb, ra, rb), .prepa = ea, .prepb = eb};
    KktEval e;
    int st = DP_SYM(ms_solve)(&c, ca, cb, local_warm(warm, o, s, wb), max_iter, tol, out, &e);
    if (st == 0 && (grad_a || grad_b || dz_a || dz_b)) {
        double ga[5], gb[5], dza[10], dzb[10];
        DP_SYM(ms_eval_sens)(&c, out, ga, gb, dza, dzb, NULL, NULL, dz_a || dz_b, 0);
        for (int k = 0; k < 5; ++k) {
            if (grad_a) grad_a[k] = ga[k];
            if (grad_b) grad_b[k] = gb[k];
            if (dz_a) { dz_a[k] = dza[2 * k]; dz_a[5 + k] = dza[2 * k + 1]; }
            if (dz_b) { dz_b[k] = dzb[2 * k]; dz_b[5 + k] = dzb[2 * k + 1]; }
        }
        unscale_ellipse_sens(grad_a, dz_a, L);
        unscale_ellipse_sens(grad_b, dz_b, L);
    }
    unscale_out(out, o, L);
    return st;
}

int DP_SYM(min_scaling_pp_batch)(int n_pairs, const double *va, const int *na, int stride_a,
                                 const double *vb, const int *nb, int stride_b, double kappa,
                                 int max_iter, double tol, double *out, int *status,
                                 double *grad_a, double *grad_b) {
    int n_fail = 0;
    for (int i = 0; i < n_pairs; ++i) {
        status[i] = DP_SYM(min_scaling_pp)(va + (long)i * stride_a, na[i], vb + (long)i * stride_b, nb[i], kappa,
                                           NULL, max_iter, tol, out + 7L * i,
                                           grad_a ? grad_a + (long)i * stride_a : NULL,
                                           grad_b ? grad_b + (long)i * stride_b : NULL, NULL, NULL);
        n_fail += status[i] != 0;
    }
    return n_fail;
}

int DP_SYM(min_scaling_pp_kkt_sensitivity)(const double *va, int na, const double *vb, int nb, double kappa,
                                           const double *zl, double *grad_a, double *grad_b,
                                           double *dz_a, double *dz_b) {
    DP_SYM(poly) pa, pb;
    int code;
    if ((code = DP_SYM(prep_polygon)(va, na, &pa))) return -10 - code;
    if ((code = DP_SYM(prep_polygon)(vb, nb, &pb))) return -20 - code;
    double o[2] = {0.5 * (pa.center[0] + pb.center[0]), 0.5 * (pa.center[1] + pb.center[1])};
    DP_SYM(shift_poly)(&pa, o); DP_SYM(shift_poly)(&pb, o);
    double L = pow2_above(pair_scale(pa.center, pb.center, pa.radius, pb.radius)), s = 1.0 / L;
    scale_poly(&pa, s); scale_poly(&pb, s);
    Ctx c = {.merit = DP_SYM(pp_merit), .kkt = DP_SYM(pp_kkt), .sens = DP_SYM(pp_sens), .env = DP_SYM(pp_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = pb.th, .auxb = pb.mask, .kappa = kappa, .ell = 1.0};
    double out[4] = {0, (zl[0] - o[0]) * s, (zl[1] - o[1]) * s, zl[2]};
    double ga[2 * NMAX], gb[2 * NMAX], dza[4 * NMAX], dzb[4 * NMAX];
    DP_SYM(ms_eval_sens)(&c, out, ga, gb, dza, dzb, NULL, NULL, 1, 1);
    DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
    DP_SYM(fold_poly)(&pb, gb, dzb, grad_b, dz_b);
    unscale_grad(grad_a, 2 * na, s); unscale_grad(grad_b, 2 * nb, s);
    return 0;
}

/* ms_result is packed doubles (checked at compile time in the contract header): it is the double[7] out. */
int DP_SYM(min_scaling_pp_call)(const DP_SYM(ms_args) *a) {
    return solve_pp(a->va, a->na, a->vb, a->nb, a->kappa, DP_PADDING_UNIFORM, a->warm, a->max_iter, a->tol,
                    (double *)a->out, a->grad_a, a->grad_b, a->dz_a, a->dz_b, a->dlam_a, a->dlam_b);
}
