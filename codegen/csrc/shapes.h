/* Shape preparation shared by the minimum scaling entry points (internal to the library). */
#ifndef DPCBF_SHAPES_H
#define DPCBF_SHAPES_H

#include "common.h"


/* A validated polygon, CCW, padded to N_MAX vertices by repeating its last one. */
typedef struct {
    double th[2 * DP_N_MAX], mask[DP_N_MAX], center[2], radius;
    int n, ord[DP_N_MAX]; /* ord[p]: caller's index of padded CCW vertex p (p < n) */
} DP_SYM(poly);

/* Per-solve constants P = (a_x, a_y, c, mask) of a polygon (generated poly_prep). */
#define DP_NPREP (3 * DP_N_MAX + 2)
/* ... and with the weighted padding's ln w_i appended (generated wpoly_prep). */
#define DP_NPREP_W (4 * DP_N_MAX + 2)

int DP_SYM(prep_polygon)(const double *v, int n, DP_SYM(poly) *p);
int DP_SYM(prep_ellipse)(const double *e, double center[2], double *radius);
void DP_SYM(shift_poly)(DP_SYM(poly) *p, const double o[2]);
void DP_SYM(poly_constants)(const DP_SYM(poly) *p, int weighted, double *prep);
void DP_SYM(fold_poly)(const DP_SYM(poly) *p, const double *g_pad, const double *dz_pad, double *grad,
                       double *dz);

#endif
