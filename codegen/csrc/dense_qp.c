/* Exact dense CBF-QP by active-set enumeration; see dense_qp.h and runtime/control/dense_qp.py. */
#include <math.h>

#include "dense_qp.h"

#define N_MAX (2 * DQP_M_MAX)

/* Solve K x = rhs (n x n, row-major in k, overwritten) by Gaussian elimination with partial pivoting
 * (first largest pivot); 0 if a pivot is at most DQP_PIVOT times the largest |K_ij|. */
static int gauss(double k[N_MAX][N_MAX + 1], int n, double *x) {
    double scale = 0.0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            if (fabs(k[i][j]) > scale) scale = fabs(k[i][j]);
    if (!(scale > 0.0) || !isfinite(scale)) return 0;
    for (int c = 0; c < n; ++c) {
        int piv = c;
        for (int i = c + 1; i < n; ++i)
            if (fabs(k[i][c]) > fabs(k[piv][c])) piv = i;
        if (!(fabs(k[piv][c]) > DQP_PIVOT * scale)) return 0;
        if (piv != c)
            for (int j = c; j <= n; ++j) {
                double t = k[c][j];
                k[c][j] = k[piv][j];
                k[piv][j] = t;
            }
        for (int i = c + 1; i < n; ++i) {
            double f = k[i][c] / k[c][c];
            if (f == 0.0) continue;
            for (int j = c; j <= n; ++j) k[i][j] -= f * k[c][j];
        }
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = k[i][n];
        for (int j = i + 1; j < n; ++j) s -= k[i][j] * x[j];
        x[i] = s / k[i][i];
    }
    for (int i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* Atom a of the equality set: its row (a . u >= c) as coefficients into row[] and its bound into *c. */
static void atom(const dqp_problem *p, int a, double *row, double *c) {
    int m = p->m;
    for (int j = 0; j < m; ++j) row[j] = 0.0;
    if (a < p->r) {
        for (int j = 0; j < m; ++j) row[j] = p->g[a * m + j];
        *c = p->b[a];
    } else if (a < p->r + m) {
        row[a - p->r] = 1.0;
        *c = p->lo[a - p->r];
    } else {
        row[a - p->r - m] = -1.0;
        *c = -p->hi[a - p->r - m];
    }
}

/* KKT point of equality set e (s atoms) and penalised mask; 1 and u if it is the optimum. */
static int candidate(const dqp_problem *p, const int *e, int s, unsigned mask, double *u) {
    int m = p->m, r = p->r, n = m + s;
    double k[N_MAX][N_MAX + 1], x[N_MAX], arow[DQP_M_MAX], c;
    /* H = 2W + 2 rho2 sum_P g g', rhs = -f = 2 W u_ref + sum_P (rho1 + 2 rho2 b) g */
    for (int i = 0; i < m; ++i) {
        double acc = 0.0;
        for (int j = 0; j < m; ++j) {
            k[i][j] = 2.0 * p->w[i * m + j];
            acc += 2.0 * p->w[i * m + j] * p->u_ref[j];
        }
        k[i][n] = acc;
    }
    for (int q = 0; q < r; ++q) {
        if (!(mask >> q & 1u)) continue;
        const double *g = p->g + q * m;
        double lin = p->rho1 + 2.0 * p->rho2 * p->b[q];
        for (int i = 0; i < m; ++i) {
            for (int j = 0; j < m; ++j) k[i][j] += 2.0 * p->rho2 * g[i] * g[j];
            k[i][n] += lin * g[i];
        }
    }
    /* [H, -A'; A, 0] [u; mu] = [-f; c] */
    for (int t = 0; t < s; ++t) {
        atom(p, e[t], arow, &c);
        for (int i = 0; i < m; ++i) {
            k[i][m + t] = -arow[i];
            k[m + t][i] = arow[i];
        }
        for (int j = 0; j < s; ++j) k[m + t][m + j] = 0.0;
        k[m + t][n] = c;
    }
    if (!gauss(k, n, x)) return 0;
    for (int t = 0; t < s; ++t) { /* multipliers: >= 0; a kink row's at most rho1 in the relaxed QP */
        double mu = x[m + t];
        if (mu < -DQP_TOL) return 0;
        if (p->relaxed && e[t] < r && mu > p->rho1 + DQP_TOL * fmax(1.0, p->rho1)) return 0;
    }
    for (int j = 0; j < m; ++j)
        if (x[j] < p->lo[j] - DQP_TOL || x[j] > p->hi[j] + DQP_TOL) return 0;
    for (int q = 0; q < r; ++q) { /* rows not in E: free rows hold, penalised rows are violated */
        int in_e = 0;
        for (int t = 0; t < s; ++t) in_e |= e[t] == q;
        if (in_e) continue;
        double t_q = p->b[q];
        for (int j = 0; j < m; ++j) t_q -= p->g[q * m + j] * x[j];
        if ((mask >> q & 1u) ? t_q < -DQP_TOL : t_q > DQP_TOL) return 0;
    }
    for (int j = 0; j < m; ++j) u[j] = fmin(fmax(x[j], p->lo[j]), p->hi[j]);
    return 1;
}

/* Try every penalised mask for equality set e; 1 when the optimum is found. */
static int masks(const dqp_problem *p, const int *e, int s, double *u, int *solves) {
    unsigned in_e = 0u, top = p->relaxed ? 1u << p->r : 1u;
    for (int t = 0; t < s; ++t)
        if (e[t] < p->r) in_e |= 1u << e[t];
    for (unsigned mask = 0u; mask < top; ++mask) {
        if (mask & in_e) continue;
        ++*solves;
        if (candidate(p, e, s, mask, u)) return 1;
    }
    return 0;
}

int dqp_solve(const dqp_problem *p, double *u, int *solves) {
    int m = p->m, na = p->r + 2 * m, e[DQP_M_MAX];
    *solves = 0;
    if (m < 1 || m > DQP_M_MAX || p->r < 0 || p->r > DQP_R_MAX) return 0;
    for (int s = 0; s <= m && s <= na; ++s) {
        for (int t = 0; t < s; ++t) e[t] = t; /* first combination of size s */
        for (;;) {
            int ok = 1; /* a lower and an upper bound of one input are never active together */
            for (int t = 0; t < s && ok; ++t)
                for (int v = t + 1; v < s; ++v)
                    if (e[t] >= p->r && e[t] < p->r + m && e[v] == e[t] + m) ok = 0;
            if (ok && masks(p, e, s, u, solves)) return 1;
            int t = s - 1; /* next combination in lexicographic order */
            while (t >= 0 && e[t] == na - s + t) --t;
            if (t < 0) break;
            ++e[t];
            for (int v = t + 1; v < s; ++v) e[v] = e[v - 1] + 1;
        }
    }
    return 0;
}
