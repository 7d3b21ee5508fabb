/* Private interface between the two halves of the alpha* driver: the solver core (ms_newton.c: Newton,
 * cold start, kappa continuation, dual fallback, sensitivity evaluation) and the entry points with the pair
 * normalisation (min_scaling.c). Not part of the contract: hidden in the library. */
#ifndef DPCBF_MS_CORE_H
#define DPCBF_MS_CORE_H

#include "common.h"

#define NMAX DP_N_MAX

typedef dp_cfun cfun;

typedef struct {
    cfun merit, kkt, sens, env;
    const double *tha, *auxa, *thb, *auxb;
    double kappa;
    double ell; /* length scale of the pair [m], for unit-consistent residuals */
    const double *prepa, *prepb; /* per-solve constants (half-planes, centroid), see poly_prep */
    int polygons; /* both shapes are polygons (tha/thb padded vertices): the hard-max cold start applies */
    int weighted; /* edge-length-weighted padding: the generated envelope, not ms_poly_envelope (uniform LSE) */
} Ctx;

typedef struct { double fa, fb, ga[2], gb[2], r[3], j[9]; } KktEval;

/* Solve one pair given packed parameters (normalised frame). out: alpha, z0, z1, lam, iters, residual,
 * flags. Returns 0 or a positive DPCBF_* solver status. */
int DP_SYM(ms_solve)(Ctx *c, const double ca[2], const double cb[2], const double *warm, int max_iter,
                     double tol, double *out, KktEval *e);
/* Gradients of alpha* at a solution out: envelope form (kkt_alpha 0) or eq. 11; dz* / dtheta and
 * dlambda / dtheta (eq. 12) if want_dz (dla/dlb: NULL to drop dlambda). */
void DP_SYM(ms_eval_sens)(Ctx *c, const double *out, double *ga, double *gb, double *dza, double *dzb,
                          double *dla, double *dlb, int want_dz, int kkt_alpha);

/* Cold start of a polygon pair at the hard-max (κ → ∞) solution, λ in [lam_min, 1 − lam_min] (ms_start.c).
 * Returns 1, or 0 if it does not apply (coinciding centres, non-finite data). */
int DP_SYM(ms_lp_start)(const Ctx *c, double z[2], double *lam, double lam_min);

/* weight · ∂F/∂θ of a polygon (padded vertices th, prepared constants prep) at z, in the padded layout
 * (entries of the repeated last vertex zero): the envelope gradient written out (ms_envelope.c). */
void DP_SYM(ms_poly_envelope)(const double *th, const double *prep, const double z[2], double kappa,
                              double weight, double *g_pad);

#endif /* DPCBF_MS_CORE_H */
