/* Shape preparation for the minimum scaling solver: validation, CCW ordering and padding of polygons to
 * N_MAX vertices (see codegen/polygon.py for the padding convention), ellipse checks, the local frame, the
 * per-solve constants, and folding gradients back to the caller's vertex order. */
#include <math.h>
#include <string.h>

#include "min_scaling.h"
#include "shapes.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define NMAX DP_N_MAX

int DP_SYM(check_polygon)(const double *v, int n) {
    if (n < 3) return DPCBF_SHAPE_TOO_FEW;
    if (n > NMAX) return DPCBF_SHAPE_TOO_MANY;
    if (!dp_all_finite(v, 2 * n)) return DPCBF_SHAPE_NONFINITE;
    double xmin = v[0], xmax = v[0], ymin = v[1], ymax = v[1];
    for (int i = 1; i < n; ++i) {
        xmin = fmin(xmin, v[2 * i]); xmax = fmax(xmax, v[2 * i]);
        ymin = fmin(ymin, v[2 * i + 1]); ymax = fmax(ymax, v[2 * i + 1]);
    }
    double L = hypot(xmax - xmin, ymax - ymin);
    if (!(L > 0)) return DPCBF_SHAPE_DEGENERATE;
    double area2 = 0;
    for (int i = 0; i < n; ++i) {
        int j = (i + 1) % n;
        area2 += (v[2 * i] - v[0]) * (v[2 * j + 1] - v[1]) - (v[2 * j] - v[0]) * (v[2 * i + 1] - v[1]);
    }
    if (fabs(area2) <= 1e-12 * L * L) return DPCBF_SHAPE_DEGENERATE;
    /* Squared lengths and no atan2 (issue 12: the check was half of a warm solve's fixed cost). Every turn
     * is in (0, π) once cr > 0, so the edge direction (y mirrored for clockwise input) passes angle 0 once
     * per revolution: the turning is 2π × (count of lower → upper half-plane passes), exactly. */
    double sgn = area2 > 0 ? 1.0 : -1.0, tiny = 1e-18, s = 1.0 / L; /* edges in units of L: no overflow */
    int winds = 0;
    for (int i = 0; i < n; ++i) {
        int h = (i + n - 1) % n, j = (i + 1) % n;
        double e0x = (v[2 * i] - v[2 * h]) * s, e0y = (v[2 * i + 1] - v[2 * h + 1]) * s;
        double e1x = (v[2 * j] - v[2 * i]) * s, e1y = (v[2 * j + 1] - v[2 * i + 1]) * s;
        double q0 = e0x * e0x + e0y * e0y, q1 = e1x * e1x + e1y * e1y;
        if (q0 <= tiny || q1 <= tiny) return DPCBF_SHAPE_DEGENERATE; /* duplicate */
        double cr = sgn * (e0x * e1y - e0y * e1x), dt = e0x * e1x + e0y * e1y;
        if (cr * cr <= 1e-18 * q0 * q1) return dt > 0 ? DPCBF_SHAPE_DEGENERATE : DPCBF_SHAPE_NONCONVEX;
        if (cr < 0) return DPCBF_SHAPE_NONCONVEX;
        double y0 = sgn * e0y, y1 = sgn * e1y;
        int lower0 = !(y0 > 0 || (y0 == 0 && e0x > 0)), lower1 = !(y1 > 0 || (y1 == 0 && e1x > 0));
        winds += lower0 && !lower1;
    }
    if (winds != 1) return DPCBF_SHAPE_NONCONVEX; /* winds more than once */
    return 0;
}

