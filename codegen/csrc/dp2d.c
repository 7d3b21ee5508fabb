/* 2D directional projection CBF pipeline; see dp2d.h, codegen/projection2d.py and runtime/barriers/cbf2d.py. */
#include <math.h>
#include <string.h>

#include "common.h"
#include "dp2d.h"

#define NMAX DP_N_MAX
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

typedef DP_SYM(distance2d_result) Dist;

int DP_SYM(poly_distance2d)(const double *a, int na, const double *b, int nb, Dist *out) {
    if (na < 3 || nb < 3) return DPCBF_DP2D_BAD_COUNT;
    PairScan ab = {.dist = INFINITY}, ba = {.dist = INFINITY};
    scan_edges(a, na, b, nb, &ab); /* edges of A, vertices of B */
    scan_edges(b, nb, a, na, &ba); /* edges of B, vertices of A */
    *out = (Dist){.d_min = 0.0};
    if (!ab.separated && !ba.separated) { /* no edge separates: overlap (touching counts) */
        out->overlap = 1.0;
        return 0;
    }
    const PairScan *s = (ba.dist < ab.dist) ? &ba : &ab; /* ties: the first pair, an edge of A */
    const double *vert = (s == &ab) ? b : a;
    double ox = s->zx + s->t * s->ex, oy = s->zy + s->t * s->ey; /* closest point on the edge */
    double vx = vert[2 * s->vertex], vy = vert[2 * s->vertex + 1];
    double *on_a = out->witness_a, *on_b = out->witness_b;
    out->d_min = s->dist;
    if (s == &ab) {
        on_a[0] = ox; on_a[1] = oy; on_b[0] = vx; on_b[1] = vy;
    } else {
        on_a[0] = vx; on_a[1] = vy; on_b[0] = ox; on_b[1] = oy;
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

static double distance_at(const DP_SYM(dp2d_args) *a, const double *x, double dt, Dist *dist) {
    double wa[2 * NMAX], wb[2 * NMAX];
    world(a->va, a->na, x[0] + dt * x[3], x[1] + dt * x[4], x[2] + dt * x[5], wa);
    world(a->vb, a->nb, x[6] + dt * x[9], x[7] + dt * x[10], x[8] + dt * x[11], wb);
    DP_SYM(poly_distance2d)(wa, a->na, wb, a->nb, dist);
    return dist->d_min;
}

static double alpha0_value(const DP_SYM(dp2d_args) *a, double d) {
    return a->alpha0_mode ? a->alpha0_const : exp(-a->tau * fmax(d, 0.0)) + a->delta; /* eq. 37 */
}

/* d d_min / dt from the rigid-body velocities v + omega perp(w - p) of the witness points; 0 when
 * overlapping (runtime.geometry.distance2d.distance_rate). */
static double distance_rate(const double *x, const Dist *dist) {
    if (dist->overlap != 0.0 || dist->d_min <= 0.0) return 0.0;
    const double *wa = dist->witness_a, *wb = dist->witness_b;
    double ax = wa[0] - x[0], ay = wa[1] - x[1];
    double bx = wb[0] - x[6], by = wb[1] - x[7];
    double dvx = (x[9] - x[11] * by) - (x[3] - x[5] * ay);
    double dvy = (x[10] + x[11] * bx) - (x[4] + x[5] * ax);
    double nx = wb[0] - wa[0], ny = wb[1] - wa[1];
    return (nx * dvx + ny * dvy) / dist->d_min;
}

#ifdef DP_HAVE_SEG2D /* defined by the generated header when codegen.projection2d is registered */

/* alpha and its gradients from the generated seg2d (eq. 42); velocities as given (the caller applies the
 * floor). Returns the seg2d status. */
static int seg2d(const DP_SYM(dp2d_args) *a, const double *x, const double *vel_a, const double *vel_b,
                 double *alpha, double *ga, double *gb) {
    const double *in[] = {a->va, a->ma, x, x + 2, vel_a, a->vb, a->mb, x + 6, x + 8, vel_b, &a->eps};
    double *out[] = {alpha, ga, gb, NULL, NULL}; /* seg and normal not needed */
    return DP_CALL(DP_SYM(seg2d), in, out);
}

int DP_SYM(dp2d_call)(const DP_SYM(dp2d_args) *a) {
    const double *x = a->state;
    DP_SYM(dp2d_result) *out = a->out;
    if (a->na < 3 || a->na > NMAX || a->nb < 3 || a->nb > NMAX) return DPCBF_DP2D_BAD_COUNT;
    if ((unsigned)a->alpha0_mode > 1u || (unsigned)a->rate_mode > 1u) return DPCBF_DP2D_BAD_MODE;
    if (!dp_all_finite(x, DP_DP2D_STATE_SIZE)) return DPCBF_DP2D_NONFINITE;

    double xrx = x[6] - x[0], xry = x[7] - x[1];
    double vrx = x[9] - x[3], vry = x[10] - x[4];
    double speed = hypot(vrx, vry);
    if (!isfinite(speed)) return DPCBF_DP2D_NONFINITE; /* v_B - v_A overflows */
    int active = xrx * vrx + xry * vry <= 0.0 && speed >= a->v_floor; /* eqs. 36, 42 + floor */

    Dist dist;
    double d_min = distance_at(a, x, 0.0, &dist);
    double alpha0 = alpha0_value(a, d_min), alpha0_dot;
    if (a->rate_mode == 0) {
        double d_dot = distance_rate(x, &dist);
        alpha0_dot = a->alpha0_mode ? 0.0 : -a->tau * exp(-a->tau * fmax(d_min, 0.0)) * d_dot;
    } else { /* eq. 38: forward difference along constant velocity and heading rate */
        Dist next;
        double d_next = distance_at(a, x, a->fd_step, &next);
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
    double alpha;
    if (seg2d(a, x, vel_a, vel_b, &alpha, out->grad_a, out->grad_b) != 0) return DPCBF_DP2D_SEG2D_STATUS;
    if (!active && !(a->grad_mode && speed >= a->v_floor)) {
        memset(out->grad_a, 0, sizeof out->grad_a);
        memset(out->grad_b, 0, sizeof out->grad_b);
    }
    if (vscale != 1.0) { /* velocity entries (index 3, 4) of each body's gradient */
        out->grad_a[3] *= vscale; out->grad_a[4] *= vscale;
        out->grad_b[3] *= vscale; out->grad_b[4] *= vscale;
    }

    out->h = alpha - alpha0;
    out->alpha = alpha;
    out->alpha0 = alpha0;
    out->alpha0_dot = alpha0_dot;
    out->d_min = d_min;
    out->active = active ? 1.0 : 0.0;
    out->overlap = dist.overlap;
    out->speed = speed;
    memcpy(out->witness_a, dist.witness_a, sizeof out->witness_a);
    memcpy(out->witness_b, dist.witness_b, sizeof out->witness_b);
    return isfinite(alpha) ? 0 : DPCBF_DP2D_ALPHA_NONFINITE;
}

#else /* seg2d not generated: the entry point exists but reports it */

int DP_SYM(dp2d_call)(const DP_SYM(dp2d_args) *a) {
    (void)a;
    return DPCBF_MISSING;
}

#endif
