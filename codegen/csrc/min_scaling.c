/* Driver for the minimum scaling problem (paper eq. 8): safeguarded Newton on the KKT system (10a–e) with
 * the generated residual/Jacobian, a line search, early exit, warm start, and a globally convergent dual
 * fallback. See min_scaling.h for the interface and codegen/min_scaling.py for the symbolic side.
 *
 * Design (measured in tests and benchmarks, not assumed):
 *  - Cold start on the segment between the two centres: F_A − F_B is increasing along it, so a few
 *    regula falsi steps find a point with F_A = F_B (primal feasible for the equality form); λ from the
 *    least-squares fit of λ∇F_A + (1−λ)∇F_B = 0.
 *  - Newton step on (z, λ) by block elimination of N = [[M, c], [cᵀ, 0]] (eq. 12), M floored to be SPD.
 *  - Step acceptance: the full step if it halves the KKT residual (avoids the Maratos effect), otherwise
 *    backtracking on φ(z) = max(F_A, F_B), an exact penalty for the problem when λ ∈ [0, 1].
 *  - If Newton fails (warm start first retried cold), maximise the concave dual g(λ) = min_z λF_A+(1−λ)F_B
 *    by bracketing on g'(λ) = F_A − F_B with damped Newton inner solves, then polish with Newton.
 */
#include <math.h>
#include <string.h>

#include "common.h"
#include "min_scaling.h"
#include "shapes.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define NMAX DP_N_MAX
#define LAM_EPS 1e-12

typedef dp_cfun cfun;
#define finite_all dp_all_finite

typedef struct {
    cfun merit, kkt, sens, env;
    const double *tha, *auxa, *thb, *auxb;
    double kappa;
    double ell; /* length scale of the pair [m], for unit-consistent residuals */
    const double *prepa, *prepb; /* per-solve constants (half-planes, centroid), see poly_prep */
} Ctx;

typedef struct { double fa, fb, ga[2], gb[2], r[3], j[9]; } KktEval;

static void eval_merit(Ctx *c, const double *z, double *fa, double *fb) {
    const double *in[] = {z, c->prepa, c->prepb, &c->kappa};
    double *out[] = {fa, fb};
    DP_CALL(c->merit, in, out);
}

static void eval_kkt(Ctx *c, const double *z, double lam, KktEval *e) {
    const double *in[] = {z, &lam, c->prepa, c->prepb, &c->kappa};
    double *out[] = {e->r, e->j, &e->fa, &e->fb, e->ga, e->gb};
    DP_CALL(c->kkt, in, out);
}

static double kkt_norm(const Ctx *c, const KktEval *e) {
    return c->ell * hypot(e->r[0], e->r[1]) + fabs(e->r[2]);
}

static double clamp_lam(double l) { return l < LAM_EPS ? LAM_EPS : (l > 1 - LAM_EPS ? 1 - LAM_EPS : l); }

/* Inverse of the symmetric 2x2 block M (column-major j[0], j[1], j[3], j[4]) floored to be SPD. */
static void spd_inverse(const double *j, double ell, double gnorm, double inv[3]) {
    double a = j[0], b = 0.5 * (j[1] + j[3]), d = j[4];
    double mean = 0.5 * (a + d), rad = hypot(0.5 * (a - d), b);
    double lmax = mean + rad, lmin = mean - rad;
    /* curvature floor: relative to the largest eigenvalue and to |∇F|/ℓ, the curvature scale of the pair */
    double floor = 1e-10 * fabs(lmax) + 1e-9 * gnorm / ell + 1e-300;
    if (lmin < floor) { a += floor - lmin; d += floor - lmin; }
    double det = a * d - b * b;
    inv[0] = d / det; inv[1] = -b / det; inv[2] = a / det; /* [inv0 inv1; inv1 inv2] */
}

