/* Shape preparation shared by the minimum scaling entry points (internal to the library). */
#ifndef DPCBF_SHAPES_H
#define DPCBF_SHAPES_H

#include "dpcbf_config.h"

/* A validated polygon, CCW, padded to N_MAX vertices by repeating its last one. */
typedef struct {
    double th[2 * DPCBF_N_MAX], mask[DPCBF_N_MAX], center[2], radius;
    int n, ord[DPCBF_N_MAX]; /* ord[p]: caller's index of padded CCW vertex p (p < n) */
} dpcbf_poly;

/* Per-solve constants P = (a_x, a_y, c, mask) of a polygon (generated poly_prep). */
#define DPCBF_NPREP (3 * DPCBF_N_MAX + 2)

int dpcbf_prep_polygon(const double *v, int n, dpcbf_poly *p);
int dpcbf_prep_ellipse(const double *e, double center[2], double *radius);
void dpcbf_shift_poly(dpcbf_poly *p, const double o[2]);
void dpcbf_poly_constants(const dpcbf_poly *p, double *prep);
void dpcbf_fold_poly(const dpcbf_poly *p, const double *g_pad, const double *dz_pad, double *grad,
                       double *dz);

#endif
