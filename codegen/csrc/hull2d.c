/* 2D convex hull and outline for the directional projection (paper section V). See hull2d.h and
 * runtime/geometry/hull.py (the reference: same steps, same floating-point operations, same tie-breaks). */
#include <math.h>

#include "hull2d.h"

static double cross3(const double *p, int o, int a, int b) {
    return (p[2 * a] - p[2 * o]) * (p[2 * b + 1] - p[2 * o + 1])
         - (p[2 * a + 1] - p[2 * o + 1]) * (p[2 * b] - p[2 * o]);
}

/* Lexicographic (x, y, index) order: a strict total order, so the output is deterministic. */
static int before(const double *p, int i, int j) {
    if (p[2 * i] != p[2 * j]) return p[2 * i] < p[2 * j];
    if (p[2 * i + 1] != p[2 * j + 1]) return p[2 * i + 1] < p[2 * j + 1];
    return i < j;
}

/* Strict-left-turn chain through order[] (forwards or backwards); returns its length. */
static int chain(const double *p, const int *order, int n, int forward, int *out) {
    int len = 0;
    for (int k = 0; k < n; ++k) {
        int i = forward ? order[k] : order[n - 1 - k];
        while (len >= 2 && cross3(p, out[len - 2], out[len - 1], i) <= 0.0) --len;
        out[len++] = i;
    }
    return len;
}

void DP_SYM(hull2d_intersect)(const double *p1, const double *p2, const double *p3, const double *p4,
                              double x[2]) {
    double d1x = p2[0] - p1[0], d1y = p2[1] - p1[1], d2x = p4[0] - p3[0], d2y = p4[1] - p3[1];
    double den = d1x * d2y - d1y * d2x;
    double t = ((p3[0] - p1[0]) * d2y - (p3[1] - p1[1]) * d2x) / den;
    x[0] = p1[0] + t * d1x;
    x[1] = p1[1] + t * d1y;
}

/* The merge loop's state: points, exact hull h[0..m), kept edge positions kept[0..nk). */
typedef struct {
    const double *p;
    const int *h;
    int m, nk, *kept;
} Outline;

static const double *line_pt(const Outline *o, int j, int end) {
    int k = o->kept[((j % o->nk) + o->nk) % o->nk];
    return o->p + 2 * o->h[(k + end) % o->m];
}

void DP_SYM(hull2d_vertex)(const double *p, const int *h, int m, const int *kept, int nk, int j, double v[2]) {
    int k0 = kept[((j - 1) % nk + nk) % nk], k1 = kept[(j % nk + nk) % nk];
    if ((k0 + 1) % m == k1) {
        v[0] = p[2 * h[k1]];
        v[1] = p[2 * h[k1] + 1];
        return;
    }
    DP_SYM(hull2d_intersect)(p + 2 * h[k0], p + 2 * h[(k0 + 1) % m], p + 2 * h[k1], p + 2 * h[(k1 + 1) % m], v);
}

static void vertex(const Outline *o, int j, double v[2]) { DP_SYM(hull2d_vertex)(o->p, o->h, o->m, o->kept, o->nk, j, v); }

/* |sin| of the turn from line ja to line jb is <= rel_tol. */
static int flat(const Outline *o, int ja, int jb, double rel_tol) {
    const double *a0 = line_pt(o, ja, 0), *a1 = line_pt(o, ja, 1), *b0 = line_pt(o, jb, 0), *b1 = line_pt(o, jb, 1);
    double ax = a1[0] - a0[0], ay = a1[1] - a0[1], bx = b1[0] - b0[0], by = b1[1] - b0[1];
    return fabs(ax * by - ay * bx) <= rel_tol * hypot(ax, ay) * hypot(bx, by);
}

static int weak(const Outline *o, int j, double rel_tol, double diag) {
    double v0[2], v1[2];
    vertex(o, j, v0);
    vertex(o, j + 1, v1);
    if (hypot(v1[0] - v0[0], v1[1] - v0[1]) <= rel_tol * diag) return 1;
    return flat(o, j - 1, j, rel_tol) || flat(o, j, j + 1, rel_tol);
}