/* Newton step on (z, λ): N [dz; dλ] = −r. Returns dᵀ M d for the merit test. */
static double newton_step(const Ctx *c, const KktEval *e, double dz[2], double *dl) {
    double inv[3];
    spd_inverse(e->j, c->ell, hypot(e->ga[0], e->ga[1]) + hypot(e->gb[0], e->gb[1]), inv);
    const double r1[2] = {e->r[0], e->r[1]}, cc[2] = {e->j[6], e->j[7]};
    double y1[2] = {inv[0] * r1[0] + inv[1] * r1[1], inv[1] * r1[0] + inv[2] * r1[1]};
    double y2[2] = {inv[0] * cc[0] + inv[1] * cc[1], inv[1] * cc[0] + inv[2] * cc[1]};
    double s = cc[0] * y2[0] + cc[1] * y2[1];
    if (s > 1e-300) {
        *dl = (e->r[2] - (cc[0] * y1[0] + cc[1] * y1[1])) / s;
    } else {
        *dl = 0.0; /* ∇F_A = ∇F_B: no information on λ, minimise the Lagrangian */
    }
    dz[0] = -y1[0] - y2[0] * *dl;
    dz[1] = -y1[1] - y2[1] * *dl;
    double nz = hypot(dz[0], dz[1]);
    if (nz > c->ell) { /* nearly flat LSE regions give huge steps: never move farther than the pair scale */
        double f = c->ell / nz;
        dz[0] *= f; dz[1] *= f; *dl *= f;
    }
    double mdz0 = e->j[0] * dz[0] + e->j[3] * dz[1], mdz1 = e->j[1] * dz[0] + e->j[4] * dz[1];
    return dz[0] * mdz0 + dz[1] * mdz1;
}

static int converged(const Ctx *c, const KktEval *e, double lam, double tol) {
    double gscale = c->ell * (lam * hypot(e->ga[0], e->ga[1]) + (1 - lam) * hypot(e->gb[0], e->gb[1]));
    double fscale = fmax(1.0, fmax(fabs(e->fa), fabs(e->fb)));
    return c->ell * hypot(e->r[0], e->r[1]) <= tol * fmax(gscale, 1e-300) + 1e-300 &&
           fabs(e->r[2]) <= tol * fscale;
}

/* Safeguarded Newton from (z, lam). Returns status; iterations added to *iters. */
static int newton(Ctx *c, double z[2], double *lam, int max_iter, double tol, int *iters, KktEval *e) {
    eval_kkt(c, z, *lam, e);
    if (!finite_all(e->r, 3) || !finite_all(e->j, 9)) return DPCBF_NON_FINITE;
    for (int it = 0; it < max_iter; ++it) {
        if (converged(c, e, *lam, tol)) return DPCBF_OK;
        ++*iters;
        double dz[2], dl;
        double pred = newton_step(c, e, dz, &dl);
        if (!isfinite(dz[0]) || !isfinite(dz[1]) || !isfinite(dl)) return DPCBF_NON_FINITE;
        /* The Newton step is below roundoff: the residual is at its floating-point floor. Accept if that
         * floor is small (it is ~1e-13 for well-scaled input), otherwise report failure. */
        if (hypot(dz[0], dz[1]) <= 1e-14 * (fabs(z[0]) + fabs(z[1]) + c->ell) && fabs(dl) <= 1e-13)
            return kkt_norm(c, e) <= 1e-7 * fmax(1.0, fmax(e->fa, e->fb)) ? DPCBF_OK
                                                                          : DPCBF_LINE_SEARCH_FAILED;
        double phi0 = fmax(e->fa, e->fb), res0 = kkt_norm(c, e);
        /* full step, judged by the KKT residual or the merit */
        double zt[2] = {z[0] + dz[0], z[1] + dz[1]};
        double lt = clamp_lam(*lam + dl);
        KktEval et;
        eval_kkt(c, zt, lt, &et);
        int ok = finite_all(et.r, 3) && finite_all(et.j, 9) &&
                 (kkt_norm(c, &et) <= 0.5 * res0 || fmax(et.fa, et.fb) <= phi0 - 1e-4 * pred);
        if (!ok) {
            double t = 1.0;
            int found = 0;
            for (int ls = 0; ls < 50 && !found; ++ls) {
                t *= 0.5;
                zt[0] = z[0] + t * dz[0]; zt[1] = z[1] + t * dz[1];
                double fa, fb;
                eval_merit(c, zt, &fa, &fb);
                if (isfinite(fa) && isfinite(fb) && fmax(fa, fb) <= phi0 - 1e-4 * t * pred) found = 1;
            }
            if (!found) return DPCBF_LINE_SEARCH_FAILED;
            lt = clamp_lam(*lam + t * dl);
            eval_kkt(c, zt, lt, &et);
            if (!finite_all(et.r, 3) || !finite_all(et.j, 9)) return DPCBF_NON_FINITE;
        }
        z[0] = zt[0]; z[1] = zt[1]; *lam = lt; *e = et;
    }
    return converged(c, e, *lam, tol) ? DPCBF_OK : DPCBF_MAX_ITER;
}

