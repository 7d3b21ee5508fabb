/* Exact dense solver of the CBF-QP and of its slack relaxation (paper eq. 41 with the input box), by
 * enumeration of active sets with KKT verification. Mirrors runtime/control/dense_qp.py operation for
 * operation (same enumeration order, same elimination, same tolerances), which stays the tested reference.
 *
 * Problem (m inputs, r normalised rows g_i . u >= b_i, |g_i| = 1, input units):
 *   hard:     min (u - u_ref)' W (u - u_ref)                        s.t. rows, lo <= u <= hi
 *   relaxed:  min (u - u_ref)' W (u - u_ref) + sum_i rho1 s_i + rho2 s_i^2
 *             s.t. g_i . u + s_i >= b_i, s_i >= 0, lo <= u <= hi
 * With the slacks eliminated (s_i = max(0, b_i - g_i . u) at the optimum) each row is "free" (g.u >= b),
 * "kink" (g.u = b, multiplier in [0, rho1]; hard: [0, inf)) or "penalised" (g.u < b, s_i > 0: its cost
 * enters H and f). Candidates: equality sets E of size 0 .. m over (kink rows, lower bounds, upper bounds),
 * in lexicographic order of their atom indices (rows 0..r-1, lower bounds r..r+m-1, upper r+m..r+2m-1),
 * and for each E the penalised-row masks 0 .. 2^r - 1 (relaxed only) without rows in E. The first candidate
 * whose KKT point is primal feasible with admissible multipliers (to DQP_TOL) is the unique optimum (W > 0:
 * strictly convex). */
#ifndef DPCBF_DENSE_QP_H
#define DPCBF_DENSE_QP_H

#define DQP_M_MAX 4   /* inputs */
#define DQP_R_MAX 6   /* rows */
#define DQP_TOL 1e-9  /* feasibility and multiplier tolerance (input units) */
#define DQP_PIVOT 1e-12 /* |pivot| <= DQP_PIVOT * max |K_ij|: singular KKT matrix, candidate skipped */

typedef struct {
    int m, r;
    const double *w;     /* (m, m) row-major, SPD */
    const double *u_ref; /* (m) */
    const double *g;     /* (r, m) row-major, unit rows */
    const double *b;     /* (r) */
    const double *lo, *hi; /* (m) */
    double rho1, rho2;   /* relaxed only */
    int relaxed;
} dqp_problem;

/* The exact minimiser into u (m), clipped to the box. Returns 1 if found, 0 if no candidate passes (hard:
 * infeasible). *solves counts the KKT systems solved. */
int dqp_solve(const dqp_problem *p, double *u, int *solves);

#endif
