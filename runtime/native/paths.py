"""Where generated code and the compiled library live (overridable for tests and installs)."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def generated_dir() -> Path:
    """Folder with the emitted C and ``manifest.json`` (env ``DPCBF_GENERATED_DIR``)."""
    return Path(os.environ.get("DPCBF_GENERATED_DIR", REPO_ROOT / "generated"))


def build_dir() -> Path:
    """Folder for build outputs (env ``DPCBF_BUILD_DIR``); never committed."""
    return Path(os.environ.get("DPCBF_BUILD_DIR", REPO_ROOT / "build"))


def source_root() -> Path:
    """Root against which the manifest's symbolic source paths are checked (env ``DPCBF_SOURCE_ROOT``)."""
    return Path(os.environ.get("DPCBF_SOURCE_ROOT", REPO_ROOT))
