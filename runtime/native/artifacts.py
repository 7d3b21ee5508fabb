"""The generated artifacts the runtime knows, and where each one's generated code lives.

Mirrors ``codegen/registry.py`` (the runtime never imports codegen; ``tests/test_artifacts.py`` checks the two
agree): the ``core`` library (α*, projections, drivers) in the generated root and the ``franka`` model in its
``franka/`` subfolder, each with its own ``manifest.json`` and its own library ``lib<model>.so``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from runtime.errors import InvalidParameterError
from runtime.native.paths import generated_dir

if TYPE_CHECKING:
    from runtime.native.library import Library

#: artifact name -> subfolder of the generated root ("" = the root)
ARTIFACTS: dict[str, str] = {"core": "", "franka": "franka"}


def artifact_dir(name: str, root: Path | None = None) -> Path:
    """Folder of one artifact's generated code and manifest (``root`` defaults to :func:`generated_dir`).

    Raises
    ------
    InvalidParameterError
        If ``name`` is not an artifact.
    """
    if not isinstance(name, str) or name not in ARTIFACTS:  # a list or dict would raise TypeError
        raise InvalidParameterError(f"artifact must be one of {sorted(ARTIFACTS)}, got {name!r}",
                                    artifact=name)
    base = root or generated_dir()
    return base / ARTIFACTS[name] if ARTIFACTS[name] else base


def library_arg(value: object, name: str = "library") -> Library:
    """The ``library`` argument of a solver or barrier: a loaded :class:`~runtime.native.library.Library`, or
    the core library for ``None``.

    Raises
    ------
    InvalidParameterError
        ``value`` is something else (a path, a string, an array): it would fail later with an AttributeError.
    """
    from runtime.native.library import Library, load_library

    if value is None:
        return load_library()
    if not isinstance(value, Library):
        raise InvalidParameterError(f"{name} must be a Library from runtime.load_library(), or None",
                                    **{name: type(value).__name__})
    return value
