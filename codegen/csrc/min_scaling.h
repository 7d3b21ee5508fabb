/* Minimum scaling factor α* between two convex shapes (paper problem 8) and its sensitivity (eqs. 11–13).
 * Declarations, structs, status codes and flags: <model>_contract.h, generated from codegen/contract.py.
 *
 * Polygons are (n, 2) row-major vertex arrays, 3 <= n <= DP_N_MAX, counter-clockwise or clockwise
 * (clockwise input is reordered internally; gradients come back in the caller's order). Ellipses are
 * (c_x, c_y, P_11, P_12, P_22) with F(z) = (z - c)^T P (z - c).
 *
 * out: a <model>_ms_result written as double[7] (alpha, z_x, z_y, lambda_A, iterations, kkt_residual, flags).
 * grad_a/grad_b: d(alpha)/d(theta) in the layout of the input (NULL to skip). dz_a/dz_b: dz/d(theta) as (2, n_theta)
 * row-major (NULL to skip). warm: (z_x, z_y, lambda_A) from a previous call, or NULL.
 * Return: DPCBF_OK; > 0 solver failure; DPCBF_BAD_KAPPA; DPCBF_SHAPE_A - code or DPCBF_SHAPE_B - code.
 * min_scaling_pp_batch: vertices of pair i at va + i*stride_a (stride in doubles); returns the failure count.
 * min_scaling_pp_kkt_sensitivity: the gradients from the KKT system (eqs. 11–13) at a given
 * zl = (z_x, z_y, λ) instead of the envelope form the solver returns: for tests.
 * check_polygon: validate a polygon as the solver does: 0 if valid, else a DPCBF_SHAPE code.
 */
#ifndef DPCBF_MIN_SCALING_H
#define DPCBF_MIN_SCALING_H

#include "common.h"

/* LogSumExp paddings of the polygon scaling function (codegen/polygon.py; dp3d_args.padding). */
#define DP_PADDING_UNIFORM 0  /* the paper's eq. 23 */
#define DP_PADDING_WEIGHTED 1 /* edge-length-weighted: w_i = l_i / sum l_j */

/* Internal to the library (dp3d.c): min_scaling_pp with a choice of padding. */
int DP_SYM(min_scaling_pp_padded)(const double *va, int na, const double *vb, int nb, double kappa,
                                  int padding, const double *warm, int max_iter, double tol, double *out,
                                  double *grad_a, double *grad_b, double *dz_a, double *dz_b);

#endif
