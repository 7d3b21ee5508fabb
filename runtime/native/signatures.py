"""The one table of C signatures of the hand-written drivers compiled into the library.

Pointers are passed as plain addresses (``c_void_p``) from preallocated numpy buffers: cheaper than
``ndpointer`` checks on the hot path. Names are without the model prefix.
"""

from __future__ import annotations

import ctypes as C

P = C.c_void_p  # double*/int* buffers, NULL allowed
I = C.c_int
D = C.c_double

DRIVERS: dict[str, tuple[type, list]] = {
    # int min_scaling_pp(va, na, vb, nb, kappa, warm, max_iter, tol, out, grad_a, grad_b, dz_a, dz_b)
    "min_scaling_pp": (I, [P, I, P, I, D, P, I, D, P, P, P, P, P]),
    "min_scaling_pp_call": (I, [P]),  # one MsArgs struct (see runtime/solver/min_scaling.py)
    "ms_args_size": (I, []),
    "min_scaling_pe": (I, [P, I, P, D, P, I, D, P, P, P, P, P]),
    "min_scaling_ee": (I, [P, P, D, P, I, D, P, P, P, P, P]),
    "min_scaling_pp_batch": (I, [I, P, P, I, P, P, I, D, I, D, P, P, P, P]),
    "min_scaling_pp_kkt_sensitivity": (I, [P, I, P, I, D, P, P, P, P, P]),
    "check_polygon": (I, [P, I]),
    # int hull2d(pts, n, rel_tol, idx_out)
    "hull2d": (I, [P, I, D, P]),
    # 3D pipeline (projection, hull, α*, chain rule) in one call on a dp3d_args struct (codegen/csrc/dp3d.h)
    "dp3d_call": (I, [P]),
    "dp3d_args_size": (I, []),
    # 2D pipeline (world vertices, exact d_min, α0, α̇0, trigger, seg2d) in one call on a dp2d_args struct
    # (codegen/csrc/dp2d.h); int poly_distance2d(a, na, b, nb, out) is its exact polygon distance alone
    "dp2d_call": (I, [P]),
    "dp2d_args_size": (I, []),
    "poly_distance2d": (I, [P, I, P, I, P]),
    "manifest_hash": (C.c_char_p, []),
    "sizeof_casadi_int": (I, []),
    "sizeof_casadi_real": (I, []),
}

# C type names the generator may emit for casadi_int / casadi_real, and their ctypes.
CASADI_INT_TYPES: dict[str, type] = {
    "long long int": C.c_longlong,
    "long long": C.c_longlong,
    "long int": C.c_long,
    "int": C.c_int,
}
CASADI_REAL_TYPES: dict[str, type] = {"double": C.c_double}
