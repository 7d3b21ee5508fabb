/* Solver core of the minimum scaling problem (paper eq. 8): safeguarded Newton on the KKT system (10a–e) with
 * the generated residual/Jacobian, warm and cold starts and a globally convergent dual fallback. Entry points
 * and the pair normalisation: min_scaling.c; the symbolic side: codegen/min_scaling.py.
 *
 * Design (measured in tests and benchmarks, not assumed):
 *  - Cold start of two polygons at the exact hard-max (κ → ∞) solution and its LP multiplier (ms_start.c):
 *    the smooth optimum is within O(1/κ) of it (issue 12: started elsewhere, Newton saw a piecewise-linear
 *    LSE, λ ran to a bound and ~1 % of pairs needed the dual fallback). If that fails (flag SEGMENT_RESTART),
 *    and for ellipses: regula falsi for F_A = F_B on the segment between the centres, λ by least squares.
 *  - A warm start is abandoned at its first damped step (outside the basin) for the cold start.
 *  - Newton step on (z, λ) by block elimination of N = [[M, c], [cᵀ, 0]] (eq. 12), M floored to be SPD;
 *    the full step if it halves the KKT residual (no Maratos effect), else backtracking on the exact
 *    penalty φ(z) = max(F_A, F_B), then λ from the full step or least squares if either lowers the residual.
 *  - Converged: the scaled KKT residual meets tol, or the Newton step shows α accurate to tol·max(1, α)
 *    (step_converged); anything else is not converged, never accepted at a loose floor.
 *  - Pairs with a saturated LSE (κα ≫ 1) on the segment start: continuation in κ.
 *  - Last resort: λ at a bound (dual_boundary), else maximise the concave dual g(λ) = min_z λF_A + (1−λ)F_B
 *    by bracketing g'(λ) = F_A − F_B, then polish with Newton (fraction-to-the-boundary steps for λ).
 */
#include <math.h>
#include <string.h>

#include "ms_core.h"

#define LAM_EPS 1e-12
#define LAM_COLD 1e-6 /* cold-start λ stays this far from its bounds */
#define WARM_ITER 8   /* Newton steps from a warm start before the cold restart (from the hard-max start) */
#define finite_all dp_all_finite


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

/* λ minimising |λ∇F_A + (1 − λ)∇F_B| (eq. 10b in the least-squares sense), inside the cold-start bounds. */
static double ls_multiplier(const KktEval *e) {
    double cc[2] = {e->ga[0] - e->gb[0], e->ga[1] - e->gb[1]}, n2 = cc[0] * cc[0] + cc[1] * cc[1];
    double l = n2 > 0 ? -(e->gb[0] * cc[0] + e->gb[1] * cc[1]) / n2 : 0.5;
    return l < LAM_COLD ? LAM_COLD : (l > 1 - LAM_COLD ? 1 - LAM_COLD : l);
}

/* kkt_norm at the same z with multiplier l instead of the one e was evaluated with. */
static double lam_residual(const Ctx *c, const KktEval *e, double l) {
    return c->ell * hypot(e->gb[0] + l * (e->ga[0] - e->gb[0]), e->gb[1] + l * (e->ga[1] - e->gb[1])) +
           fabs(e->fa - e->fb);
}

/* Accuracy from the Newton step (dz, dλ) at a point near the optimum. Newton converges quadratically there,
 * so the distance to the KKT point is the step up to second order, and the error of α = max(F_A, F_B)(z)
 * is at most |F_A − F_B| + max(|∇F_A·dz|, |∇F_B·dz|) to first order. Both terms are dimensionless and
 * invariant under a common translation, scaling and rotation of the pair (and under any affine map of z):
 * unlike the gradient residual they do not grow with the anisotropy or the distance of the shapes.
 * Converged: that α error ≤ tol·max(1, α), and z and λ (which the gradients use) move by at most √tol
 * (z relative to the pair's length scale ℓ): the gradients are then accurate to about √tol relative. √tol,
 * not tol: the λ and z steps at the floating-point floor are roundoff of the huge gradients of thin shapes. */
static int step_converged(const Ctx *c, const KktEval *e, const double dz[2], double dl, double tol) {
    double phi = fmax(e->fa, e->fb);
    double da = fabs(e->fa - e->fb) + fmax(fabs(e->ga[0] * dz[0] + e->ga[1] * dz[1]),
                                           fabs(e->gb[0] * dz[0] + e->gb[1] * dz[1]));
    double small = sqrt(tol);
    return da <= tol * fmax(1.0, fabs(phi)) && fabs(dl) <= small && hypot(dz[0], dz[1]) <= small * c->ell;
}

