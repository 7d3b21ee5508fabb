"""dpcbf runtime: numpy + ctypes + OSQP. Never imports CasADi.

Layers (each imports only the ones above it):

- :mod:`runtime.native` — where generated code lives, its manifest, the C signature table, loading, building;
- :mod:`runtime.geometry` — polygon checks and padding, hulls, polytopes, rotations, exact distances;
- :mod:`runtime.solver` — the minimum scaling factor α* and its KKT sensitivity (problem 8, eqs. 11–13);
- :mod:`runtime.barriers` — h = α* − α0 along the relative velocity in 2D and 3D (eqs. 33–38, 42);
- :mod:`runtime.control` — the CBF-QP safety filter (eqs. 6–7, 40–41, OSQP);
- :mod:`runtime.robots` — generated robot models (the Franka of Simulation 2).

The names below are the public API. Each is imported on first access, so ``import runtime`` (and importing
one layer, as ``codegen`` imports :mod:`runtime.robots.urdf`) reads no generated code and loads no library.
"""

from __future__ import annotations

import importlib
from typing import Any

from runtime.errors import DpcbfError

__version__ = "0.1.0"

# public name → module that defines it (imported on first access)
_LAZY: dict[str, str] = {
    "MinScaling": "runtime.solver.min_scaling",
    "MinScalingBatch": "runtime.solver.min_scaling",
    "MinScalingSolver": "runtime.solver.min_scaling",
    "lse_offset": "runtime.solver.min_scaling",
    "min_scaling": "runtime.solver.min_scaling",
    "Alpha0Schedule": "runtime.barriers.barrier",
    "BodyGradient": "runtime.barriers.barrier",
    "BodyRates": "runtime.barriers.barrier",
    "CbfEvaluation": "runtime.barriers.barrier",
    "lie_derivatives": "runtime.barriers.barrier",
    "DirectionalProjectionCbf": "runtime.barriers.cbf",
    "DirectionalProjectionCbf2D": "runtime.barriers.cbf2d",
    "DirectionalProjectionCbf3D": "runtime.barriers.cbf3d",
    "LatchedBarrier": "runtime.barriers.trigger",
    "BodyState": "runtime.control",
    "CbfProblem": "runtime.control",
    "CbfQpController": "runtime.control",
    "ObstacleTerm": "runtime.control",
    "QpSolution": "runtime.control",
    "StepRecord": "runtime.control",
    "ConvexPolytope": "runtime.geometry.polytope",
    "rectangle": "runtime.geometry.polygon2d",
    "world_vertices": "runtime.geometry.polygon2d",
    "FrankaModel": "runtime.robots.franka",
    "load_library": "runtime.native.library",
}

__all__ = ["DpcbfError", "__version__", *sorted(_LAZY)]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'runtime' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
