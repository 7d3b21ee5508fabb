"""ctypes of the CasADi scalar types. The drivers' signatures come from the manifest's contract
(``codegen/contract.py``, typed by :func:`runtime.native.contract.signatures`): pointers are passed as plain
addresses (``c_void_p``) from preallocated numpy buffers, cheaper than ``ndpointer`` checks on the hot path.
"""

from __future__ import annotations

import ctypes as C

# C type names the generator may emit for casadi_int / casadi_real, and their ctypes.
CASADI_INT_TYPES: dict[str, type] = {
    "long long int": C.c_longlong,
    "long long": C.c_longlong,
    "long int": C.c_long,
    "int": C.c_int,
}
CASADI_REAL_TYPES: dict[str, type] = {"double": C.c_double}