/* Accept a full Newton step and re-evaluate the KKT terms there. */
static void take_step(Ctx *c, double z[2], double *lam, const double dz[2], double dl, KktEval *e) {
    z[0] += dz[0]; z[1] += dz[1]; *lam = clamp_lam(*lam + dl);
    eval_kkt(c, z, *lam, e);
}

/* Safeguarded Newton from (z, lam). Returns status; iterations added to *iters. mode bits: 1 the
 * fraction-to-the-boundary rule for λ (below), 2 a warm start: give up at the first step that needs the
 * line search (issue 12: the start is then outside Newton's basin, and the hard-max cold start is cheaper
 * than globalising from there: 8 of 10^4 warm starts at κ ≤ 3000 took 50–90 µs before). */
static int newton(Ctx *c, double z[2], double *lam, int max_iter, double tol, int *iters, KktEval *e, int mode) {
    eval_kkt(c, z, *lam, e);
    if (!finite_all(e->r, 3) || !finite_all(e->j, 9)) return DPCBF_NON_FINITE;
    for (int it = 0, at_bound = 0; it < max_iter; ++it) {
        if (converged(c, e, *lam, tol)) return DPCBF_OK;
        /* λ pinned at its clamp: the optimum is at a bound (dual_boundary) or the multiplier is lost */
        at_bound = (*lam <= 2 * LAM_EPS || *lam >= 1 - 2 * LAM_EPS) ? at_bound + 1 : 0;
        if (at_bound > 3 && !(mode & 1)) return DPCBF_LINE_SEARCH_FAILED;
        ++*iters;
        double dz[2], dl;
        double pred = newton_step(c, e, dz, &dl);
        if (!isfinite(dz[0]) || !isfinite(dz[1]) || !isfinite(dl)) return DPCBF_NON_FINITE;
        /* mode 1 (the polish after the dual fallback, whose λ is accurate): a step that would throw λ out of
         * (0, 1) (clamped, the multiplier is lost for good) is shortened to go half way to the bound. */
        if ((mode & 1) && (*lam + dl >= 1.0 || *lam + dl <= 0.0)) {
            double f = 0.5 * (dl > 0 ? 1.0 - *lam : *lam) / fabs(dl);
            dz[0] *= f; dz[1] *= f; dl *= f; pred *= f * f;
        }
        /* The residual test can be out of reach in floating point (thin or far shapes: a gradient of 1e4
         * changes by 1e-7 when z moves by one ulp). The Newton step itself bounds the error then. */
        if (step_converged(c, e, dz, dl, tol)) {
            take_step(c, z, lam, dz, dl, e);
            return finite_all(e->r, 3) ? DPCBF_OK : DPCBF_NON_FINITE;
        }
        /* The Newton step is below roundoff and does not meet the accuracy: report failure, never guess. */
        if (hypot(dz[0], dz[1]) <= 1e-14 * (fabs(z[0]) + fabs(z[1]) + c->ell) && fabs(dl) <= 1e-13)
            return DPCBF_LINE_SEARCH_FAILED;
        double phi0 = fmax(e->fa, e->fb), res0 = kkt_norm(c, e);
        /* full step, judged by the KKT residual or the merit */
        double zt[2] = {z[0] + dz[0], z[1] + dz[1]};
        double lt = clamp_lam(*lam + dl);
        KktEval et;
        eval_kkt(c, zt, lt, &et);
        int ok = finite_all(et.r, 3) && finite_all(et.j, 9) &&
                 (kkt_norm(c, &et) <= 0.5 * res0 || fmax(et.fa, et.fb) <= phi0 - 1e-4 * pred);
        if (!ok && (mode & 2)) return DPCBF_LINE_SEARCH_FAILED; /* a warm start outside the basin */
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
            /* A damped step moves λ by t·dλ only, and λ then lags z for many iterations (thin shapes, λ near
             * a bound); the merit does not depend on λ. So also consider the full λ step and the least-squares
             * multiplier at the new z (first-order accurate) and keep the λ of the lowest KKT residual. The
             * residual is affine in λ at fixed z (r₁ = ∇F_B + λ(∇F_A − ∇F_B), r₂ = F_A − F_B), so the choice
             * needs no evaluation; only the Jacobian is re-evaluated, if λ changes. */
            double cand[2] = {clamp_lam(*lam + dl), ls_multiplier(&et)}, best = lt;
            double rbest = lam_residual(c, &et, lt);
            for (int k = 0; k < 2; ++k) {
                if (k == 1 && !(cand[1] > 1e-3 && cand[1] < 1 - 1e-3)) continue;
                double rk = lam_residual(c, &et, cand[k]);
                if (rk < rbest) { rbest = rk; best = cand[k]; }
            }
            if (best != lt) {
                KktEval el;
                eval_kkt(c, zt, best, &el);
                if (finite_all(el.r, 3) && finite_all(el.j, 9) && kkt_norm(c, &el) < kkt_norm(c, &et)) {
                    lt = best; et = el;
                }
            }
        }
        z[0] = zt[0]; z[1] = zt[1]; *lam = lt; *e = et;
    }
    return converged(c, e, *lam, tol) ? DPCBF_OK : DPCBF_MAX_ITER;
}

