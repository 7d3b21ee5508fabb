/* Certification of unicycle backup plans against predicted obstacle motion, in one call: the kernel of the
 * certified backup of Simulation 1 (sims/mobile/gatekeeper.py Gatekeeper.filter, its three candidate
 * phases; sims/mobile/backup.py policy_inputs, rollout, predict, sat_gap, clearance), operation for
 * operation, so the Python (NumPy) path is its tested reference.
 *
 * Phases, each over policies in the order given, first certified plan wins:
 *   1. the CBF-QP input u_qp, then policy order[0 .. n_quick-1];
 *   2. u_qp, then policy order[n_quick .. P-1];
 *   3. (no first input) policy order[0 .. P-1].
 * A plan is certified when, at every checked sample and for every obstacle, the SAT gap of the two
 * rectangles (or the cheaper centroid bound where that already suffices) minus the spread of the
 * prediction and the inter-sample allowance is >= margin. A candidate stops at its first failing sample (the
 * NumPy path evaluates every sample; the first certified policy is the same). Units: m, s, rad. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <string.h>

#include "clock.h"
#include "common.h"

#define BACKUP_K_MAX 8
#define PRED 3 /* doubles per predicted sample: x, y, theta */

static double sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

/* The obstacles' predictions at the checked times (backup.py predict). */
typedef struct {
    double speed[BACKUP_K_MAX], turn[BACKUP_K_MAX], r_b[BACKUP_K_MAX], growth[BACKUP_K_MAX];
    const double *half; /* (k, 2) */
    const double *pose; /* (k, T, 3) */
    int k, n_checked;
} Prediction;

/* Index of the i-th checked sample: stride, 2 stride, ... <= n, then n (np.unique of both). */
static int checked_index(int i, int stride, int n) {
    int full = n / stride;
    return i < full ? (i + 1) * stride : n;
}

static int n_checked(int stride, int n) { return n / stride + (n % stride != 0); }

static void predict(const DP_SYM(backup2d_args) *a, Prediction *p) {
    int k = a->k, T = n_checked(a->stride, a->n);
    p->k = k;
    p->n_checked = T;
    p->half = a->obstacle_half;
    p->pose = a->pred;
    for (int j = 0; j < k; ++j) {
        const double *o = a->obstacles + 6 * j; /* x, y, heading, vx, vy, heading rate */
        double w = o[5], vx = o[3], vy = o[4];
        double safe_w = fabs(w) < 1e-300 ? 1.0 : w;
        p->speed[j] = hypot(vx, vy);
        p->turn[j] = fabs(w);
        p->r_b[j] = hypot(a->obstacle_half[2 * j], a->obstacle_half[2 * j + 1]);
        p->growth[j] = a->velocity_uncertainty > 0.0 ? a->velocity_uncertainty * p->speed[j] : 0.0;
        double *out = a->pred + PRED * T * j;
        for (int i = 0; i < T; ++i) {
            double t = (double)checked_index(i, a->stride, a->n) * a->dt;
            double wt = w * t;
            int small = fabs(wt) < 1e-9;
            double si = small ? t : sin(wt) / safe_w;
            double co = small ? 0.5 * w * t * t : (1.0 - cos(wt)) / safe_w;
            double *q = out + PRED * i;
            q[0] = o[0] + si * vx - co * vy;
            q[1] = o[1] + co * vx + si * vy;
            q[2] = o[2] + wt;
        }
    }
}

/* cos and sin of the last obstacle heading and relative heading, per obstacle: past a non-turning
 * obstacle, and along a straight stretch of a plan, they repeat exactly from sample to sample. */
typedef struct {
    double th, cb, sb, dth, c, s;
} TrigCache;

/* Largest separating-axis gap of A (pose x, y, th with cos/sin of th, half sides ha) and B (a predicted
 * sample; backup.py sat_gap). */