static double segment_distance(const double x[2], const double a[2], const double b[2]) {
    double ex = b[0] - a[0], ey = b[1] - a[1], den = ex * ex + ey * ey;
    double t = den > 0.0 ? ((x[0] - a[0]) * ex + (x[1] - a[1]) * ey) / den : 0.0;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return hypot(x[0] - a[0] - t * ex, x[1] - a[1] - t * ey);
}

/* Distance from X(line j-1, line j+1) to edge j, or INFINITY if the outline would become unbounded. */
static double cost(const Outline *o, int j) {
    const double *a1 = line_pt(o, j - 1, 0), *a2 = line_pt(o, j - 1, 1);
    const double *b1 = line_pt(o, j + 1, 0), *b2 = line_pt(o, j + 1, 1);
    double den = (a2[0] - a1[0]) * (b2[1] - b1[1]) - (a2[1] - a1[1]) * (b2[0] - b1[0]);
    if (!(den > 0.0)) return INFINITY;
    double x[2], v0[2], v1[2];
    DP_SYM(hull2d_intersect)(a1, a2, b1, b2, x);
    vertex(o, j, v0);
    vertex(o, j + 1, v1);
    return segment_distance(x, v0, v1);
}

int DP_SYM(hull2d_outline)(const double *pts, int n, double rel_tol, int *idx_out, int *kept, int *n_kept) {
    int order[DP_HULL2D_MAX];
    int lower[DP_HULL2D_MAX];
    int upper[DP_HULL2D_MAX];
    if (n < 1 || n > DP_HULL2D_MAX) return DPCBF_HULL2D_BAD_COUNT;
    if (!dp_all_finite(pts, 2 * n)) return DPCBF_HULL2D_NONFINITE;
    double xmin = pts[0], xmax = pts[0], ymin = pts[1], ymax = pts[1];
    for (int i = 0; i < n; ++i) {
        double x = pts[2 * i], y = pts[2 * i + 1];
        xmin = x < xmin ? x : xmin;
        xmax = x > xmax ? x : xmax;
        ymin = y < ymin ? y : ymin;
        ymax = y > ymax ? y : ymax;
    }
    /* Insertion sort: n is a polyhedron's vertex count (tens at most). */
    for (int i = 0; i < n; ++i) {
        int k = i;
        while (k > 0 && before(pts, i, order[k - 1])) {
            order[k] = order[k - 1];
            --k;
        }
        order[k] = i;
    }
    double side = (xmax - xmin) > (ymax - ymin) ? (xmax - xmin) : (ymax - ymin);
    *n_kept = 0;
    if (side == 0.0) {
        idx_out[0] = order[0];
        return 1;
    }
    int nl = chain(pts, order, n, 1, lower);
    int nu = chain(pts, order, n, 0, upper);
    int m = 0;
    for (int k = 0; k < nl - 1; ++k) idx_out[m++] = lower[k];
    for (int k = 0; k < nu - 1; ++k) idx_out[m++] = upper[k];
    if (m < 3) return m;
    Outline o = {.p = pts, .h = idx_out, .m = m, .nk = m, .kept = kept};
    for (int k = 0; k < m; ++k) kept[k] = k;
    double diag = hypot(xmax - xmin, ymax - ymin), budget = rel_tol * diag;
    while (o.nk > 3) {
        int best = -1;
        double best_cost = INFINITY;
        for (int j = 0; j < o.nk; ++j) {
            if (weak(&o, j, rel_tol, diag)) {
                double c = cost(&o, j);
                if (c < best_cost) { best = j; best_cost = c; }
            }
        }
        if (best < 0 || !(best_cost <= budget)) break;
        budget -= best_cost;
        for (int j = best; j < o.nk - 1; ++j) kept[j] = kept[j + 1];
        --o.nk;
    }
    *n_kept = o.nk;
    return m;
}

int DP_SYM(hull2d)(const double *pts, int n, double rel_tol, int *idx_out, int *keep_out) {
    int kept[DP_HULL2D_MAX], nk = 0;
    if (!(rel_tol >= 0.0) || !isfinite(rel_tol)) return DPCBF_HULL2D_BAD_TOL;
    int m = DP_SYM(hull2d_outline)(pts, n, rel_tol, idx_out, kept, &nk);
    if (m < 0) return m;
    if (keep_out) {
        for (int k = 0; k < m; ++k) keep_out[k] = 0;
        for (int j = 0; j < nk; ++j) keep_out[kept[j]] = 1;
    }
    return m;
}
