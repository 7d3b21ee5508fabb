/* Timing harness for the generated α* solver (bench/c_harness.py writes the input and parses the output).
 *
 * Build (done by the bench): gcc -O3 -std=c99 bench_min_scaling.c <generated sources> -I generated -lm
 * Usage: bench_min_scaling CASES_FILE  → JSON on stdout.
 *
 * CASES_FILE (whitespace separated text):
 *   DPCBF_BENCH 3
 *   n_cases rounds warmup_rounds kappa max_iter tol n_max kkt_batch n_kkt_in
 *   per case: na nb kappa_i (≤ 0: the header's kappa), then va (2 na), vb (2 nb), va2 (2 na), vb2 (2 nb)
 *             [perturbed copy: va2, vb2]
 *             then the KKT probe: n_kkt_in inputs of <model>_pp_kkt in its argument order, each as its size
 *             followed by its values (the Python side fills them by name from the manifest); n_kkt_in = 0
 *             skips the probe.
 *
 * Per case: a cold solve of (va, vb) with its sensitivities (dz, dλ: eq. 12) gives the warm start (z, λ) for
 * the solve of (va2, vb2), and the predicted warm start (z + dz/dθ·Δθ, λ + dλ/dθ·Δθ). Timed, per round and
 * per case in turn: one cold call on (va, vb), one warm call on (va2, vb2), and one predicted warm call on
 * (va2, vb2) (the prediction's product included), all with gradients (grad_a, grad_b; dz NULL), each between
 * two clock_gettime(CLOCK_MONOTONIC) reads; and kkt_batch calls of
 * <model>_pp_kkt on the probe, timed together (the per-call mean is reported; one call is too short for
 * the clock). Warm-up rounds are run first and not recorded.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dpcbf_config.h"
#include "dpcbf_funcs.h"
#include "dpcbf_contract.h"

#define NMAX DPCBF_N_MAX
#define MAX_IN_SIZE 256

typedef struct {
    int na, nb;
    double kappa;
    double va[2 * NMAX], vb[2 * NMAX], va2[2 * NMAX], vb2[2 * NMAX];
    double kin[DPCBF_WORK_ARG][MAX_IN_SIZE];
    double warm[3], dz_a[4 * NMAX], dz_b[4 * NMAX], dl_a[2 * NMAX], dl_b[2 * NMAX];
    double out_cold[7], out_warm[7], out_pred[7], ga[2 * NMAX], gb[2 * NMAX];
    int st_cold, st_warm, st_pred;
    long long *t_cold, *t_warm, *t_pred;
    double *t_kkt;
} Case;

static long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int read_doubles(FILE *f, double *x, int n) {
    for (int i = 0; i < n; ++i)
        if (fscanf(f, "%lf", &x[i]) != 1) return 0;
    return 1;
}

static void fail(const char *msg) {
    fprintf(stderr, "bench_min_scaling: %s\n", msg);
    exit(2);
}

static int solve(const Case *c, int warm, double *out, double *ga, double *gb, int max_iter, double tol) {
    return warm ? dpcbf_min_scaling_pp(c->va2, c->na, c->vb2, c->nb, c->kappa, c->warm, max_iter, tol, out, ga,
                                       gb, NULL, NULL)
                : dpcbf_min_scaling_pp(c->va, c->na, c->vb, c->nb, c->kappa, NULL, max_iter, tol, out, ga, gb,
                                       NULL, NULL);
}

/* The predicted warm start (z + dz/dθ·Δθ, λ + dλ/dθ·Δθ) of the moved pair, then its solve. */
static int solve_predicted(const Case *c, double *out, double *ga, double *gb, int max_iter, double tol) {
    double w[3] = {c->warm[0], c->warm[1], c->warm[2]};
    for (int k = 0; k < 2 * c->na; ++k) {
        double d = c->va2[k] - c->va[k];
        w[0] += c->dz_a[k] * d; w[1] += c->dz_a[2 * c->na + k] * d; w[2] += c->dl_a[k] * d;
    }
    for (int k = 0; k < 2 * c->nb; ++k) {
        double d = c->vb2[k] - c->vb[k];
        w[0] += c->dz_b[k] * d; w[1] += c->dz_b[2 * c->nb + k] * d; w[2] += c->dl_b[k] * d;
    }
    w[2] = w[2] < 1e-9 ? 1e-9 : (w[2] > 1 - 1e-9 ? 1 - 1e-9 : w[2]);
    return dpcbf_min_scaling_pp(c->va2, c->na, c->vb2, c->nb, c->kappa, w, max_iter, tol, out, ga, gb, NULL, NULL);
}

