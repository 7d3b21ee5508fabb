"""dpcbf runtime: numpy + ctypes + OSQP. Never imports CasADi.

Public API: :func:`min_scaling` (α* and its sensitivity), :class:`MinScalingSolver`,
:class:`DirectionalProjectionCbf` (2D/3D barrier), :class:`CbfQpController`, and the error hierarchy in
:mod:`runtime.errors`. Heavy pieces are imported lazily so ``import runtime`` stays cheap.
"""

from __future__ import annotations

from typing import Any

from runtime.errors import DpcbfError
from runtime.min_scaling import MinScaling, MinScalingSolver, lse_offset, min_scaling

__all__ = [
    "CbfQpController",
    "DirectionalProjectionCbf",
    "DpcbfError",
    "MinScaling",
    "MinScalingSolver",
    "lse_offset",
    "min_scaling",
]


def __getattr__(name: str) -> Any:
    if name == "DirectionalProjectionCbf":
        from runtime.cbf import DirectionalProjectionCbf

        return DirectionalProjectionCbf
    if name == "CbfQpController":
        from runtime.cbf_qp import CbfQpController

        return CbfQpController
    raise AttributeError(f"module 'runtime' has no attribute {name!r}")
