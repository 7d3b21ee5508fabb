/* The whole CBF-QP control step of a planar body among k obstacles in one call (issue 12 item 3): every
 * obstacle's 2D DP-CBF (dp2d_call: eqs. 36-38, 42) with eq. 36's trigger or the latch, the Lie
 * derivatives (eq. 40), the normalised rows of eq. 41 and the fallback chain (reference_feasible ->
 * optimal -> relaxed -> brake) with the exact dense QP of dense_qp.c. Mirrors runtime/control/native_step.py's reference, CbfQpController(qp_solver="exact"):
 * runtime/barriers/cbf2d.py (record, speed floor, couple_heading_rate), runtime/barriers/barrier.py
 * (lie_derivatives_flat), runtime/control/problem.py (build_problem, violations, slack) and
 * runtime/control/chain.py (links), operation for operation.
 *
 * Input layout of step2d_args.x (m inputs, k obstacles; world frame, SI units):
 *   u_ref (m), u_brake (m), A: p (2), theta, v (2), drift of A (5: p, theta, v rates), input matrix of A
 *   (5 x m row-major, rows p_x, p_y, theta, v_x, v_y), then per obstacle (STEP2D_OBS = 13): p_B (2),
 *   theta_B, v_B (2), omega_B, omega_A used for alpha0_dot, drift of B (5), couple flag (1.0: the record
 *   carries d alpha0_dot / d omega_A, cbf2d couple_heading_rate). */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <string.h>

#include "clock.h"
#include "common.h"
#include "dense_qp.h"

#define K_MAX DQP_R_MAX
#define STEP2D_OBS 13
#define BOUND_LIMIT 1e20 /* runtime/control/problem.py BOUND_LIMIT */

/* Links, as indices into runtime.control.records.STATUSES. */
enum { LINK_REFERENCE = 0, LINK_OPTIMAL = 1, LINK_INEXACT = 2, LINK_RELAXED = 3, LINK_BRAKE = 4 };

static double dot(const double *a, const double *b, int n) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += a[i] * b[i];
    return s;
}

/* a . column c of the (5 x m) input matrix */
static double dot_col(const double *a, const double *in, int m, int c) {
    double s = 0.0;
    for (int i = 0; i < 5; ++i) s += a[i] * in[i * m + c];
    return s;
}

/* step2d_rows holds K_MAX obstacles of up to DQP_M_MAX inputs (codegen/contract.py) */
typedef char step2d_rows_fit[sizeof(((DP_SYM(step2d_rows) *)0)->h) == K_MAX * sizeof(double) &&
                             sizeof(((DP_SYM(step2d_rows) *)0)->lg) == K_MAX * DQP_M_MAX * sizeof(double)
                             ? 1 : -1];

/* One obstacle's row while the step is computed (scattered into step2d_rows at the end). */
typedef struct {
    double h, alpha, alpha0, alpha0_dot, d_min, active, lf, slack, lg[DQP_M_MAX];
} Row;

typedef struct {
    int r, n_dead, n_far;
    int rows[K_MAX];           /* obstacle index of each sent row */
    double g[K_MAX * DQP_M_MAX], b[K_MAX], norms[K_MAX];
    int far_pos[K_MAX], far_j[K_MAX];
    double far_rhs[K_MAX], dead_rhs[K_MAX];
} Problem;

/* <x_rel, v_rel> / (|x_rel| |v_rel|) of eq. 36 (runtime/barriers/trigger.py centroid_cosine); 1 if undefined. */
static double centroid_cosine(const double *xs) {
    double x0 = xs[6] - xs[0], x1 = xs[7] - xs[1], v0 = xs[9] - xs[3], v1 = xs[10] - xs[4];
    double den = sqrt(x0 * x0 + x1 * x1) * sqrt(v0 * v0 + v1 * v1);
    return den > 0.0 ? (x0 * v0 + x1 * v1) / den : 1.0;
}

