"""Barriers: h = α* − α0 along the relative velocity (eqs. 33–38, 42) in 2D and 3D.

Records and Lie terms (barrier), options, the shared base, the 2D/3D classes, the NumPy 2D reference and
the latched trigger.

Lazy exports (``from runtime.barriers import LatchedBarrier``) keep ``import runtime.barriers`` cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "DirectionalProjectionCbf": "runtime.barriers.cbf",
    "DirectionalProjectionCbf2D": "runtime.barriers.cbf2d",
    "DirectionalProjectionCbf3D": "runtime.barriers.cbf3d",
    "ReferenceCbf2D": "runtime.barriers.reference2d",
    "LatchedBarrier": "runtime.barriers.trigger",
    "extended_trigger": "runtime.barriers.trigger",
    "BarrierOptions": "runtime.barriers.options",
}
__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'runtime.barriers' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