/* Cold start: F_A = F_B on the segment between the centres, λ by least squares. */
static void cold_start(Ctx *c, const double ca[2], const double cb[2], double z[2], double *lam) {
    double d[2] = {cb[0] - ca[0], cb[1] - ca[1]};
    double s0 = 0.0, s1 = 1.0, fa, fb, p, p0, p1;
    eval_merit(c, ca, &fa, &fb); p0 = fa - fb;
    eval_merit(c, cb, &fa, &fb); p1 = fa - fb;
    double s = 0.5;
    if (!(p0 < 0)) s = 0.0;
    else if (!(p1 > 0)) s = 1.0;
    else {
        int side = 0;
        for (int it = 0; it < 30; ++it) { /* Illinois regula falsi on a monotone function */
            s = (s0 * p1 - s1 * p0) / (p1 - p0);
            if (!(s > s0 && s < s1)) s = 0.5 * (s0 + s1);
            double zz[2] = {ca[0] + s * d[0], ca[1] + s * d[1]};
            eval_merit(c, zz, &fa, &fb); p = fa - fb;
            if (!isfinite(p)) { s = 0.5 * (s0 + s1); break; }
            if (fabs(p) <= 1e-6 * fmax(1.0, fabs(fa)) || s1 - s0 < 1e-9) break;
            if (p < 0) { s0 = s; p0 = p; if (side == -1) p1 *= 0.5; side = -1; }
            else { s1 = s; p1 = p; if (side == 1) p0 *= 0.5; side = 1; }
        }
    }
    z[0] = ca[0] + s * d[0]; z[1] = ca[1] + s * d[1];
    KktEval e;
    eval_kkt(c, z, 0.5, &e);
    double cc[2] = {e.ga[0] - e.gb[0], e.ga[1] - e.gb[1]}, n2 = cc[0] * cc[0] + cc[1] * cc[1];
    *lam = n2 > 0 ? clamp_lam(-(e.gb[0] * cc[0] + e.gb[1] * cc[1]) / n2) : 0.5;
    if (*lam < 1e-3) *lam = 1e-3;
    if (*lam > 1 - 1e-3) *lam = 1 - 1e-3;
}

