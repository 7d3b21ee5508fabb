/* 2D directional projection CBF pipeline; see dp2d.h, codegen/projection2d.py and runtime/barriers/cbf2d.py. */
#include <math.h>
#include <string.h>

#include "dpcbf_config.h"
#include "dpcbf_funcs.h"
#include "dpcbf_dp2d.h"

#define NMAX DPCBF_N_MAX
/* 2^32: |v_rel| outside [2^-32, 2^32] reaches seg2d rescaled (runtime/barriers/base.py SPEED_RANGE) */
#define DP2D_SPEED_RANGE 4294967296.0

/* Edge parameter and side of q: u = (q - z) / e = ur + i ui, computed as numpy divides complex128 (Smith's
 * method), so that both implementations see the same Re u (projection onto the edge) and Im u (sign of
 * cross(e, q - z)). Smith's ratio and scale depend only on the edge: set once per edge. e != 0 (polygons have
 * no repeated vertex). */
typedef struct {
    double rat, scl;
    int real_major; /* |e_x| >= |e_y| */
} EdgeDiv;

static EdgeDiv edge_div(double dr, double di) {
    EdgeDiv d;
    d.real_major = fabs(dr) >= fabs(di);
    d.rat = d.real_major ? di / dr : dr / di;
    d.scl = 1.0 / (d.real_major ? dr + di * d.rat : di + dr * d.rat);
    return d;
}

static void cdiv(const EdgeDiv *d, double nr, double ni, double *ur, double *ui) {
    if (d->real_major) {
        *ur = (nr + ni * d->rat) * d->scl;
        *ui = (ni - nr * d->rat) * d->scl;
    } else {
        *ur = (nr * d->rat + ni) * d->scl;
        *ui = (ni * d->rat - nr) * d->scl;
    }
}

typedef struct {
    double dist, t, zx, zy, ex, ey; /* distance, edge parameter, edge start, edge vector of the best pair */
    int vertex;                     /* its vertex, into q */
    int separated;                  /* some edge of p has every vertex of q strictly outside (SAT) */
} PairScan;

/* All pairs (edge of p, vertex of q): closest pair (first minimum) and whether an edge of p separates. */
static void scan_edges(const double *p, int np_, const double *q, int nq, PairScan *s) {
    for (int i = 0; i < np_; ++i) {
        int i1 = (i + 1 == np_) ? 0 : i + 1;
        double zx = p[2 * i], zy = p[2 * i + 1];
        double ex = p[2 * i1] - zx, ey = p[2 * i1 + 1] - zy;
        EdgeDiv div = edge_div(ex, ey);
        double elen = hypot(ex, ey), side = -INFINITY;
        for (int j = 0; j < nq; ++j) {
            double ur, ui;
            cdiv(&div, q[2 * j] - zx, q[2 * j + 1] - zy, &ur, &ui);
            if (ui > side) side = ui;
            /* |q - closest point| = |u - t| |e| >= |Im u| |e|: pairs that cannot beat the best are skipped
             * (exactly: hypot is at least its second argument) */
            if (fabs(ui) * elen >= s->dist) continue;
            double t = fmin(fmax(ur, 0.0), 1.0);
            double d = hypot(ur - t, ui) * elen;
            if (d < s->dist) {
                s->dist = d;
                s->t = t;
                s->zx = zx; s->zy = zy; s->ex = ex; s->ey = ey;
                s->vertex = j;
            }
        }
        if (side < 0.0) s->separated = 1;
    }
}

int dpcbf_poly_distance2d(const double *a, int na, const double *b, int nb, double *out) {
    if (na < 3 || nb < 3) return DPCBF_DP2D_BAD_COUNT;
    PairScan ab = {INFINITY, 0, 0, 0, 0, 0, 0, 0}, ba = {INFINITY, 0, 0, 0, 0, 0, 0, 0};
    scan_edges(a, na, b, nb, &ab); /* edges of A, vertices of B */
    scan_edges(b, nb, a, na, &ba); /* edges of B, vertices of A */
    memset(out, 0, 6 * sizeof(double));
    if (!ab.separated && !ba.separated) { /* no edge separates: overlap (touching counts) */
        out[5] = 1.0;
        return 0;
    }
    const PairScan *s = (ba.dist < ab.dist) ? &ba : &ab; /* ties: the first pair, an edge of A */
    const double *vert = (s == &ab) ? b : a;
    double ox = s->zx + s->t * s->ex, oy = s->zy + s->t * s->ey; /* closest point on the edge */
    double vx = vert[2 * s->vertex], vy = vert[2 * s->vertex + 1];
    out[0] = s->dist;
    if (s == &ab) {
        out[1] = ox; out[2] = oy; out[3] = vx; out[4] = vy;
    } else {
        out[1] = vx; out[2] = vy; out[3] = ox; out[4] = oy;
    }
    return 0;
}

