"""The barrier drivers' side of the one C↔Python contract (``codegen/contract.py``, read from the manifest).

The argument structs of ``<model>_dp2d_call`` and ``<model>_dp3d_call`` are the ctypes classes the runtime
builds from the manifest's field tables (:mod:`runtime.native.contract`; every field offset is checked
against the compiled library at load). Their result structs are packed doubles, so the barriers read them
through float64 buffers at the indices below, derived from the same tables. Status codes become typed errors
in one place, :meth:`runtime.native.contract.Contract.error`, with the spec's error class and message.
"""

from __future__ import annotations

import ctypes as C
from typing import Any

from runtime.errors import DpcbfError, GeneratedCodeStale
from runtime.native.contract import current

_CONTRACT = current()
_DOUBLE = C.sizeof(C.c_double)

#: ctypes classes of ``dp2d_args`` / ``dp3d_args`` (built from the manifest, checked at load).
Dp2dArgs: type[C.Structure] = _CONTRACT.struct("dp2d_args")
Dp3dArgs: type[C.Structure] = _CONTRACT.struct("dp3d_args")


def _index(struct: str, field: str) -> int:
    """Index of a field of a packed-double result struct in its float64 buffer."""
    return _CONTRACT.offset(struct, field) // _DOUBLE


def _size(struct: str) -> int:
    return C.sizeof(_CONTRACT.struct(struct)) // _DOUBLE


#: ``dp2d_result``: length, index of |v_rel|, start of the gradients (grad_a then grad_b).
DP2D_OUT_SIZE, DP2D_OUT_SPEED, DP2D_OUT_GRAD = (
    _size("dp2d_result"), _index("dp2d_result", "speed"), _index("dp2d_result", "grad_a"))
#: Index of ``dp2d_result.witness_a`` (x, y), followed by ``witness_b`` (x, y).
DP2D_OUT_WITNESS = _index("dp2d_result", "witness_a")
#: The 2D barrier unpacks ``dp2d_result[:DP2D_OUT_SPEED + 1]`` in one ``tolist`` in this order.
DP2D_HEAD = ("h", "alpha", "alpha0", "alpha0_dot", "d_min", "active", "overlap", "speed")
if [_index("dp2d_result", f) for f in DP2D_HEAD] != list(range(len(DP2D_HEAD))):
    raise GeneratedCodeStale("dp2d_result fields are not in the order runtime/barriers/cbf2d.py unpacks; "
                             "update DP2D_HEAD there and here, then run `make generate && make build`")
#: ``dp3d_result``: length, iterations, residual, flags, the two hull sizes.
DP3D_OUT_SIZE, DP3D_OUT_ITER, DP3D_OUT_RESIDUAL, DP3D_OUT_FLAGS, DP3D_OUT_HULLS = (
    _size("dp3d_result"), _index("dp3d_result", "iterations"), _index("dp3d_result", "residual"),
    _index("dp3d_result", "flags"), _index("dp3d_result", "n_hull_a"))
#: Status of ``dp3d_call`` for a rotation that is not proper to 1e-6 (the Python side names it).
DP3D_BAD_ROTATION = _CONTRACT.status["DP3D_BAD_ROTATION"]
#: Solver flag bits after which the next solve starts cold (dual fallback, boundary λ).
FLAG_NO_WARM = _CONTRACT.flags["DUAL_FALLBACK"] | _CONTRACT.flags["BOUNDARY"]


def driver_error(driver: str, status: int, context: dict[str, Any]) -> DpcbfError:
    """The typed error for a nonzero ``status`` of ``<model>_<driver>_call`` ("dp2d" or "dp3d").

    ``context`` holds the values that explain it (state, vertex counts, solver diagnostics); it is attached.
    Positive statuses are α* solver failures (:class:`NotConvergedError` with the reason); shape codes of
    the projected hulls name them; an unknown code means a corrupted or stale set-up.
    """
    ctx = {"status": status, "driver": driver, **context}
    if status > 0:
        ctx["reason"] = _CONTRACT.status_name(status)
    return _CONTRACT.error(status, "projected hull" if driver == "dp3d" else None, **ctx)