/* d_min rate [m/s] from alpha0_dot = -tau e^(-tau d_min) d_min' (eq. 37; trigger.py distance_rate). */
static double distance_rate(const DP_SYM(dp2d_args) *bar, const DP_SYM(dp2d_result) *res) {
    if (bar->alpha0_mode != 0 || res->d_min <= 0.0) return 0.0;
    double scale = bar->tau * exp(-bar->tau * res->d_min);
    return scale > 0.0 ? -res->alpha0_dot / scale : 0.0;
}

/* Whether the latch imposes the row although eq. 36 does not (trigger.py extended_trigger). */
static int latch_imposes(const DP_SYM(step2d_args) *a, int j, const double *xs, const DP_SYM(dp2d_args) *bar,
                         const DP_SYM(dp2d_result) *res) {
    double d_rate = distance_rate(bar, res);
    if (d_rate < 0.0) return 1;
    return a->imposed[j] != 0.0 && !(centroid_cosine(xs) > a->release_cosine && d_rate > a->release_speed);
}

/* One obstacle's barrier into its row record, with L_f h and L_g h when active; with the latch, its state
 * a->imposed[j] is updated here (as LatchedBarrier.evaluate does, obstacle by obstacle). */
static int barrier_row(const DP_SYM(step2d_args) *a, int j, const double *x, Row *row) {
    int m = a->m;
    const double *ego = x + 2 * m, *drift_a = ego + 5, *in = drift_a + 5;
    const double *ob = in + 5 * m + STEP2D_OBS * j, *drift_b = ob + 7;
    double xs[12] = {ego[0], ego[1], ego[2], ego[3], ego[4], ob[6], ob[0], ob[1], ob[2], ob[3], ob[4], ob[5]};
    DP_SYM(dp2d_args) bar = a->bars[j];
    DP_SYM(dp2d_result) res;
    bar.state = xs;
    bar.out = &res;
    int st = DP_SYM(dp2d_call)(&bar);
    if (st) return st;
    if (!isfinite(res.alpha0 + res.alpha0_dot + res.d_min)) return DPCBF_STEP2D_STATE_TOO_LARGE;
    int below = res.speed < bar.v_floor; /* speed floor: alpha = h = +inf, inactive, no gradients */
    double alpha = below ? INFINITY : res.alpha;
    int active = !below && res.active != 0.0;
    int latched = a->latch && !active && isfinite(alpha) && latch_imposes(a, j, xs, &bar, &res);
    if (latched) active = 1;
    if (a->imposed) a->imposed[j] = active ? (latched ? 2.0 : 1.0) : 0.0;
    memset(row, 0, sizeof *row);
    row->h = alpha - res.alpha0;
    row->alpha = alpha;
    row->alpha0 = res.alpha0;
    row->alpha0_dot = res.alpha0_dot;
    row->d_min = res.d_min;
    row->active = active ? 1.0 : 0.0;
    if (!active) return 0;
    const double *ga = res.grad_a, *gb = res.grad_b;
    double lf = dot(ga, drift_a, 5) + dot(gb, drift_b, 5) - res.alpha0_dot;
    for (int c = 0; c < m; ++c) row->lg[c] = dot_col(ga, in, m, c);
    if (ob[12] != 0.0 && res.d_min > 0.0) { /* alpha0_dot at the commanded heading rate (eq. 40 departure) */
        double ax = res.witness_a[0] - xs[0], ay = res.witness_a[1] - xs[1];
        double nx = res.witness_b[0] - res.witness_a[0], ny = res.witness_b[1] - res.witness_a[1];
        double tau = bar.tau;
        double s = -tau * exp(-tau * res.d_min) * (nx * ay - ny * ax) / res.d_min;
        if (s != 0.0) {
            lf -= s * (drift_a[2] - ob[6]);
            for (int c = 0; c < m; ++c) row->lg[c] = row->lg[c] - s * in[2 * m + c];
        }
    }
    row->lf = lf;
    return 0;
}

