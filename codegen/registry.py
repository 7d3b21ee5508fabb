"""The generated artifacts and the modules whose ``functions(cfg)`` each emits (order fixes the C order).

Each artifact is generated into its own folder with its own manifest and compiled into its own library, so the
core library (α*, the 2D and 3D projections and drivers) regenerates without any robot package, and a robot
model (the Franka terms, which need ``example-robot-data``) is regenerated and rebuilt on its own:

============  ====================  ==========================  ===========================
artifact      folder                library                     model (symbol/file prefix)
============  ====================  ==========================  ===========================
``core``      ``generated/``        ``build/libdpcbf.so``        ``dpcbf``
``franka``    ``generated/franka/`` ``build/libdpcbf_franka.so`` ``dpcbf_franka``
============  ====================  ==========================  ===========================

``source_globs`` (relative to the repository) are the files whose content decides an artifact's code; the
manifest records them so the runtime's staleness check looks at the same set, and ``not_emitted`` removes
files a glob matches that never feed this artifact (reference solvers, the other artifacts' modules).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, replace

import casadi as cs

from codegen.config import CodegenConfig


@dataclass(frozen=True)
class Artifact:
    """One generated artifact (table in the module docstring).

    Attributes
    ----------
    name : str
        ``python -m codegen --artifact NAME``; the runtime's ``load_library(NAME)``.
    subdir : str
        Folder below the generated root ("" = the root itself).
    model : str
        Prefix of every emitted symbol and file, and the library's name ``lib<model>.so``.
    modules : tuple[str, ...]
        Codegen modules whose ``functions(cfg)`` are emitted, in this order.
    drivers : bool
        Whether the hand-written C drivers of ``codegen/csrc`` and the config header are part of it.
    source_globs, not_emitted : tuple[str, ...]
        The symbolic sources of this artifact (module docstring).
    """

    name: str
    subdir: str
    model: str
    modules: tuple[str, ...]
    drivers: bool
    source_globs: tuple[str, ...]
    not_emitted: tuple[str, ...] = ()


CORE = Artifact(
    name="core", subdir="", model="dpcbf",
    modules=("codegen.min_scaling", "codegen.projection2d", "codegen.projection3d"),
    drivers=True,
    source_globs=("codegen/*.py", "codegen/csrc/*.[ch]"),
    not_emitted=("codegen/reference.py", "codegen/franka.py", "codegen/exact.py"),
)
FRANKA = Artifact(
    name="franka", subdir="franka", model="dpcbf_franka",
    modules=("codegen.franka",),
    drivers=False,
    # the model, the URDF pin it is written for, and the generator machinery it shares with the core
    source_globs=("codegen/franka.py", "codegen/exact.py", "runtime/robots/urdf.py", "codegen/__init__.py",
                  "codegen/config.py", "codegen/emit.py", "codegen/registry.py"),
)
ARTIFACTS: dict[str, Artifact] = {a.name: a for a in (CORE, FRANKA)}


def artifact_config(cfg: CodegenConfig, artifact: Artifact) -> CodegenConfig:
    """``cfg`` with the artifact's model prefix."""
    return replace(cfg, model=artifact.model)


def all_functions(cfg: CodegenConfig, artifact: Artifact = CORE) -> list[cs.Function]:
    """Collect every function of one artifact, checking names are model-prefixed and unique.

    ``cfg.model`` must be the artifact's model (see :func:`artifact_config`).
    """
    if cfg.model != artifact.model:
        raise ValueError(f"artifact {artifact.name!r} emits with model {artifact.model!r}, got {cfg.model!r}")
    out: list[cs.Function] = []
    seen: set[str] = set()
    for mod_name in artifact.modules:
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
