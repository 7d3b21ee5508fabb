"""The C↔Python contract of the barrier drivers, in one place: struct mirrors and status → error.

Section 1 mirrors the argument structs of ``codegen/csrc/dp2d.h`` and ``dp3d.h`` (field order and types must
match; :mod:`runtime.barriers.native` checks the total size at bind time). Section 2 maps every status code
of those headers to the typed error it means (:func:`driver_error`). Replacing the contract (a generated
spec with per-field offsets and one status enum) touches only this module.
"""

from __future__ import annotations

import ctypes as C
from collections.abc import Callable
from typing import Any

from runtime.errors import (
    DegeneratePolygonError,
    DpcbfError,
    GeneratedCodeStale,
    GeometryError,
    NonFiniteInputError,
    NotConvergedError,
    ProjectionError,
    TooManyVerticesError,
)

_P, _I, _D = C.c_void_p, C.c_int, C.c_double


# --- 1. struct mirrors --------------------------------------------------------------------------------------
class Dp2dArgs(C.Structure):
    """Mirror of ``<model>_dp2d_args`` (codegen/csrc/dp2d.h)."""

    _fields_ = [
        ("va", _P),
        ("vb", _P),
        ("ma", _P),
        ("mb", _P),
        ("state", _P),
        ("out", _P),
        ("v_floor", _D),
        ("eps", _D),
        ("tau", _D),
        ("delta", _D),
        ("alpha0_const", _D),
        ("fd_step", _D),
        ("na", _I),
        ("nb", _I),
        ("alpha0_mode", _I),
        ("rate_mode", _I),
        ("grad_mode", _I),
    ]


class Dp3dArgs(C.Structure):
    """Mirror of ``<model>_dp3d_args`` (codegen/csrc/dp3d.h)."""

    _fields_ = [
        ("qa", _P),
        ("qb", _P),
        ("state", _P),
        ("warm", _P),
        ("out", _P),
        ("grad", _P),
        ("hull_a", _P),
        ("hull_b", _P),
        ("kappa", _D),
        ("tol", _D),
        ("hull_tol", _D),
        ("ka", _I),
        ("kb", _I),
        ("max_iter", _I),
    ]


#: Layout of the 2D driver's out buffer (dp2d.h, DP2D_OUT_*): size, index of |v_rel|, start of the gradients.
DP2D_OUT_SIZE, DP2D_OUT_SPEED, DP2D_OUT_GRAD = 22, 7, 12
#: Layout of the 3D driver's out buffer (dp3d.h): α*, z (2), λ, iterations, residual, flags, hull
#: sizes (2).
DP3D_OUT_SIZE, DP3D_OUT_ITER, DP3D_OUT_RESIDUAL, DP3D_OUT_FLAGS, DP3D_OUT_HULLS = 9, 4, 5, 6, 7
#: Flag bits of the α* solver (min_scaling.h) after which the next solve starts cold (dual fallback,
#: boundary λ).
FLAG_NO_WARM = 4 | 8


# --- 2. status codes → typed errors -------------------------------------------------------------------------
_STALE = "run `make generate && make build`"
_SOLVER_REASON = {1: "max_iter", 2: "line_search_failed", 3: "non_finite", 4: "workspace"}

_Maker = Callable[[dict[str, Any]], DpcbfError]

_DP2D: dict[int, _Maker] = {
    -3: lambda c: NonFiniteInputError("CBF state holds NaN or inf (or v_rel = v_B − v_A overflows)", **c),
    -8: lambda c: ProjectionError("generated seg2d returned an error status", **c),
    -9: lambda c: ProjectionError("generated seg2d returned a non-finite alpha", **c),
}
_DP3D: dict[int, _Maker] = {
    -3: lambda c: NonFiniteInputError("non-finite pose, vertex or velocity reached the C pipeline", **c),
    -4: lambda c: DegeneratePolygonError("a projected hull has fewer than 3 vertices (flat polytope?)", **c),
    -5: lambda c: TooManyVerticesError(
        "a projected hull has more vertices than n_max; regenerate with "
        "`python -m codegen --n-max N` and rebuild",
        **c,
    ),
    -6: lambda c: GeneratedCodeStale(
        f"the projection functions are missing from the generated code; {_STALE}", **c
    ),
    -7: lambda c: GeneratedCodeStale(f"the generated projection needs more work memory; {_STALE}", **c),
}


def driver_error(driver: str, status: int, context: dict[str, Any]) -> DpcbfError:
    """The typed error for a nonzero ``status`` of ``<model>_<driver>_call`` ("dp2d" or "dp3d").

    ``context`` holds the values that explain it (state, vertex counts, solver diagnostics); it is attached.
    Positive 3D statuses are α* solver failures; unknown negative codes mean a corrupted or stale set-up.
    """
    ctx = {"status": status, **context}
    if driver == "dp3d" and status > 0:
        return NotConvergedError(
            "α* solver did not converge on the projected hulls",
            reason=_SOLVER_REASON.get(status, "unknown"),
            **ctx,
        )
    table = _DP2D if driver == "dp2d" else _DP3D
    make = table.get(status)
    if make is not None:
        return make(ctx)
    if driver == "dp3d":  # −1, −2: the solver or the driver rejected the hull or vertex counts
        return GeometryError("the α* solver rejected a projected hull", **ctx)
    return GeneratedCodeStale(
        f"the {driver} pipeline rejected its set-up (vertex counts, modes, work sizes or a "
        f"missing generated function); {_STALE}",
        **ctx,
    )
