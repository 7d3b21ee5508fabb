/* 2D convex hull of projected polyhedron vertices (DP-CBF, paper section V). Hand-written, not generated. */
#ifndef DPCBF_HULL2D_H
#define DPCBF_HULL2D_H

#include "common.h"

/* Largest point count one call accepts (stack scratch is sized by it). */
#define DP_HULL2D_MAX 256
/* Default relative tolerance (see below); 10x the solver's own degeneracy checks (1e-9). */
#define DP_HULL2D_REL_TOL 1e-8

/* Convex hull by Andrew's monotone chain; same algorithm and tie-breaks as runtime/geometry/hull.py.
 *
 * pts     : n points, row-major (x0, y0, x1, y1, ...) [m]
 * n       : 1 <= n <= DP_HULL2D_MAX
 * rel_tol : the chains keep a point only for a strict left turn, cross > rel_tol * s^2 (s = larger
 *           bounding-box side); a cyclic pass then drops every vertex whose incoming edge is shorter than
 *           rel_tol * (bounding-box diagonal) or whose turn has |sin| <= rel_tol. Collinear, nearly
 *           collinear and coincident points are dropped; what remains is a strictly convex polygon.
 * idx_out : n ints; receives the hull vertex indices, counter-clockwise, starting at the
 *           lexicographically smallest (x, y, index) point
 *
 * Returns the hull size m (1 if all points coincide, 2 if all collinear), DPCBF_HULL2D_BAD_COUNT if n is out
 * of range, DPCBF_HULL2D_NONFINITE if a coordinate is NaN or inf (declared in <model>_contract.h). */

#endif
