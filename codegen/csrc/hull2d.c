/* 2D convex hull for the directional projection (paper section V). See hull2d.h and runtime/geometry/hull.py. */
#include <math.h>

#include "hull2d.h"

static double cross3(const double *p, int o, int a, int b) {
    return (p[2 * a] - p[2 * o]) * (p[2 * b + 1] - p[2 * o + 1])
         - (p[2 * a + 1] - p[2 * o + 1]) * (p[2 * b] - p[2 * o]);
}

static double dist(const double *p, int a, int b) {
    return hypot(p[2 * b] - p[2 * a], p[2 * b + 1] - p[2 * a + 1]);
}

/* Lexicographic (x, y, index) order: a strict total order, so the output is deterministic. */
static int before(const double *p, int i, int j) {
    if (p[2 * i] != p[2 * j]) return p[2 * i] < p[2 * j];
    if (p[2 * i + 1] != p[2 * j + 1]) return p[2 * i + 1] < p[2 * j + 1];
    return i < j;
}

/* Strict-left-turn chain through order[] (forwards or backwards); returns its length. */
static int chain(const double *p, const int *order, int n, int forward, double tol, int *out) {
    int len = 0;
    for (int k = 0; k < n; ++k) {
        int i = forward ? order[k] : order[n - 1 - k];
        while (len >= 2 && cross3(p, out[len - 2], out[len - 1], i) <= tol) --len;
        out[len++] = i;
    }
    return len;
}

/* Index of the first vertex of the cyclic polygon h[0..m) that is a near-duplicate of its predecessor or a
 * near-straight turn, or -1. The chains cannot test the two junction vertices; this pass does. */
static int first_weak(const double *p, const int *h, int m, double rel_tol, double diag) {
    for (int k = 0; k < m; ++k) {
        int o = h[(k + m - 1) % m], a = h[k], b = h[(k + 1) % m];
        double l0 = dist(p, o, a), l1 = dist(p, a, b);
        if (l0 <= rel_tol * diag || cross3(p, o, a, b) <= rel_tol * l0 * l1) return k;
    }
    return DPCBF_HULL2D_BAD_COUNT;
}

int DP_SYM(hull2d)(const double *pts, int n, double rel_tol, int *idx_out) {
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
    if (side == 0.0) {
        idx_out[0] = order[0];
        return 1;
    }
    double tol = rel_tol * side * side, diag = hypot(xmax - xmin, ymax - ymin);
    int nl = chain(pts, order, n, 1, tol, lower);
    int nu = chain(pts, order, n, 0, tol, upper);
    int m = 0;
    for (int k = 0; k < nl - 1; ++k) idx_out[m++] = lower[k];
    for (int k = 0; k < nu - 1; ++k) idx_out[m++] = upper[k];
    int k;
    while (m >= 3 && (k = first_weak(pts, idx_out, m, rel_tol, diag)) >= 0) {
        for (int j = k; j < m - 1; ++j) idx_out[j] = idx_out[j + 1];
        --m;
    }
    return m;
}
