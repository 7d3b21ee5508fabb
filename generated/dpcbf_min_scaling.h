/* Minimum scaling factor α* between two convex shapes (paper problem 8) and its sensitivity (eqs. 11–13).
 *
 * Polygons are (n, 2) row-major vertex arrays, 3 <= n <= DPCBF_N_MAX, counter-clockwise or clockwise
 * (clockwise input is reordered internally; gradients come back in the caller's order). Ellipses are
 * (c_x, c_y, P_11, P_12, P_22) with F(z) = (z - c)^T P (z - c).
 *
 * out (7 doubles): alpha, z_x, z_y, lambda_A, iterations, kkt_residual, flags.
 * grad_a/grad_b: d(alpha)/d(theta) in the layout of the input (NULL to skip). dz_a/dz_b: dz/d(theta) as (2, n_theta)
 * row-major (NULL to skip). warm: (z_x, z_y, lambda_A) from a previous call, or NULL.
 * Return: 0 converged; > 0 solver failure (see codes); < 0 invalid input: -10-code for A, -20-code for B.
 */
#ifndef DPCBF_MIN_SCALING_H
#define DPCBF_MIN_SCALING_H

#define DPCBF_MS_OK 0
#define DPCBF_MS_MAX_ITER 1
#define DPCBF_MS_LINE_SEARCH 2
#define DPCBF_MS_NONFINITE 3
#define DPCBF_MS_WORKSPACE 4
#define DPCBF_MS_BAD_KAPPA (-1)

/* Shape input codes (combined as -10-code for A, -20-code for B). */
#define DPCBF_SHAPE_TOO_FEW 1
#define DPCBF_SHAPE_TOO_MANY 2
#define DPCBF_SHAPE_NONFINITE 3
#define DPCBF_SHAPE_DEGENERATE 4
#define DPCBF_SHAPE_NONCONVEX 5
#define DPCBF_SHAPE_NOT_PD 6

/* flags bits */
#define DPCBF_FLAG_WARM 1
#define DPCBF_FLAG_COLD_RESTART 2
#define DPCBF_FLAG_DUAL_FALLBACK 4
#define DPCBF_FLAG_BOUNDARY 8

int dpcbf_min_scaling_pp(const double *va, int na, const double *vb, int nb, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b);
int dpcbf_min_scaling_pe(const double *va, int na, const double *ell_b, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b);
int dpcbf_min_scaling_ee(const double *ell_a, const double *ell_b, double kappa,
                           const double *warm, int max_iter, double tol, double *out,
                           double *grad_a, double *grad_b, double *dz_a, double *dz_b);
/* The same as min_scaling_pp with all arguments in one struct: one pointer to marshal from Python. */
typedef struct {
    const double *va, *vb, *warm;
    double *out, *grad_a, *grad_b, *dz_a, *dz_b;
    double kappa, tol;
    int na, nb, max_iter;
} dpcbf_ms_args;
int dpcbf_min_scaling_pp_call(const dpcbf_ms_args *a);
int dpcbf_ms_args_size(void);

/* Many polygon pairs in one call: vertices of pair i at va + i*stride_a (stride in doubles). */
int dpcbf_min_scaling_pp_batch(int n_pairs, const double *va, const int *na, int stride_a,
                                 const double *vb, const int *nb, int stride_b, double kappa,
                                 int max_iter, double tol, double *out, int *status,
                                 double *grad_a, double *grad_b);
/* The gradients main entry points return come from the envelope form λ ∂F_A/∂θ + (1 − λ) ∂F_B/∂θ.
 * This evaluates the KKT-system form instead (eqs. 11–13) at a given zl = (z_x, z_y, λ): for tests. */
int dpcbf_min_scaling_pp_kkt_sensitivity(const double *va, int na, const double *vb, int nb, double kappa,
                                           const double *zl, double *grad_a, double *grad_b,
                                           double *dz_a, double *dz_b);
/* Validate a polygon as the solver does: 0 if valid, else a SHAPE code. */
int dpcbf_check_polygon(const double *v, int n);

#endif