static double kkt_batch(const Case *c, int n_in, int batch) {
    const casadi_real *arg[DPCBF_WORK_ARG + 1];
    casadi_real *res[DPCBF_WORK_RES + 1];
    casadi_int iw[DPCBF_WORK_IW + 1];
    casadi_real w[DPCBF_WORK_W + 1];
    static double rbuf[DPCBF_WORK_RES + 1][64]; /* every output of the KKT function is far smaller */
    int n_out = (int)dpcbf_pp_kkt_n_out();
    for (int k = 0; k < n_in; ++k) arg[k] = c->kin[k];
    for (int k = 0; k < n_out && k <= DPCBF_WORK_RES; ++k) res[k] = rbuf[k];
    long long t0 = now_ns();
    for (int k = 0; k < batch; ++k) dpcbf_pp_kkt(arg, res, iw, w, 0);
    return (double)(now_ns() - t0) / batch;
}

static void print_ll(const char *key, const long long *x, int n) {
    printf("\"%s\":[", key);
    for (int i = 0; i < n; ++i) printf("%s%lld", i ? "," : "", x[i]);
    printf("]");
}

static void print_out(const char *key, const double *o, int st) {
    printf("\"%s\":{\"status\":%d,\"alpha\":%.17g,\"z\":[%.17g,%.17g],\"lam\":%.17g,\"iterations\":%d,"
           "\"residual\":%.17g,\"flags\":%d}",
           key, st, o[0], o[1], o[2], o[3], (int)o[4], o[5], (int)o[6]);
}