/* The rows of eq. 41 normalised by |L_g h| (runtime/control/problem.py build_problem). */
static int build(const DP_SYM(step2d_args) *a, const Row *rows, Problem *p) {
    int m = a->m;
    p->r = p->n_dead = p->n_far = 0;
    for (int j = 0; j < a->k; ++j) {
        const Row *row = rows + j;
        if (row->active == 0.0) continue;
        const double *g = row->lg;
        double rhs = -(a->gamma * row->h) - row->lf; /* L_g h u >= rhs */
        double nrm = sqrt(dot(g, g, m));
        if (!isfinite(nrm)) { /* the square overflows: measure without squaring */
            nrm = 0.0;
            for (int c = 0; c < m; ++c) nrm = hypot(nrm, g[c]);
        }
        if (!(isfinite(rhs) && isfinite(nrm))) return DPCBF_STEP2D_ROW_NONFINITE;
        if (nrm < a->lg_floor) {
            if (rhs > 0.0) p->dead_rhs[p->n_dead++] = rhs;
            continue;
        }
        double bj = rhs / nrm;
        if (!(-BOUND_LIMIT < bj && bj < BOUND_LIMIT)) {
            if (bj < 0.0) continue; /* holds on the whole box */
            p->far_pos[p->n_far] = p->r;
            p->far_j[p->n_far] = j;
            p->far_rhs[p->n_far++] = rhs;
            bj = BOUND_LIMIT;
        }
        p->rows[p->r] = j;
        for (int c = 0; c < m; ++c) p->g[p->r * m + c] = g[c] / nrm;
        p->b[p->r] = bj;
        p->norms[p->r++] = nrm;
    }
    return 0;
}

static double row_violation(const Problem *p, int m, const double *u) {
    double worst = -INFINITY;
    for (int i = 0; i < p->r; ++i) {
        double d = p->b[i] - dot(p->g + i * m, u, m);
        if (d > worst) worst = d;
    }
    return worst;
}

static double violation(const Problem *p, int m, const double *u, const double *lo, const double *hi) {
    double worst = -INFINITY;
    for (int i = 0; i < m; ++i) {
        double d = lo[i] - u[i];
        if (d > worst) worst = d;
        d = u[i] - hi[i];
        if (d > worst) worst = d;
    }
    double d = row_violation(p, m, u);
    return d > worst ? d : worst;
}

static double max_violation(const Problem *p, const Row *rows, int m, const double *u) {
    double worst = 0.0;
    for (int i = 0; i < p->r; ++i) {
        double d = (p->b[i] - dot(p->g + i * m, u, m)) * p->norms[i];
        if (d > worst) worst = d;
    }
    for (int f = 0; f < p->n_far; ++f) {
        double d = p->far_rhs[f] - dot(rows[p->far_j[f]].lg, u, m);
        if (d > worst) worst = d;
    }
    return worst;
}

static void set_slack(const Problem *p, Row *rows, int m, const double *u) {
    for (int i = 0; i < p->r; ++i)
        rows[p->rows[i]].slack = fmax(0.0, p->b[i] - dot(p->g + i * m, u, m)) * p->norms[i];
    for (int f = 0; f < p->n_far; ++f) {
        Row *row = rows + p->far_j[f];
        row->slack = fmax(0.0, p->far_rhs[f] - dot(row->lg, u, m));
    }
}

