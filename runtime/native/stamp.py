"""Build stamps: the size and sha256 of a compiled library, recorded at build and verified before ``dlopen``.

A damaged shared object must never reach the dynamic loader: a truncated ELF file can kill the process with
SIGBUS when its missing pages are touched, and a text or empty file raises a raw ``OSError``. The builder
(:mod:`runtime.native.build`) writes ``<library>.stamp.json`` next to the library after it is in place; the
loader (:mod:`runtime.native.library`) checks the file against it first and raises a typed error naming the
fix, and ``make build`` (which always runs the builder) rebuilds whenever the check fails.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from runtime.errors import CorruptArtifactError, GeneratedCodeMissing, GeneratedCodeStale

STAMP_SUFFIX = ".stamp.json"
STAMP_VERSION = 1
FIX = "run `make build` (installed: `python -m runtime.native.build`)"


def stamp_path(library: Path) -> Path:
    """The stamp file beside ``library``."""
    return library.with_name(library.name + STAMP_SUFFIX)


def _digest(path: Path) -> tuple[int, str]:
    data = path.read_bytes()
    return len(data), hashlib.sha256(data).hexdigest()


def write_stamp(library: Path, manifest: dict[str, Any], compiler: str, cflags: list[str]) -> dict[str, Any]:
    """Record ``library``'s size and sha256 (and what it was built from) atomically; return the stamp."""
    size, sha = _digest(library)
    stamp = {
        "stamp_version": STAMP_VERSION, "library": library.name, "size": size, "sha256": sha,
        "manifest_hash": manifest["hash"], "compiler": compiler, "cflags": list(cflags),
    }
    target = stamp_path(library)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(stamp, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, target)
    return stamp


def read_stamp(library: Path) -> dict[str, Any]:
    """The stamp of ``library``.

    Raises
    ------
    GeneratedCodeStale
        No stamp (built by something else than the builder, or before stamps existed).
    CorruptArtifactError
        The stamp is not a valid stamp (truncated, edited).
    """
    path = stamp_path(library)
    if not path.is_file():
        raise GeneratedCodeStale(f"library has no build stamp {path.name}; {FIX}", path=str(library))
    try:
        stamp = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise CorruptArtifactError(f"build stamp {path.name} is damaged ({exc}); {FIX}",
                                   path=str(path)) from None
    keys = ("stamp_version", "size", "sha256", "manifest_hash")
    if not isinstance(stamp, dict) or any(k not in stamp for k in keys) or \
            stamp["stamp_version"] != STAMP_VERSION:
        raise CorruptArtifactError(f"build stamp {path.name} is not a valid stamp; {FIX}", path=str(path))
    return stamp


def verify_library(library: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """Check ``library`` against its stamp and the manifest before it is loaded; return the stamp.

    Raises
    ------
    GeneratedCodeMissing
        The library does not exist.
    CorruptArtifactError
        Empty, truncated or overwritten (size or sha256 differs from the stamp), or a damaged stamp.
    GeneratedCodeStale
        No stamp, or the stamp says the library was built from another manifest.
    """
    if not library.is_file():
        raise GeneratedCodeMissing(f"compiled library not found; {FIX}", path=str(library))
    stamp = read_stamp(library)
    size, sha = _digest(library)
    if size == 0 or size != stamp["size"] or sha != stamp["sha256"]:
        raise CorruptArtifactError(
            f"compiled library is damaged (size or sha256 differs from its build stamp); {FIX}",
            path=str(library), size=size, stamped_size=stamp["size"],
        )
    if stamp["manifest_hash"] != manifest["hash"]:
        raise GeneratedCodeStale(
            f"library was built from other generated code; {FIX}",
            library_hash=str(stamp["manifest_hash"])[:12], manifest_hash=str(manifest["hash"])[:12],
        )
    return stamp


def needs_build(library: Path, manifest: dict[str, Any], compiler: str, cflags: list[str]) -> str | None:
    """Why ``library`` must be (re)built, or ``None`` if it verifies and was built with these flags."""
    try:
        stamp = verify_library(library, manifest)
    except (GeneratedCodeMissing, GeneratedCodeStale) as exc:
        return str(exc).split(";")[0]  # the reason, without the fix (the caller is the fix)
    if stamp.get("compiler") != compiler or stamp.get("cflags") != list(cflags):
        return "compiler or flags changed"
    return None
