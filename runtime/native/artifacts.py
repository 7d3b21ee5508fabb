"""The generated artifacts the runtime knows, and where each one's generated code lives.

Mirrors ``codegen/registry.py`` (the runtime never imports codegen; ``tests/test_artifacts.py`` checks the two
agree): the ``core`` library (α*, projections, drivers) in the generated root and the ``franka`` model in its
``franka/`` subfolder, each with its own ``manifest.json`` and its own library ``lib<model>.so``.
"""

from __future__ import annotations

from pathlib import Path

from runtime.errors import InvalidParameterError
from runtime.native.paths import generated_dir

#: artifact name -> subfolder of the generated root ("" = the root)
ARTIFACTS: dict[str, str] = {"core": "", "franka": "franka"}


def artifact_dir(name: str, root: Path | None = None) -> Path:
    """Folder of one artifact's generated code and manifest (``root`` defaults to :func:`generated_dir`).

    Raises
    ------
    InvalidParameterError
        If ``name`` is not an artifact.
    """
    if name not in ARTIFACTS:
        raise InvalidParameterError(f"artifact must be one of {sorted(ARTIFACTS)}, got {name!r}",
                                    artifact=name)
    base = root or generated_dir()
    return base / ARTIFACTS[name] if ARTIFACTS[name] else base