/* Minimise L_λ(z) = λF_A + (1−λ)F_B by damped Newton (strictly convex, smooth). */
static int inner_min(Ctx *c, double lam, double z[2], KktEval *e) {
    eval_kkt(c, z, lam, e);
    for (int it = 0; it < 60; ++it) {
        if (!finite_all(e->r, 3)) return 0;
        double g[2] = {e->r[0], e->r[1]};
        if (c->ell * hypot(g[0], g[1]) <= 1e-14 * fmax(1.0, fabs(lam * e->fa + (1 - lam) * e->fb))) return 1;
        double inv[3];
        spd_inverse(e->j, c->ell, hypot(e->ga[0], e->ga[1]) + hypot(e->gb[0], e->gb[1]), inv);
        double dz[2] = {-(inv[0] * g[0] + inv[1] * g[1]), -(inv[1] * g[0] + inv[2] * g[1])};
        double nz = hypot(dz[0], dz[1]);
        if (nz > c->ell) { dz[0] *= c->ell / nz; dz[1] *= c->ell / nz; }
        double l0 = lam * e->fa + (1 - lam) * e->fb, slope = g[0] * dz[0] + g[1] * dz[1];
        double t = 1.0, zt[2];
        int found = 0;
        for (int ls = 0; ls < 60; ++ls) {
            zt[0] = z[0] + t * dz[0]; zt[1] = z[1] + t * dz[1];
            double fa, fb;
            eval_merit(c, zt, &fa, &fb);
            double lt = lam * fa + (1 - lam) * fb;
            if (isfinite(lt) && lt <= l0 + 1e-4 * t * slope) { found = 1; break; }
            t *= 0.5;
        }
        if (!found) return 1; /* no further decrease possible in floating point */
        z[0] = zt[0]; z[1] = zt[1];
        eval_kkt(c, z, lam, e);
    }
    return 1;
}

/* Dual fallback: bracket the root of g'(λ) = F_A(z(λ)) − F_B(z(λ)), decreasing in λ. */
static int dual_solve(Ctx *c, const double ca[2], const double cb[2], double z[2], double *lam, int *flags) {
    KktEval e;
    double zl[2] = {cb[0], cb[1]}, zh[2] = {ca[0], ca[1]};
    double lo = 0.0, hi = 1.0;
    if (!inner_min(c, LAM_EPS, zl, &e)) return 0;
    double glo = e.fa - e.fb;
    if (glo <= 0) { z[0] = zl[0]; z[1] = zl[1]; *lam = LAM_EPS; *flags |= DPCBF_FLAG_BOUNDARY; return 1; }
    if (!inner_min(c, 1 - LAM_EPS, zh, &e)) return 0;
    double ghi = e.fa - e.fb;
    if (ghi >= 0) { z[0] = zh[0]; z[1] = zh[1]; *lam = 1 - LAM_EPS; *flags |= DPCBF_FLAG_BOUNDARY; return 1; }
    double zm[2] = {0.5 * (zl[0] + zh[0]), 0.5 * (zl[1] + zh[1])};
    for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
        double m = 0.5 * (lo + hi);
        if (!inner_min(c, m, zm, &e)) return 0;
        double gm = e.fa - e.fb;
        if (gm > 0) lo = m; else hi = m;
        if (fabs(gm) <= 1e-13 * fmax(1.0, fabs(e.fa))) { lo = hi = m; break; }
    }
    *lam = clamp_lam(0.5 * (lo + hi));
    z[0] = zm[0]; z[1] = zm[1];
    return 1;
}

/* Solve one pair given packed parameters. out: alpha, z0, z1, lam, iters, residual, flags. */
static int solve(Ctx *c, const double ca[2], const double cb[2], const double *warm, int max_iter, double tol,
                 double *out, KktEval *e) {
    double z[2], lam;
    int iters = 0, flags = 0, st = -1;
    if (warm && finite_all(warm, 3) && warm[2] > 0 && warm[2] < 1) {
        z[0] = warm[0]; z[1] = warm[1]; lam = warm[2];
        flags |= DPCBF_FLAG_WARM;
        st = newton(c, z, &lam, max_iter, tol, &iters, e);
        if (st != 0) flags |= DPCBF_FLAG_COLD_RESTART;
    }
    if (st != 0) {
        cold_start(c, ca, cb, z, &lam);
        st = newton(c, z, &lam, max_iter, tol, &iters, e);
    }
    if (st != 0) {
        flags |= DPCBF_FLAG_DUAL_FALLBACK;
        if (dual_solve(c, ca, cb, z, &lam, &flags)) {
            if (flags & DPCBF_FLAG_BOUNDARY) {
                eval_kkt(c, z, lam, e);
                st = 0;
            } else {
                st = newton(c, z, &lam, max_iter, tol, &iters, e);
            }
        }
    }
    out[0] = fmax(e->fa, e->fb);
    out[1] = z[0]; out[2] = z[1]; out[3] = lam;
    out[4] = iters; out[5] = kkt_norm(c, e); out[6] = flags;
    if (st == 0 && !(isfinite(out[0]) && isfinite(z[0]) && isfinite(z[1]))) st = DPCBF_NON_FINITE;
    return st;
}