/* Cold start: F_A = F_B on the segment between the centres, λ by least squares; returns max(F_A, F_B) there
 * (≥ α*). */
static double cold_start(Ctx *c, const double ca[2], const double cb[2], double z[2], double *lam) {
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
    *lam = ls_multiplier(&e);
    return fmax(e.fa, e.fb);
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

/* Is the optimum at a bound of λ? It is when one shape's own LSE minimiser lies inside the other's level set
 * (possible because F(c) = ln N/κ > 0, unlike Definition 3; small κα*, overlapping): then λ* ∈ {0, 1}, the
 * KKT form with both constraints active (Lemma 2) does not hold and Newton cannot converge. Two inner
 * minimisations (the ends of the dual below); 1 with (z, λ) at the bound. */
static int dual_boundary(Ctx *c, const double ca[2], const double cb[2], double z[2], double *lam) {
    KktEval e;
    double zl[2] = {cb[0], cb[1]}, zh[2] = {ca[0], ca[1]};
    if (inner_min(c, LAM_EPS, zl, &e) && e.fa - e.fb <= 0) {
        z[0] = zl[0]; z[1] = zl[1]; *lam = LAM_EPS;
        return 1;
    }
    if (inner_min(c, 1 - LAM_EPS, zh, &e) && e.fa - e.fb >= 0) {
        z[0] = zh[0]; z[1] = zh[1]; *lam = 1 - LAM_EPS;
        return 1;
    }
    return 0;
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

/* Continuation in κ for saturated LogSumExp functions.
 *
 * α* is invariant under a common translation and scaling of the pair (F(s z + t; s θ + t) = F(z; θ)), so
 * distance and size by themselves do not change the problem; what does is κα: the LSE smooths max_i s_i
 * over a width 1/κ in α, i.e. a fraction 1/(κα) of the pair's scale in z. Two shapes 1e6 sizes apart at
 * κ = 1e4 have κα ≈ 1e10: F is piecewise linear to machine precision away from its kinks (its Hessian
 * underflows to 0) and Newton from a cold start sees no curvature. So when κ·α₀ (α₀ = max(F_A, F_B) at the
 * cold start, ≥ α*) exceeds KA_SMOOTH, solve first at κ₁ = KA_SMOOTH/α₀, where F is smooth on the pair's
 * scale, then raise κ by KA_STEP per stage from the previous solution: z*(κ) moves by O(1/κ) per stage,
 * inside the next stage's Newton basin. Pairs with κ·α₀ ≤ KA_SMOOTH (every pair of the benchmarks) skip it. */
#define KA_SMOOTH 5e3
#define KA_STEP 10.0
static void continuation(Ctx *c, const double ca[2], const double cb[2], double alpha0, double z[2],
                         double *lam, int max_iter, double tol, int *iters, KktEval *e) {
    double kappa = c->kappa;
    if (!(kappa * alpha0 > KA_SMOOTH) || !isfinite(alpha0)) return;
    c->kappa = KA_SMOOTH / alpha0;
    cold_start(c, ca, cb, z, lam);
    while (c->kappa < kappa) {
        double zs[2] = {z[0], z[1]}, ls = *lam;
        if (newton(c, z, lam, max_iter, fmax(tol, 1e-8), iters, e, 0) == DPCBF_NON_FINITE) {
            z[0] = zs[0]; z[1] = zs[1]; *lam = ls; /* keep the last finite stage */
        }
        c->kappa = fmin(kappa, c->kappa * KA_STEP);
    }
    c->kappa = kappa;
}

/* Solve one pair given packed parameters. out: alpha, z0, z1, lam, iters, residual, flags. */
int DP_SYM(ms_solve)(Ctx *c, const double ca[2], const double cb[2], const double *warm, int max_iter, double tol,
                        double *out, KktEval *e) {
    double z[2], lam;
    int iters = 0, flags = 0, st = -1;
    if (warm && finite_all(warm, 3) && warm[2] > 0 && warm[2] < 1) {
        z[0] = warm[0]; z[1] = warm[1]; lam = warm[2];
        flags |= DPCBF_FLAG_WARM;
        /* A warm start outside Newton's basin (a move of many 1/κ widths at large κ) wanders like a bad cold
         * start (issue 12: up to 50 steps with long line searches, 0.6 ms): at its first damped step (mode 2)
         * or past WARM_ITER steps, the hard-max cold start is the better bet. */
        st = newton(c, z, &lam, max_iter < WARM_ITER ? max_iter : WARM_ITER, tol, &iters, e, 2);
        if (st != 0) flags |= DPCBF_FLAG_COLD_RESTART;
    }
    if (st != 0 && c->polygons && DP_SYM(ms_lp_start)(c, z, &lam, LAM_COLD)) {
        st = newton(c, z, &lam, max_iter, tol, &iters, e, 0);
        if (st != 0 && dual_boundary(c, ca, cb, z, &lam)) { /* the dual's first test, before any restart */
            flags |= DPCBF_FLAG_DUAL_FALLBACK | DPCBF_FLAG_BOUNDARY;
            eval_kkt(c, z, lam, e);
            st = 0;
        }
        if (st != 0) flags |= DPCBF_FLAG_SEGMENT_RESTART;
    }
    if (st != 0) {
        double alpha0 = cold_start(c, ca, cb, z, &lam);
        continuation(c, ca, cb, alpha0, z, &lam, max_iter, tol, &iters, e);
        st = newton(c, z, &lam, max_iter, tol, &iters, e, 0);
    }
    if (st != 0) {
        flags |= DPCBF_FLAG_DUAL_FALLBACK;
        if (dual_solve(c, ca, cb, z, &lam, &flags)) {
            if (flags & DPCBF_FLAG_BOUNDARY) {
                eval_kkt(c, z, lam, e);
                st = 0;
            } else {
                st = newton(c, z, &lam, max_iter, tol, &iters, e, 1);
            }
        }
    }
    out[0] = fmax(e->fa, e->fb);
    out[1] = z[0]; out[2] = z[1]; out[3] = lam;
    out[4] = iters; out[5] = kkt_norm(c, e); out[6] = flags;
    if (st == 0 && !(isfinite(out[0]) && isfinite(z[0]) && isfinite(z[1]))) st = DPCBF_NON_FINITE;
    return st;
}

void DP_SYM(ms_eval_sens)(Ctx *c, const double *out, double *ga, double *gb, double *dza, double *dzb,
                             double *dla_out, double *dlb_out, int want_dz, int kkt_alpha) {
    double z[2] = {out[1], out[2]}, lam = out[3], dla_buf[2 * NMAX + 5], dlb_buf[2 * NMAX + 5];
    double *dla = dla_out ? dla_out : dla_buf, *dlb = dlb_out ? dlb_out : dlb_buf;
    double ka[2 * NMAX + 5], kb[2 * NMAX + 5];
    const double *in[] = {z, &lam, c->tha, c->auxa, c->thb, c->auxb, &c->kappa};
    if (want_dz || kkt_alpha) {
        double *res[] = {kkt_alpha ? ga : ka, kkt_alpha ? gb : kb, dza, dzb, dla, dlb};
        DP_CALL(c->sens, in, res);
    }
    if (!kkt_alpha && c->polygons && !c->weighted) {
        DP_SYM(ms_poly_envelope)(c->tha, c->prepa, z, c->kappa, lam, ga);
        DP_SYM(ms_poly_envelope)(c->thb, c->prepb, z, c->kappa, 1 - lam, gb);
    } else if (!kkt_alpha) {
        double *res[] = {ga, gb};
        DP_CALL(c->env, in, res);
    }
}
