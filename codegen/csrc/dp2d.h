/* 2D directional projection CBF in one call (paper eqs. 33, 36-38, 42), hand-written driver over the
 * generated <model>_seg2d. Mirrors runtime/barriers/cbf2d.py (documented choices: trigger, speed floor, fallback
 * direction, alpha0 and its rate) and runtime/geometry/distance2d.py (exact polygon distance), which stay the
 * tested references. Structs (<model>_dp2d_args, <model>_dp2d_result, <model>_distance2d_result) and status
 * codes: <model>_contract.h, generated from codegen/contract.py.
 *
 * Conventions (world frame W, SI units): body-frame vertices v of a convex CCW polygon, world vertex
 * w = p + R(theta) v; x_rel = p_B - p_A, v_rel = v_B - v_A (eq. 33).
 *
 * poly_distance2d: exact minimum distance between convex CCW polygons a (na, 2) and b (nb, 2), row-major world
 * vertices [m], without repeated vertices; same method, operation order and tie-breaks as
 * runtime/geometry/distance2d.py: separating-axis test on every edge (touching counts as overlap), then the
 * closest (edge, vertex) pair, the first minimum in the order (edges of A x vertices of B, then edges of B x
 * vertices of A). Returns 0, or DPCBF_DP2D_BAD_COUNT when na or nb < 3.
 *
 * dp2d_call: returns 0 or a DPCBF_DP2D_* code (DPCBF_MISSING without seg2d); out is complete on 0 and on
 * DPCBF_DP2D_ALPHA_NONFINITE. */
#ifndef DPCBF_DP2D_H
#define DPCBF_DP2D_H

#include "common.h"

/* Length of dp2d_args.state: p_A (2), theta_A, v_A (2), omega_A, p_B (2), theta_B, v_B (2), omega_B. */
#define DP_DP2D_STATE_SIZE 12

#endif