static void eval_sens(Ctx *c, const double *out, double *ga, double *gb, double *dza, double *dzb,
                      int want_dz, int kkt_alpha) {
    double z[2] = {out[1], out[2]}, lam = out[3], dla[2 * NMAX + 5], dlb[2 * NMAX + 5];
    double ka[2 * NMAX + 5], kb[2 * NMAX + 5];
    const double *in[] = {z, &lam, c->tha, c->auxa, c->thb, c->auxb, &c->kappa};
    if (want_dz || kkt_alpha) {
        double *res[] = {kkt_alpha ? ga : ka, kkt_alpha ? gb : kb, dza, dzb, dla, dlb};
        DP_CALL(c->sens, in, res);
    }
    if (!kkt_alpha) {
        double *res[] = {ga, gb};
        DP_CALL(c->env, in, res);
    }
}

static const double ELL_AUX = 0.0;

static const double *local_warm(const double *warm, const double o[2], double buf[3]) {
    if (!warm) return NULL;
    buf[0] = warm[0] - o[0]; buf[1] = warm[1] - o[1]; buf[2] = warm[2];
    return buf;
}

static double pair_scale(const double *ca, const double *cb, double ra, double rb) {
    return hypot(cb[0] - ca[0], cb[1] - ca[1]) + ra + rb;
}