/* Links 1-4 of runtime/control/chain.py with the exact QP; the link index, or a negative status. */
static int chain(const DP_SYM(step2d_args) *a, const Problem *p, Row *rows, double *u,
                 DP_SYM(step2d_result) *out) {
    int m = a->m, solves = 0;
    const double *ur = a->x, *ub = a->x + m;
    dqp_problem q = {m, p->r, a->weights, ur, p->g, p->b, a->lo, a->hi, a->rho1, a->rho2, 0};
    if (p->n_dead == 0) {
        if (a->shortcut && violation(p, m, ur, a->lo, a->hi) <= 0.0) {
            memcpy(u, ur, (size_t)m * sizeof *u);
            out->max_violation = 0.0;
            return LINK_REFERENCE;
        }
        if (p->n_far == 0) { /* a row out of every admissible input's reach: the hard QP is infeasible */
            int found = dqp_solve(&q, u, &solves);
            out->solves += solves;
            if (found && row_violation(p, m, u) <= a->accept_tol) {
                out->max_violation = max_violation(p, rows, m, u);
                return LINK_OPTIMAL;
            }
        }
        out->hard_failure = 1.0;
        q.relaxed = 1;
        int found = dqp_solve(&q, u, &solves);
        out->solves += solves;
        if (found) {
            set_slack(p, rows, m, u);
            out->max_violation = max_violation(p, rows, m, u);
            return LINK_RELAXED;
        }
    } else {
        out->hard_failure = 1.0; /* a violated row no input can influence: no QP can help */
    }
    if (!a->has_brake) return DPCBF_STEP2D_INFEASIBLE;
    if (!dp_all_finite(ub, m)) return DPCBF_STEP2D_BRAKE_NONFINITE;
    for (int c = 0; c < m; ++c) u[c] = fmin(fmax(ub[c], a->lo[c]), a->hi[c]);
    double viol = max_violation(p, rows, m, u);
    for (int d = 0; d < p->n_dead; ++d)
        if (p->dead_rhs[d] > viol) viol = p->dead_rhs[d];
    out->max_violation = viol;
    return LINK_BRAKE;
}

/* The rows into the result struct, one array per field (the record's arrays are slices of it). */
static void scatter(const Row *rows, int k, int m, DP_SYM(step2d_rows) *out) {
    for (int j = 0; j < k; ++j) {
        const Row *r = rows + j;
        out->h[j] = r->h;
        out->alpha[j] = r->alpha;
        out->alpha0[j] = r->alpha0;
        out->alpha0_dot[j] = r->alpha0_dot;
        out->d_min[j] = r->d_min;
        out->active[j] = r->active;
        out->lf[j] = r->lf;
        out->slack[j] = r->slack;
        for (int c = 0; c < m; ++c) out->lg[j * m + c] = r->lg[c];
    }
}

int DP_SYM(step2d_call)(const DP_SYM(step2d_args) *a) {
    DP_SYM(step2d_result) *out = a->out;
    int m = a->m, k = a->k;
    if (m < 1 || m > DQP_M_MAX || k < 1 || k > K_MAX || (a->latch && !a->imposed))
        return DPCBF_STEP2D_BAD_SIZE;
    memset(out, 0, sizeof *out);
    out->failed = -1.0;
    const double *x = a->x, *rates = x + 2 * m + 5;
    if (!dp_all_finite(x, m) || !dp_all_finite(rates, 5 + 5 * m)) return DPCBF_STEP2D_NONFINITE;
    for (int j = 0; j < k; ++j)
        if (!dp_all_finite(rates + 5 + 5 * m + STEP2D_OBS * j + 7, 5)) {
            out->failed = (double)j;
            return DPCBF_STEP2D_NONFINITE;
        }
    double t0 = dp_now();
    Row rows[K_MAX];
    for (int j = 0; j < k; ++j) {
        int st = barrier_row(a, j, x, rows + j);
        if (st) {
            out->failed = (double)j;
            return st;
        }
    }
    double t1 = dp_now();
    Problem p;
    int st = build(a, rows, &p);
    if (st) return st;
    out->n_rows = (double)p.r;
    double u[DQP_M_MAX];
    int link = chain(a, &p, rows, u, out);
    scatter(rows, k, m, a->rows);
    if (link < 0) return link;
    for (int c = 0; c < m; ++c) {
        out->u[c] = u[c];
        out->u_ref[c] = x[c];
    }
    out->link = (double)link;
    out->t_barrier = t1 - t0;
    out->t_qp = dp_now() - t1;
    return 0;
}
