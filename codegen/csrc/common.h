/* Shared by every hand-written driver: the model they compile for (generated dpcbf_model.h: DP_SYM prefix,
 * sizes, the contract's structs, status codes and flags), the one finite check and the one CasADi call. */
#ifndef DPCBF_COMMON_H
#define DPCBF_COMMON_H

#include <math.h>

#include "dpcbf_model.h"

/* Signature of a CasADi-generated function. */
typedef int (*dp_cfun)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

/* 1 iff all n values are finite. */
static inline int dp_all_finite(const double *x, int n) {
    for (int i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* Evaluate a generated function on n_in inputs and n_out outputs (NULL: not wanted) with stack work memory
 * sized at generation time; <model>_workspace_check(), called once at load, guarantees it suffices. */
static inline int dp_casadi_call(dp_cfun f, const casadi_real *const *in, int n_in, casadi_real *const *out,
                                 int n_out) {
    const casadi_real *arg[DP_WORK_ARG + 1];
    casadi_real *res[DP_WORK_RES + 1];
    casadi_int iw[DP_WORK_IW + 1];
    casadi_real w[DP_WORK_W + 1];
    for (int i = 0; i < n_in; ++i) arg[i] = in[i];
    for (int i = 0; i < n_out; ++i) res[i] = out[i];
    return f(arg, res, iw, w, 0);
}

/* DP_CALL(f, in, out) with in/out arrays (not pointers): their lengths are the argument counts. */
#define DP_CALL(f, in, out) \
    dp_casadi_call((f), (in), (int)(sizeof(in) / sizeof((in)[0])), (out), (int)(sizeof(out) / sizeof((out)[0])))

#endif
