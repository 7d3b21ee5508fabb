"""Where the hand-written C drivers are compiled from, and the check that they are the ones generated against.

The drivers are not copied into ``generated/`` (it holds only what a generator wrote): the build compiles
them from ``<source root>/<manifest build.driver_dir>`` (``codegen/csrc`` in a checkout) against the
generated headers. Their sha256 is in the manifest's ``sources`` (they feed the generation hash), so a
changed driver is stale at build time as well as at load time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from runtime.errors import GeneratedCodeMissing, GeneratedCodeStale
from runtime.native.manifest import sha256_file
from runtime.native.paths import PACKAGE_ROOT, source_root


def driver_dir(man: dict[str, Any], root: Path | None = None) -> Path:
    """Folder holding the driver sources named in the manifest: below the source root in a checkout; in an
    installed wheel, ``codegen/csrc`` is package data beside the ``runtime`` package."""
    base = root or source_root() or PACKAGE_ROOT.parent
    return base / str(man["build"]["driver_dir"])


def driver_files(man: dict[str, Any], root: Path | None = None) -> list[Path]:
    """The driver .c files to compile, after checking every driver source (.c and .h) is unchanged; none for
    an artifact without drivers (a robot model)."""
    if not man["build"].get("driver_sources"):
        return []
    d = driver_dir(man, root)
    rel = man["build"]["driver_dir"].rstrip("/") + "/"
    listed = {k[len(rel):]: v for k, v in man["sources"].items() if k.startswith(rel)}
    changed = []
    for name, digest in sorted(listed.items()):
        p = d / name
        if not p.is_file():
            raise GeneratedCodeMissing(f"driver source {name} not found; is the source root right?",
                                       path=str(p))
        if sha256_file(p) != digest:
            changed.append(rel + name)
    if changed:
        raise GeneratedCodeStale(
            "driver sources changed since the code was generated; run `make generate && make build`",
            changed=changed,
        )
    return [d / s for s in man["build"]["driver_sources"]]