int DP_SYM(prep_polygon)(const double *v, int n, DP_SYM(poly) *p) {
    int code = DP_SYM(check_polygon)(v, n);
    if (code) return code;
    double area2 = 0;
    for (int i = 0; i < n; ++i) {
        int j = (i + 1) % n;
        area2 += (v[2 * i] - v[0]) * (v[2 * j + 1] - v[1]) - (v[2 * j] - v[0]) * (v[2 * i + 1] - v[1]);
    }
    int rev = area2 < 0;
    p->n = n;
    for (int q = 0; q < n; ++q) p->ord[q] = rev ? n - 1 - q : q;
    double cx = 0, cy = 0, a2 = 0, ox = v[0], oy = v[1];
    for (int q = 0; q < NMAX; ++q) {
        int src = p->ord[q < n ? q : n - 1];
        p->th[2 * q] = v[2 * src];
        p->th[2 * q + 1] = v[2 * src + 1];
        p->mask[q] = (q < n - 1 || q == NMAX - 1) ? 1.0 : 0.0;
    }
    for (int q = 0; q < n; ++q) { /* centroid, eq. 16, about the first vertex */
        int s = p->ord[q], t = p->ord[(q + 1) % n];
        double xi = v[2 * s] - ox, yi = v[2 * s + 1] - oy, xj = v[2 * t] - ox, yj = v[2 * t + 1] - oy;
        double cr = xi * yj - xj * yi;
        a2 += cr; cx += (xi + xj) * cr; cy += (yi + yj) * cr;
    }
    p->center[0] = cx / (3 * a2) + ox;
    p->center[1] = cy / (3 * a2) + oy;
    p->radius = sqrt(0.5 * fabs(a2) / M_PI);
    return 0;
}

int DP_SYM(prep_ellipse)(const double *e, double center[2], double *radius) {
    if (!dp_all_finite(e, 5)) return DPCBF_SHAPE_NONFINITE;
    double det = e[2] * e[4] - e[3] * e[3];
    if (!(e[2] > 0 && e[4] > 0 && det > 1e-300)) return DPCBF_SHAPE_NOT_PD;
    double mean = 0.5 * (e[2] + e[4]), rad = hypot(0.5 * (e[2] - e[4]), e[3]);
    center[0] = e[0]; center[1] = e[1];
    *radius = 1.0 / sqrt(mean - rad > 0 ? mean - rad : mean); /* largest semi-axis [m] */
    return 0;
}

/* Gradients from the sensitivity function, folded back to the caller's polygon layout. */
void DP_SYM(fold_poly)(const DP_SYM(poly) *p, const double *g_pad, const double *dz_pad, double *grad,
                       double *dz) {
    int n = p->n;
    if (grad) memset(grad, 0, sizeof(double) * 2 * n);
    if (dz) memset(dz, 0, sizeof(double) * 4 * n);
    for (int q = 0; q < NMAX; ++q) {
        int o = p->ord[q < n ? q : n - 1];
        for (int k = 0; k < 2; ++k) {
            if (grad) grad[2 * o + k] += g_pad[2 * q + k];
            if (dz) {
                dz[2 * o + k] += dz_pad[2 * (2 * q + k)];              /* row z_x */
                dz[2 * n + 2 * o + k] += dz_pad[2 * (2 * q + k) + 1];  /* row z_y */
            }
        }
    }
}

/* Gradients at (z, λ) = (out[1], out[2], out[3]). dα/dθ from the envelope form λ∂F_A/∂θ + (1−λ)∂F_B/∂θ
 * (exact at the optimum, and well conditioned even where M is nearly singular, e.g. parallel flat edges);
 * dz/dθ from the KKT system (eqs. 12–13) only when asked. kkt_alpha: take dα/dθ from eq. 11 instead. */
/* Solve in a frame centred between the shapes: coordinates far from the origin (e.g. 1e2 m for 0.1 m shapes)
 * would otherwise cost digits in every F_i(z − c). α*, λ and d(α*)/d(θ) are translation invariant. */
void DP_SYM(shift_poly)(DP_SYM(poly) *p, const double o[2]) {
    for (int q = 0; q < NMAX; ++q) { p->th[2 * q] -= o[0]; p->th[2 * q + 1] -= o[1]; }
    p->center[0] -= o[0]; p->center[1] -= o[1];
}

/* The polygon's per-solve constants P = (a_x, a_y, c, mask) from the generated poly_prep, or with the
 * weighted padding's ln w appended (wpoly_prep, DP_NPREP_W doubles). */
void DP_SYM(poly_constants)(const DP_SYM(poly) *p, int weighted, double *prep) {
    const double *in[] = {p->th, p->mask};
    double *out[] = {prep};
    DP_CALL(weighted ? DP_SYM(wpoly_prep) : DP_SYM(poly_prep), in, out);
}