int main(int argc, char **argv) {
    if (argc != 2) fail("usage: bench_min_scaling CASES_FILE");
    if (dpcbf_workspace_check() != DPCBF_OK) fail("generated work sizes exceed the compiled buffers");
    FILE *f = fopen(argv[1], "r");
    if (!f) fail("cannot open the cases file");
    char magic[32];
    int version, n_cases, rounds, warmup, max_iter, n_max, batch, n_in;
    double kappa, tol;
    if (fscanf(f, "%31s %d", magic, &version) != 2 || strcmp(magic, "DPCBF_BENCH") || version != 3)
        fail("not a DPCBF_BENCH 3 file");
    if (fscanf(f, "%d %d %d %lf %d %lf %d %d %d", &n_cases, &rounds, &warmup, &kappa, &max_iter, &tol, &n_max,
               &batch, &n_in) != 9)
        fail("bad header");
    if (n_max != NMAX) fail("n_max of the cases file differs from the generated code's DPCBF_N_MAX");
    if (n_cases < 1 || rounds < 1 || warmup < 0 || batch < 1) fail("bad counts");
    if (n_in < 0 || n_in > DPCBF_WORK_ARG || (n_in > 0 && n_in != (int)dpcbf_pp_kkt_n_in()))
        fail("the KKT probe's input count differs from the generated dpcbf_pp_kkt");
    Case *cases = calloc((size_t)n_cases, sizeof(Case));
    if (!cases) fail("out of memory");
    for (int i = 0; i < n_cases; ++i) {
        Case *c = &cases[i];
        if (fscanf(f, "%d %d %lf", &c->na, &c->nb, &c->kappa) != 3 || c->na < 3 || c->na > NMAX || c->nb < 3 ||
            c->nb > NMAX)
            fail("bad vertex counts");
        if (!(c->kappa > 0)) c->kappa = kappa;
        if (!read_doubles(f, c->va, 2 * c->na) || !read_doubles(f, c->vb, 2 * c->nb) ||
            !read_doubles(f, c->va2, 2 * c->na) || !read_doubles(f, c->vb2, 2 * c->nb))
            fail("truncated case");
        for (int k = 0; k < n_in; ++k) {
            int sz;
            if (fscanf(f, "%d", &sz) != 1 || sz < 1 || sz > MAX_IN_SIZE || !read_doubles(f, c->kin[k], sz))
                fail("bad KKT probe input");
        }
        c->t_cold = malloc(sizeof(long long) * (size_t)rounds);
        c->t_warm = malloc(sizeof(long long) * (size_t)rounds);
        c->t_pred = malloc(sizeof(long long) * (size_t)rounds);
        c->t_kkt = malloc(sizeof(double) * (size_t)rounds);
        if (!c->t_cold || !c->t_warm || !c->t_pred || !c->t_kkt) fail("out of memory");
    }
    fclose(f);

    /* reference solves: the cold result is the warm start of the perturbed pair */
    for (int i = 0; i < n_cases; ++i) {
        Case *c = &cases[i];
        dpcbf_ms_args a = {.va = c->va, .vb = c->vb, .out = (dpcbf_ms_result *)c->out_cold, .grad_a = c->ga,
                           .grad_b = c->gb, .dz_a = c->dz_a, .dz_b = c->dz_b, .dlam_a = c->dl_a,
                           .dlam_b = c->dl_b, .kappa = c->kappa, .tol = tol, .na = c->na, .nb = c->nb,
                           .max_iter = max_iter};
        c->st_cold = dpcbf_min_scaling_pp_call(&a);
        memcpy(c->warm, c->out_cold + 1, 3 * sizeof(double));
        c->st_warm = solve(c, 1, c->out_warm, c->ga, c->gb, max_iter, tol);
        c->st_pred = c->st_cold ? -1 : solve_predicted(c, c->out_pred, c->ga, c->gb, max_iter, tol);
    }

    double out[7], ga[2 * NMAX], gb[2 * NMAX];
    long long t0, t1, overhead[64];
    for (int k = 0; k < 64; ++k) { t0 = now_ns(); t1 = now_ns(); overhead[k] = t1 - t0; }
    for (int r = -warmup; r < rounds; ++r) {
        for (int i = 0; i < n_cases; ++i) {
            Case *c = &cases[i];
            t0 = now_ns();
            solve(c, 0, out, ga, gb, max_iter, tol);
            t1 = now_ns();
            if (r >= 0) c->t_cold[r] = t1 - t0;
            t0 = now_ns();
            solve(c, 1, out, ga, gb, max_iter, tol);
            t1 = now_ns();
            if (r >= 0) c->t_warm[r] = t1 - t0;
            t0 = now_ns();
            if (!c->st_cold) solve_predicted(c, out, ga, gb, max_iter, tol);
            t1 = now_ns();
            if (r >= 0) c->t_pred[r] = t1 - t0;
            double tk = n_in > 0 ? kkt_batch(c, n_in, batch) : 0.0;
            if (r >= 0 && n_in > 0) c->t_kkt[r] = tk;
        }
    }

    printf("{\"n_max\":%d,\"rounds\":%d,\"warmup_rounds\":%d,\"kkt_batch\":%d,", NMAX, rounds, warmup, batch);
    print_ll("clock_overhead_ns", overhead, 64);
    printf(",\"cases\":[\n");
    for (int i = 0; i < n_cases; ++i) {
        Case *c = &cases[i];
        printf("%s{", i ? ",\n" : "");
        print_out("cold", c->out_cold, c->st_cold);
        printf(",");
        print_out("warm", c->out_warm, c->st_warm);
        printf(",");
        print_out("pred", c->st_pred < 0 ? c->out_cold : c->out_pred, c->st_pred);
        printf(",");
        print_ll("t_pred_ns", c->t_pred, rounds);
        printf(",");
        print_ll("t_cold_ns", c->t_cold, rounds);
        printf(",");
        print_ll("t_warm_ns", c->t_warm, rounds);
        printf(",\"t_kkt_ns\":[");
        for (int r = 0; n_in > 0 && r < rounds; ++r) printf("%s%.6g", r ? "," : "", c->t_kkt[r]);
        printf("]}");
        free(c->t_cold); free(c->t_warm); free(c->t_pred); free(c->t_kkt);
    }
    printf("\n]}\n");
    free(cases);
    return 0;
}