static double sat_gap(double ax, double ay, double ath, double ca, double sa, const double *ha,
                      const double *pb, const double *hb, TrigCache *tc) {
    double d0 = pb[0] - ax, d1 = pb[1] - ay, dth = pb[2] - ath;
    if (!(dth == tc->dth)) { /* also true for the NaN the cache starts with */
        tc->dth = dth;
        tc->c = fabs(cos(dth));
        tc->s = fabs(sin(dth));
    }
    double c = tc->c, s = tc->s;
    if (!(pb[2] == tc->th)) {
        tc->th = pb[2];
        tc->cb = cos(pb[2]);
        tc->sb = sin(pb[2]);
    }
    double cb = tc->cb, sb = tc->sb;
    double hbx = hb[0], hby = hb[1];
    double g1 = fabs(d0 * ca + d1 * sa) - ha[0] - (hbx * c + hby * s);
    double g2 = fabs(d0 * -sa + d1 * ca) - ha[1] - (hbx * s + hby * c);
    double g3 = fabs(d0 * cb + d1 * sb) - hbx - (ha[0] * c + ha[1] * s);
    double g4 = fabs(d0 * -sb + d1 * cb) - hby - (ha[0] * s + ha[1] * c);
    return fmax(fmax(g1, g2), fmax(g3, g4));
}

/* The plan of one policy after an optional first input (backup.py policy_inputs), written to plan (n, 2). */
static void plan_inputs(const DP_SYM(backup2d_args) *a, const double *pol, const double *first, double *plan) {
    int n = a->n, lead = first ? 1 : 0, m = n - lead;
    double dt = a->dt;
    double v_start = a->s[3] + (first ? first[1] * dt : 0.0);
    double c = fmin(fmax(pol[0], a->lo[0]), a->hi[0]);
    double dv = pol[2] - v_start;
    double acc = dv >= 0.0 ? a->hi[1] : -a->lo[1];
    double full = floor(fabs(dv) / (acc * dt) + 1e-12);
    double sg = sign(dv);
    double rem = (dv - sg * acc * dt * full) / dt;
    if (first) {
        plan[0] = first[0];
        plan[1] = first[1];
    }
    for (int k = 0; k < m; ++k) {
        double *u = plan + 2 * (k + lead);
        u[0] = (double)k * dt < pol[1] - 1e-12 ? c : 0.0;
        u[1] = (double)k < full ? sg * acc : ((double)k == full ? rem : 0.0);
    }
}

/* 1 iff the plan (n, 2) keeps margin from every obstacle at every checked sample (backup.py rollout and
 * clearance, with the early exit of the file comment). */