/* World vertices w = p + R(theta) v (row-major), formed as runtime/barriers/cbf2d.py does:
 * (v_x + i v_y) e^{i theta} + p. */
static void world(const double *v, int n, double px, double py, double th, double *w) {
    double c = cos(th), s = sin(th);
    for (int i = 0; i < n; ++i) {
        double x = v[2 * i], y = v[2 * i + 1];
        w[2 * i] = (x * c - y * s) + px;
        w[2 * i + 1] = (x * s + y * c) + py;
    }
}

static double distance_at(const dpcbf_dp2d_args *a, const double *x, double dt, double *dist) {
    double wa[2 * NMAX], wb[2 * NMAX];
    world(a->va, a->na, x[0] + dt * x[3], x[1] + dt * x[4], x[2] + dt * x[5], wa);
    world(a->vb, a->nb, x[6] + dt * x[9], x[7] + dt * x[10], x[8] + dt * x[11], wb);
    dpcbf_poly_distance2d(wa, a->na, wb, a->nb, dist);
    return dist[0];
}

static double alpha0_value(const dpcbf_dp2d_args *a, double d) {
    return a->alpha0_mode ? a->alpha0_const : exp(-a->tau * fmax(d, 0.0)) + a->delta; /* eq. 37 */
}

/* d d_min / dt from the rigid-body velocities v + omega perp(w - p) of the witness points; 0 when
 * overlapping (runtime.geometry.distance2d.distance_rate). */
static double distance_rate(const double *x, const double *dist) {
    if (dist[5] != 0.0 || dist[0] <= 0.0) return 0.0;
    double ax = dist[1] - x[0], ay = dist[2] - x[1];
    double bx = dist[3] - x[6], by = dist[4] - x[7];
    double dvx = (x[9] - x[11] * by) - (x[3] - x[5] * ay);
    double dvy = (x[10] + x[11] * bx) - (x[4] + x[5] * ax);
    double nx = dist[3] - dist[1], ny = dist[4] - dist[2];
    return (nx * dvx + ny * dvy) / dist[0];
}

#ifdef dpcbf_seg2d_SZ_ARG /* defined by the generated header when codegen.projection2d is registered */

/* alpha and its gradients from the generated seg2d (eq. 42); velocities as given (the caller applies the
 * floor). Returns the seg2d status. */
static int seg2d(const dpcbf_dp2d_args *a, const double *x, const double *vel_a, const double *vel_b,
                 double *alpha, double *ga, double *gb) {
    const casadi_real *arg[DPCBF_WORK_ARG + 1];
    casadi_real *res[DPCBF_WORK_RES + 1];
    casadi_int iw[DPCBF_WORK_IW + 1];
    casadi_real w[DPCBF_WORK_W + 1];
    arg[0] = a->va; arg[1] = a->ma; arg[2] = x; arg[3] = x + 2; arg[4] = vel_a;
    arg[5] = a->vb; arg[6] = a->mb; arg[7] = x + 6; arg[8] = x + 8; arg[9] = vel_b; arg[10] = &a->eps;
    res[0] = alpha; res[1] = ga; res[2] = gb; res[3] = 0; res[4] = 0; /* seg and normal not needed */
    return dpcbf_seg2d(arg, res, iw, w, 0);
}

static int seg2d_workspace_fits(void) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    dpcbf_seg2d_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    return sz_arg <= DPCBF_WORK_ARG + 1 && sz_res <= DPCBF_WORK_RES + 1 &&
           sz_iw <= DPCBF_WORK_IW + 1 && sz_w <= DPCBF_WORK_W + 1;
}

