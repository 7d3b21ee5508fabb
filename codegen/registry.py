"""Modules whose ``functions(cfg)`` are emitted. Order fixes the order in the generated C."""

from __future__ import annotations

import importlib

import casadi as cs

from codegen.config import CodegenConfig

MODULES: tuple[str, ...] = (
    "codegen.min_scaling",
    "codegen.projection2d",
    "codegen.projection3d",
    "codegen.franka",
)


def all_functions(cfg: CodegenConfig) -> list[cs.Function]:
    """Collect every function to emit, checking names are model-prefixed and unique."""
    out: list[cs.Function] = []
    seen: set[str] = set()
    for mod_name in MODULES:
        mod = importlib.import_module(mod_name)
        for f in mod.functions(cfg):
            name = f.name()
            if not name.startswith(cfg.model + "_"):
                raise ValueError(f"{mod_name}: function {name!r} lacks the model prefix {cfg.model!r}")
            if name in seen:
                raise ValueError(f"{mod_name}: duplicate function name {name!r}")
            seen.add(name)
            out.append(f)
    return out