static int certified(const DP_SYM(backup2d_args) *a, const Prediction *p, const double *plan) {
    int n = a->n;
    double dt = a->dt, need = a->margin;
    double cum = 0.0, vmax = -INFINITY, turn = 0.0;
    for (int k = 0; k < n; ++k) { /* speeds: |v0| + dt max cumsum |u2|; turn: max |u1| */
        cum += fabs(plan[2 * k + 1]);
        if (cum > vmax) vmax = cum;
        if (fabs(plan[2 * k]) > turn) turn = fabs(plan[2 * k]);
    }
    double speeds = fabs(a->s[3]) + dt * vmax;
    double allow[BACKUP_K_MAX];
    TrigCache tc[BACKUP_K_MAX];
    for (int j = 0; j < p->k; ++j) {
        double lip = speeds + p->speed[j] + turn * a->r_a + p->turn[j] * p->r_b[j];
        allow[j] = 0.5 * a->dt_check * lip;
        tc[j].dth = tc[j].th = NAN;
    }
    double v0 = a->s[3] + dt * 0.0, th0 = a->s[2] + dt * 0.0;
    double c0 = cos(th0), s0 = sin(th0);
    double c1u = 0.0, c2u = 0.0, cx = 0.0, cy = 0.0; /* running cumsums of u1, u2, dx, dy */
    int next = 0, T = p->n_checked, at = checked_index(0, a->stride, n);
    const double w6 = dt / 6.0; /* the same value NumPy's dt / 6.0 * (...) uses at every step */
    for (int k = 0; k < n; ++k) {
        c1u += plan[2 * k];
        c2u += plan[2 * k + 1];
        double v1 = a->s[3] + dt * c2u, th1 = a->s[2] + dt * c1u;
        double c1, s1, cm, sm;
        if (th1 == th0) { /* no turn this step: every angle is th0 (0.5 (t + t) = t exactly) */
            c1 = cm = c0;
            s1 = sm = s0;
        } else {
            double tm = 0.5 * (th0 + th1);
            c1 = cos(th1);
            s1 = sin(th1);
            cm = cos(tm);
            sm = sin(tm);
        }
        double vm = 0.5 * (v0 + v1);
        cx += w6 * (v0 * c0 + 4.0 * vm * cm + v1 * c1);
        cy += w6 * (v0 * s0 + 4.0 * vm * sm + v1 * s1);
        v0 = v1;
        th0 = th1;
        c0 = c1;
        s0 = s1;
        if (next < T && at == k + 1) {
            double x = a->s[0] + cx, y = a->s[1] + cy;
            double t = (double)(k + 1) * dt;
            for (int j = 0; j < p->k; ++j) {
                const double *pb = p->pose + PRED * (T * j + next);
                double ddx = pb[0] - x, ddy = pb[1] - y;
                double spread = p->growth[j] * t;
                /* clearly clear by the centroid bound: both checks below pass whatever hypot's rounding
                 * (1e-8 relative, far above the few ulps the chain of operations can move it) */
                double lim = need + allow[j] + spread + a->r_a + p->r_b[j];
                if (ddx * ddx + ddy * ddy > lim * lim * (1.0 + 1e-8)) continue;
                double gap = hypot(ddx, ddy) - a->r_a - p->r_b[j];
                if (gap - spread - allow[j] < need) {
                    double g = sat_gap(x, y, th1, c1, s1, a->half_a, pb, p->half + 2 * j, tc + j);
                    if (g > gap) gap = g;
                }
                if (gap - spread - allow[j] < need) return 0;
            }
            if (++next < T) at = checked_index(next, a->stride, n);
        }
    }
    return 1;
}

int DP_SYM(backup2d_call)(const DP_SYM(backup2d_args) *a) {
    DP_SYM(backup2d_result) *out = a->out;
    memset(out, 0, sizeof *out);
    out->policy = -1.0;
    if (a->n < 1 || a->stride < 1 || a->k < 1 || a->k > BACKUP_K_MAX || a->n_policies < 1 || a->n_quick < 0 ||
        a->n_quick > a->n_policies)
        return DPCBF_BACKUP2D_BAD_SIZE;
    for (int i = 0; i < a->n_policies; ++i)
        if (a->order[i] < 0 || a->order[i] >= a->n_policies) return DPCBF_BACKUP2D_BAD_SIZE;
    if (!dp_all_finite(a->s, 4) || !dp_all_finite(a->u_qp, 2) || !dp_all_finite(a->obstacles, 6 * a->k) ||
        !dp_all_finite(a->obstacle_half, 2 * a->k))
        return DPCBF_BACKUP2D_NONFINITE;
    double t0 = dp_now();
    Prediction p;
    predict(a, &p);
    static const int PHASES = 3;
    for (int phase = 1; phase <= PHASES; ++phase) {
        int lo = phase == 2 ? a->n_quick : 0, hi = phase == 1 ? a->n_quick : a->n_policies;
        const double *first = phase < 3 ? a->u_qp : NULL;
        for (int i = lo; i < hi; ++i) {
            int pol = a->order[i];
            plan_inputs(a, a->policies + 3 * pol, first, a->plan);
            out->candidates += 1.0;
            if (certified(a, &p, a->plan)) {
                out->phase = (double)phase;
                out->policy = (double)pol;
                out->t_total = dp_now() - t0;
                return 0;
            }
        }
    }
    out->t_total = dp_now() - t0;
    return 0;
}
