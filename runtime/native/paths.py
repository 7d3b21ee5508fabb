"""Where generated code and the compiled libraries live (overridable for tests and installs).

Two layouts. In a source checkout (``pyproject.toml`` and ``generated/`` beside the ``runtime`` package) the
generated root is ``generated/`` and libraries go to ``build/``; ``make build`` compiles them. In an installed
wheel the generated code is package data in ``runtime/_generated/`` (``pyproject.toml`` maps ``generated/``
there) and the libraries are compiled on first use into ``runtime/_build/`` when the package folder is
writable, else into a per-user cache folder (``$XDG_CACHE_HOME/dpcbf/…``, default ``~/.cache``). Each artifact
(``core``, ``franka``: see :mod:`runtime.native.artifacts`) has its own subfolder of the generated root.
The environment variables ``DPCBF_GENERATED_DIR``, ``DPCBF_BUILD_DIR`` and ``DPCBF_SOURCE_ROOT`` override
all this.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from functools import lru_cache
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
INSTALLED_GENERATED = PACKAGE_ROOT / "_generated"
INSTALLED_BUILD = PACKAGE_ROOT / "_build"


def is_checkout() -> bool:
    """Whether this runtime runs from a source checkout (else from an installed wheel)."""
    return (REPO_ROOT / "pyproject.toml").is_file() and (REPO_ROOT / "generated").is_dir()


def generated_dir() -> Path:
    """Generated root: the core's emitted C and ``manifest.json`` (env ``DPCBF_GENERATED_DIR``)."""
    env = os.environ.get("DPCBF_GENERATED_DIR")
    if env:
        return Path(env)
    return REPO_ROOT / "generated" if is_checkout() else INSTALLED_GENERATED


def build_dir() -> Path:
    """Folder for the compiled libraries (env ``DPCBF_BUILD_DIR``); never committed (module docstring)."""
    env = os.environ.get("DPCBF_BUILD_DIR")
    if env:
        return Path(env)
    if is_checkout():
        return REPO_ROOT / "build"
    if _writable(INSTALLED_BUILD):
        return INSTALLED_BUILD
    return user_cache_dir()


def user_cache_dir() -> Path:
    """Per-user build folder of this installation (read-only package folders), keyed by its location."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    key = hashlib.sha256(str(PACKAGE_ROOT).encode()).hexdigest()[:12]
    return base / "dpcbf" / key


def source_root() -> Path | None:
    """Root of the symbolic sources the manifest's paths are checked against (env ``DPCBF_SOURCE_ROOT``);
    ``None`` in an installed wheel (nothing to compare against)."""
    env = os.environ.get("DPCBF_SOURCE_ROOT")
    if env:
        return Path(env)
    return REPO_ROOT if is_checkout() else None


@lru_cache(maxsize=8)
def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists or can be created, and a file can be written in it (root ignores modes, so
    this tries instead of asking ``os.access``; asked once per process)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe"):
            return True
    except OSError:
        return False
