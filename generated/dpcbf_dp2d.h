/* 2D directional projection CBF in one call (paper eqs. 33, 36-38, 42), hand-written driver over the
 * generated <model>_seg2d. Mirrors runtime/barriers/cbf2d.py (documented choices: trigger, speed floor, fallback
 * direction, alpha0 and its rate) and runtime/geometry/distance2d.py (exact polygon distance), which stay the
 * tested references.
 *
 * Conventions (world frame W, SI units): body-frame vertices v of a convex CCW polygon, world vertex
 * w = p + R(theta) v; x_rel = p_B - p_A, v_rel = v_B - v_A (eq. 33). */
#ifndef DPCBF_DP2D_H
#define DPCBF_DP2D_H

#define DPCBF_DP2D_BAD_COUNT (-2)      /* na or nb outside [3, N_MAX] */
#define DPCBF_DP2D_NONFINITE (-3)      /* NaN/inf in the state */
#define DPCBF_DP2D_MISSING (-6)        /* <model>_seg2d was not generated */
#define DPCBF_DP2D_WORKSPACE (-7)      /* generated work sizes exceed the compiled buffers */
#define DPCBF_DP2D_SEG2D_STATUS (-8)   /* <model>_seg2d returned a nonzero status */
#define DPCBF_DP2D_ALPHA_NONFINITE (-9) /* <model>_seg2d returned a non-finite alpha (out is filled) */
#define DPCBF_DP2D_BAD_MODE (-10)      /* alpha0_mode or rate_mode out of range */

/* Exact minimum distance between convex CCW polygons a (na, 2) and b (nb, 2), row-major world vertices [m],
 * without repeated vertices; same method, operation order and tie-breaks as runtime/geometry/distance2d.py:
 * separating-axis test on every edge (touching counts as overlap), then the closest (edge, vertex) pair,
 * the first minimum in the order (edges of A x vertices of B, then edges of B x vertices of A).
 * out (6): d_min, witness point on A (2), witness point on B (2), overlapping (1.0 / 0.0); the witness
 * points are 0 when overlapping. Returns 0, or DP2D_BAD_COUNT when na or nb < 3. */
int dpcbf_poly_distance2d(const double *a, int na, const double *b, int nb, double *out);

/* Layout of dp2d_args.state (12): p_A (2), theta_A, v_A (2), omega_A, p_B (2), theta_B, v_B (2), omega_B;
 * omega is the heading rate [rad/s] (enters alpha0_dot only). */
#define DPCBF_DP2D_STATE_SIZE 12
/* Layout of dp2d_args.out: */
#define DPCBF_DP2D_OUT_H 0          /* h = alpha - alpha0 (eq. 36) */
#define DPCBF_DP2D_OUT_ALPHA 1      /* alpha of eq. 42 (smoothed centre distance) */
#define DPCBF_DP2D_OUT_ALPHA0 2     /* eq. 37 or the constant */
#define DPCBF_DP2D_OUT_ALPHA0_DOT 3 /* analytic (witness points) or eq. 38 [1/s] */
#define DPCBF_DP2D_OUT_D_MIN 4      /* exact polygon distance [m] */
#define DPCBF_DP2D_OUT_ACTIVE 5     /* 1.0 iff <x_rel, v_rel> <= 0 and |v_rel| >= v_floor */
#define DPCBF_DP2D_OUT_OVERLAP 6    /* 1.0 iff the closed polygons intersect */
#define DPCBF_DP2D_OUT_SPEED 7      /* |v_rel| [m/s] */
#define DPCBF_DP2D_OUT_WITNESS 8    /* witness points on A (2) and B (2) [m], 0 when overlapping */
#define DPCBF_DP2D_OUT_GRAD 12      /* d alpha / d (p, theta, v) of A (5) then B (5), 0 when inactive */
#define DPCBF_DP2D_OUT_SIZE 22

/* Everything of one evaluation in one struct: one pointer to marshal from ctypes.
 *   va, vb       body-frame vertices, (N_MAX, 2) row-major, CCW, padded to N_MAX by repeating the last one
 *   ma, mb       (N_MAX) vertex masks of seg2d: 1.0 real vertex, 0.0 padding
 *   state, out   see the layouts above
 *   v_floor      minimum |v_rel| [m/s] for the constraint to be active (> 0)
 *   eps          smoothing of the centre distance in eq. 42 [m] (> 0)
 *   tau, delta   alpha0 = exp(-tau d_min) + delta (alpha0_mode 0, eq. 37)
 *   alpha0_const alpha0 (alpha0_mode 1; its rate is 0)
 *   fd_step      Delta [s] of eq. 38 (rate_mode 1)
 *   na, nb       real vertex counts, 3 <= n <= N_MAX
 *   alpha0_mode  0 schedule of eq. 37, 1 constant
 *   rate_mode    0 analytic alpha0_dot from the witness-point rigid-body velocities, 1 eq. 38
 *   grad_mode    0 gradients only when active, 1 also where eq. 36 is off (|v_rel| >= v_floor): for callers
 *                that impose the constraint by a rule of their own (a latch) */
typedef struct {
    const double *va, *vb, *ma, *mb, *state;
    double *out;
    double v_floor, eps, tau, delta, alpha0_const, fd_step;
    int na, nb, alpha0_mode, rate_mode, grad_mode;
} dpcbf_dp2d_args;

/* Returns 0 or one of the DP2D codes above; out is complete on 0 and on DP2D_ALPHA_NONFINITE. */
int dpcbf_dp2d_call(const dpcbf_dp2d_args *a);
/* sizeof(dpcbf_dp2d_args): lets a foreign-function caller check its mirror of the struct. */
int dpcbf_dp2d_args_size(void);

#endif