int DP_SYM(min_scaling_pp)(const double *va, int na, const double *vb, int nb, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b) {
    if (!(kappa > 0) || !isfinite(kappa)) return DPCBF_BAD_KAPPA;
    DP_SYM(poly) pa, pb;
    int code;
    if ((code = DP_SYM(prep_polygon)(va, na, &pa))) return -10 - code;
    if ((code = DP_SYM(prep_polygon)(vb, nb, &pb))) return -20 - code;
    double o[2] = {0.5 * (pa.center[0] + pb.center[0]), 0.5 * (pa.center[1] + pb.center[1])}, wb[3];
    DP_SYM(shift_poly)(&pa, o); DP_SYM(shift_poly)(&pb, o);
    double prepa[DP_NPREP], prepb[DP_NPREP];
    DP_SYM(poly_constants)(&pa, prepa); DP_SYM(poly_constants)(&pb, prepb);
    Ctx c = {.merit = DP_SYM(pp_merit), .kkt = DP_SYM(pp_kkt), .sens = DP_SYM(pp_sens), .env = DP_SYM(pp_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = pb.th, .auxb = pb.mask, .kappa = kappa,
             .ell = pair_scale(pa.center, pb.center, pa.radius, pb.radius), .prepa = prepa, .prepb = prepb};
    KktEval e;
    int st = solve(&c, pa.center, pb.center, local_warm(warm, o, wb), max_iter, tol, out, &e);
    if (st == 0 && (grad_a || grad_b || dz_a || dz_b)) {
        double ga[2 * NMAX], gb[2 * NMAX], dza[4 * NMAX], dzb[4 * NMAX];
        eval_sens(&c, out, ga, gb, dza, dzb, dz_a || dz_b, 0);
        DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
        DP_SYM(fold_poly)(&pb, gb, dzb, grad_b, dz_b);
    }
    out[1] += o[0]; out[2] += o[1];
    return st;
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
    memcpy(eb, ell_b, sizeof eb); eb[0] -= o[0]; eb[1] -= o[1]; cb[0] -= o[0]; cb[1] -= o[1];
    double prepa[DP_NPREP];
    DP_SYM(poly_constants)(&pa, prepa);
    Ctx c = {.merit = DP_SYM(pe_merit), .kkt = DP_SYM(pe_kkt), .sens = DP_SYM(pe_sens), .env = DP_SYM(pe_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = eb, .auxb = &ELL_AUX, .kappa = kappa,
             .ell = pair_scale(pa.center, cb, pa.radius, rb), .prepa = prepa, .prepb = eb};
    KktEval e;
    int st = solve(&c, pa.center, cb, local_warm(warm, o, wb), max_iter, tol, out, &e);
    if (st == 0 && (grad_a || grad_b || dz_a || dz_b)) {
        double ga[2 * NMAX], gb[5], dza[4 * NMAX], dzb[10];
        eval_sens(&c, out, ga, gb, dza, dzb, dz_a || dz_b, 0);
        DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
        for (int k = 0; k < 5; ++k) {
            if (grad_b) grad_b[k] = gb[k];
            if (dz_b) { dz_b[k] = dzb[2 * k]; dz_b[5 + k] = dzb[2 * k + 1]; }
        }
    }
    out[1] += o[0]; out[2] += o[1];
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
    memcpy(ea, ell_a, sizeof ea); memcpy(eb, ell_b, sizeof eb);
    ea[0] -= o[0]; ea[1] -= o[1]; eb[0] -= o[0]; eb[1] -= o[1];
    ca[0] -= o[0]; ca[1] -= o[1]; cb[0] -= o[0]; cb[1] -= o[1];
    Ctx c = {.merit = DP_SYM(ee_merit), .kkt = DP_SYM(ee_kkt), .sens = DP_SYM(ee_sens), .env = DP_SYM(ee_envelope),
             .tha = ea, .auxa = &ELL_AUX, .thb = eb, .auxb = &ELL_AUX, .kappa = kappa,
             .ell = pair_scale(ca, cb, ra, rb), .prepa = ea, .prepb = eb};
    KktEval e;
    int st = solve(&c, ca, cb, local_warm(warm, o, wb), max_iter, tol, out, &e);
    if (st == 0 && (grad_a || grad_b || dz_a || dz_b)) {
        double ga[5], gb[5], dza[10], dzb[10];
        eval_sens(&c, out, ga, gb, dza, dzb, dz_a || dz_b, 0);
        for (int k = 0; k < 5; ++k) {
            if (grad_a) grad_a[k] = ga[k];
            if (grad_b) grad_b[k] = gb[k];
            if (dz_a) { dz_a[k] = dza[2 * k]; dz_a[5 + k] = dza[2 * k + 1]; }
            if (dz_b) { dz_b[k] = dzb[2 * k]; dz_b[5 + k] = dzb[2 * k + 1]; }
        }
    }
    out[1] += o[0]; out[2] += o[1];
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
    Ctx c = {.merit = DP_SYM(pp_merit), .kkt = DP_SYM(pp_kkt), .sens = DP_SYM(pp_sens), .env = DP_SYM(pp_envelope),
             .tha = pa.th, .auxa = pa.mask, .thb = pb.th, .auxb = pb.mask, .kappa = kappa, .ell = 1.0};
    double out[4] = {0, zl[0] - o[0], zl[1] - o[1], zl[2]};
    double ga[2 * NMAX], gb[2 * NMAX], dza[4 * NMAX], dzb[4 * NMAX];
    eval_sens(&c, out, ga, gb, dza, dzb, 1, 1);
    DP_SYM(fold_poly)(&pa, ga, dza, grad_a, dz_a);
    DP_SYM(fold_poly)(&pb, gb, dzb, grad_b, dz_b);
    return 0;
}

/* ms_result is packed doubles (checked at compile time in the contract header): it is the double[7] out. */
int DP_SYM(min_scaling_pp_call)(const DP_SYM(ms_args) *a) {
    return DP_SYM(min_scaling_pp)(a->va, a->na, a->vb, a->nb, a->kappa, a->warm, a->max_iter, a->tol,
                                  (double *)a->out, a->grad_a, a->grad_b, a->dz_a, a->dz_b);
}