int dpcbf_dp2d_call(const dpcbf_dp2d_args *a) {
    const double *x = a->state;
    double *out = a->out;
    if (!seg2d_workspace_fits()) return DPCBF_DP2D_WORKSPACE;
    if (a->na < 3 || a->na > NMAX || a->nb < 3 || a->nb > NMAX) return DPCBF_DP2D_BAD_COUNT;
    if ((unsigned)a->alpha0_mode > 1u || (unsigned)a->rate_mode > 1u) return DPCBF_DP2D_BAD_MODE;
    for (int i = 0; i < DPCBF_DP2D_STATE_SIZE; ++i)
        if (!isfinite(x[i])) return DPCBF_DP2D_NONFINITE;

    double xrx = x[6] - x[0], xry = x[7] - x[1];
    double vrx = x[9] - x[3], vry = x[10] - x[4];
    double speed = hypot(vrx, vry);
    if (!isfinite(speed)) return DPCBF_DP2D_NONFINITE; /* v_B - v_A overflows */
    int active = xrx * vrx + xry * vry <= 0.0 && speed >= a->v_floor; /* eqs. 36, 42 + floor */

    double dist[6];
    double d_min = distance_at(a, x, 0.0, dist);
    double alpha0 = alpha0_value(a, d_min), alpha0_dot;
    if (a->rate_mode == 0) {
        double d_dot = distance_rate(x, dist);
        alpha0_dot = a->alpha0_mode ? 0.0 : -a->tau * exp(-a->tau * fmax(d_min, 0.0)) * d_dot;
    } else { /* eq. 38: forward difference along constant velocity and heading rate */
        double next[6];
        double d_next = distance_at(a, x, a->fd_step, next);
        alpha0_dot = (alpha0_value(a, d_next) - alpha0) / a->fd_step;
    }

    /* alpha depends on v_rel only through its direction: below the floor evaluate along a unit stand-in,
     * v_rel/|v_rel|, else -x_rel/|x_rel| (B heading straight at A), else world x. */
    double vel_a[2] = {x[3], x[4]}, vel_b[2] = {x[9], x[10]}, vscale = 1.0;
    if (speed >= a->v_floor && (speed > DP2D_SPEED_RANGE || speed < 1.0 / DP2D_SPEED_RANGE)) {
        /* seg2d squares v_rel: pass v_rel 2^-e (exact, |.| in [0.5, 1)) and scale its gradient back */
        int e;
        (void)frexp(speed, &e);
        vscale = ldexp(1.0, -e);
        vel_a[0] = vel_a[1] = 0.0;
        vel_b[0] = ldexp(vrx, -e); vel_b[1] = ldexp(vry, -e);
    } else if (speed < a->v_floor) {
        double dist_c = hypot(xrx, xry);
        vel_a[0] = vel_a[1] = 0.0;
        if (speed > 0.0) {
            vel_b[0] = vrx / speed; vel_b[1] = vry / speed;
        } else if (dist_c > 0.0) {
            vel_b[0] = -xrx / dist_c; vel_b[1] = -xry / dist_c;
        } else {
            vel_b[0] = 1.0; vel_b[1] = 0.0;
        }
    }
    double alpha, *grad = out + DPCBF_DP2D_OUT_GRAD;
    if (seg2d(a, x, vel_a, vel_b, &alpha, grad, grad + 5) != 0) return DPCBF_DP2D_SEG2D_STATUS;
    if (!active && !(a->grad_mode && speed >= a->v_floor)) memset(grad, 0, 10 * sizeof(double));
    if (vscale != 1.0) { grad[3] *= vscale; grad[4] *= vscale; grad[8] *= vscale; grad[9] *= vscale; }

    out[DPCBF_DP2D_OUT_H] = alpha - alpha0;
    out[DPCBF_DP2D_OUT_ALPHA] = alpha;
    out[DPCBF_DP2D_OUT_ALPHA0] = alpha0;
    out[DPCBF_DP2D_OUT_ALPHA0_DOT] = alpha0_dot;
    out[DPCBF_DP2D_OUT_D_MIN] = d_min;
    out[DPCBF_DP2D_OUT_ACTIVE] = active ? 1.0 : 0.0;
    out[DPCBF_DP2D_OUT_OVERLAP] = dist[5];
    out[DPCBF_DP2D_OUT_SPEED] = speed;
    memcpy(out + DPCBF_DP2D_OUT_WITNESS, dist + 1, 4 * sizeof(double));
    return isfinite(alpha) ? 0 : DPCBF_DP2D_ALPHA_NONFINITE;
}

#else /* seg2d not generated: the entry point exists but reports it */

int dpcbf_dp2d_call(const dpcbf_dp2d_args *a) {
    (void)a;
    return DPCBF_DP2D_MISSING;
}

#endif

int dpcbf_dp2d_args_size(void) { return (int)sizeof(dpcbf_dp2d_args); }
