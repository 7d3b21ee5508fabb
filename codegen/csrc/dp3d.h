/* 3D directional projection CBF pipeline in one call (paper eqs. 32-36, 46): projection of two convex
 * polyhedra along the relative velocity, their 2D hulls, alpha* of the hulls and its gradient with respect to
 * both bodies' states. Hand-written driver over the generated <model>_proj3d and <model>_min_scaling_pp.
 *
 * Inputs (world frame W, SI units):
 *   qa, qb       body-frame vertices relative to each centroid, (ka, 3) / (kb, 3) row-major [m],
 *                4 <= k <= @MODEL_UPPER@_K_MAX
 *   ra, rb       centroid positions (3) [m]
 *   rot_a, rot_b orientations W_R_body, (3, 3) row-major
 *   v_rel        v_B - v_A (3) [m/s], nonzero (the caller applies its speed floor)
 *   kappa, warm (z_x, z_y, lambda_A or NULL), max_iter, tol: as for <model>_min_scaling_pp; warm may
 *                alias out + 1 (the previous solution): out is written only after the solve
 *   hull_tol     relative tolerance of <model>_hull2d (e.g. @MODEL_UPPER@_HULL2D_REL_TOL)
 * Outputs:
 *   out  (9)     alpha, z_x, z_y, lambda_A, iterations, kkt_residual, flags, n_hull_a, n_hull_b
 *                (z in the projection plane coordinates of W_R_P(v_rel))
 *   grad (18)    d alpha / d (r_a, omega_a, v_a, r_b, omega_b, v_b), each (3); omega is a world-frame rotation
 *                perturbation R <- exp([omega]x) R. Computed with the hulls held fixed. NULL to skip.
 *   hull_a, hull_b  hull vertex indices into qa / qb, CCW (ka / kb ints), or NULL
 * Return: 0 ok; > 0 solver status, -1 bad kappa, <= -10 solver shape code (see min_scaling.h); or one of: */
#ifndef @MODEL_UPPER@_DP3D_H
#define @MODEL_UPPER@_DP3D_H

#define @MODEL_UPPER@_DP3D_BAD_COUNT (-2)     /* ka or kb outside [4, K_MAX] */
#define @MODEL_UPPER@_DP3D_NONFINITE (-3)     /* NaN/inf in the poses or v_rel, or v_rel = 0 */
#define @MODEL_UPPER@_DP3D_HULL_DEGENERATE (-4) /* a projected hull has < 3 vertices */
#define @MODEL_UPPER@_DP3D_HULL_TOO_MANY (-5)   /* a projected hull has more than N_MAX vertices */
#define @MODEL_UPPER@_DP3D_MISSING (-6)       /* <model>_proj3d was not generated */
#define @MODEL_UPPER@_DP3D_WORKSPACE (-7)     /* generated work sizes exceed the compiled buffers */

int @MODEL@_dp3d_alpha(const double *qa, int ka, const double *ra, const double *rot_a,
                       const double *qb, int kb, const double *rb, const double *rot_b,
                       const double *v_rel, double kappa, const double *warm, int max_iter, double tol,
                       double hull_tol, double *out, double *grad, int *hull_a, int *hull_b);

/* The same call with every argument in one struct: one pointer to marshal from ctypes instead of 18.
 * state (27) = r_a (3), rot_a (9, row-major), r_b (3), rot_b (9, row-major), v_rel (3). */
typedef struct {
    const double *qa, *qb, *state, *warm;
    double *out, *grad;
    int *hull_a, *hull_b;
    double kappa, tol, hull_tol;
    int ka, kb, max_iter;
} @MODEL@_dp3d_args;

int @MODEL@_dp3d_call(const @MODEL@_dp3d_args *a);
/* sizeof(@MODEL@_dp3d_args): lets a foreign-function caller check its mirror of the struct. */
int @MODEL@_dp3d_args_size(void);

#endif
