/* Shape preparation shared by the minimum scaling entry points (internal to the library). */
#ifndef @MODEL_UPPER@_SHAPES_H
#define @MODEL_UPPER@_SHAPES_H

#include "@MODEL@_config.h"

/* A validated polygon, CCW, padded to N_MAX vertices by repeating its last one. */
typedef struct {
    double th[2 * @MODEL_UPPER@_N_MAX], mask[@MODEL_UPPER@_N_MAX], center[2], radius;
    int n, ord[@MODEL_UPPER@_N_MAX]; /* ord[p]: caller's index of padded CCW vertex p (p < n) */
} @MODEL@_poly;

/* Per-solve constants P = (a_x, a_y, c, mask) of a polygon (generated poly_prep). */
#define @MODEL_UPPER@_NPREP (3 * @MODEL_UPPER@_N_MAX + 2)

int @MODEL@_prep_polygon(const double *v, int n, @MODEL@_poly *p);
int @MODEL@_prep_ellipse(const double *e, double center[2], double *radius);
void @MODEL@_shift_poly(@MODEL@_poly *p, const double o[2]);
void @MODEL@_poly_constants(const @MODEL@_poly *p, double *prep);
void @MODEL@_fold_poly(const @MODEL@_poly *p, const double *g_pad, const double *dz_pad, double *grad,
                       double *dz);

#endif
