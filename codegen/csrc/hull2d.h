/* 2D convex hull and outline of projected polyhedron vertices (DP-CBF, paper section V). Hand-written, not
 * generated. The method, its containment guarantee and its enlargement bound are documented in
 * runtime/geometry/hull.py (the reference implementation, same operations and tie-breaks). */
#ifndef DPCBF_HULL2D_H
#define DPCBF_HULL2D_H

#include "common.h"

/* Largest point count one call accepts (stack scratch is sized by it). */
#define DP_HULL2D_MAX 256
/* Default merge tolerance (runtime/geometry/hull.py DEFAULT_REL_TOL): 10x the solver's degeneracy checks. */
#define DP_HULL2D_REL_TOL 1e-8

/* Contract entry point <model>_hull2d(pts, n, rel_tol, idx_out, keep_out):
 * pts      : n points, row-major (x0, y0, x1, y1, ...) [m], 1 <= n <= DP_HULL2D_MAX
 * rel_tol  : >= 0, merge tolerance of the outline (0: nothing merged)
 * idx_out  : n ints; the EXACT hull's vertex indices, CCW, from the lexicographically smallest point
 * keep_out : n ints or NULL; keep_out[k] = 1 iff hull edge k (idx_out[k] -> idx_out[k+1]) bounds the outline
 *            (the outline, the intersection of the kept half-planes, contains the hull and lies within
 *            rel_tol * bounding-box diagonal of it)
 * Returns the hull size m (1 if all points coincide, 2 if all collinear), DPCBF_HULL2D_BAD_COUNT,
 * DPCBF_HULL2D_NONFINITE or DPCBF_HULL2D_BAD_TOL. */

/* Internal to the library (dp3d.c): the same, with the kept edge positions kept[0..*n_kept) (ascending). */
int DP_SYM(hull2d_outline)(const double *pts, int n, double rel_tol, int *idx_out, int *kept, int *n_kept);
/* Outline vertex j: where kept edge lines j-1 and j meet (the hull point if consecutive). */
void DP_SYM(hull2d_vertex)(const double *p, const int *h, int m, const int *kept, int nk, int j, double v[2]);
/* Intersection of line (p1, p2) with line (p3, p4). */
void DP_SYM(hull2d_intersect)(const double *p1, const double *p2, const double *p3, const double *p4,
                              double x[2]);

#endif
