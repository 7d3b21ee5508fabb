"""Reading and checking ``generated/manifest.json`` without CasADi.

The manifest records a hash of the symbolic sources and options, the CasADi version, each source file's
sha256, each generated file's sha256 and every function's signature. The checks here turn a mismatch into a
:class:`GeneratedCodeStale` that names the command which fixes it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from runtime.errors import CorruptArtifactError, GeneratedCodeMissing, GeneratedCodeStale
from runtime.native.paths import source_root

MANIFEST = "manifest.json"
SUPPORTED_VERSION = 2


def sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_manifest(gen_dir: Path) -> dict[str, Any]:
    """Load the manifest.

    Raises
    ------
    GeneratedCodeMissing
        If there is none.
    CorruptArtifactError
        If it is not a JSON object (truncated or damaged file).
    GeneratedCodeStale
        If its format version differs from this runtime's.
    """
    path = gen_dir / MANIFEST
    if not path.is_file():
        raise GeneratedCodeMissing(
            "no generated code: manifest.json not found; run `make generate` (then `make build`)",
            path=str(path),
        )
    man = _parse(path)
    if man.get("manifest_version") != SUPPORTED_VERSION:
        raise GeneratedCodeStale(
            "manifest format differs from this runtime's; run `make generate && make build`",
            found=man.get("manifest_version"),
            expected=SUPPORTED_VERSION,
        )
    return man


def _parse(path: Path) -> dict[str, Any]:
    """The manifest's JSON object, or a typed error for a damaged file (never a raw JSONDecodeError)."""
    fix = "run `make generate` (or restore generated/ from version control), then `make build`"
    try:
        man = json.loads(path.read_bytes().decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError is a ValueError
        raise CorruptArtifactError(f"manifest.json is damaged ({exc}); {fix}", path=str(path)) from None
    if not isinstance(man, dict):
        raise CorruptArtifactError(f"manifest.json holds no JSON object; {fix}", path=str(path))
    return man


def check_generated_files(man: dict[str, Any], gen_dir: Path) -> None:
    """Every generated file is present and unchanged since generation."""
    for name, digest in man["files"].items():
        p = gen_dir / name
        if not p.is_file():
            raise GeneratedCodeMissing(f"generated file {name} is missing; run `make generate`", path=str(p))
        if sha256_file(p) != digest:
            raise GeneratedCodeStale(
                f"generated file {name} differs from the manifest (edited by hand?); run `make generate`",
                path=str(p),
            )


def check_sources(man: dict[str, Any], root: Path | None = None) -> None:
    """The symbolic sources, where present (a source checkout), still hash as at generation time."""
    root = root or source_root()
    if root is None or not (root / "codegen").is_dir():
        return  # an install without the generator: nothing to compare against
    listed = set(man["sources"])
    on_disk = {p.relative_to(root).as_posix() for g in man["source_globs"] for p in root.glob(g)}
    changed = sorted(
        rel for rel, digest in man["sources"].items()
        if not (root / rel).is_file() or sha256_file(root / rel) != digest
    )
    added = sorted(on_disk - listed - set(man.get("sources_not_emitted", ())))
    if changed or added:
        raise GeneratedCodeStale(
            "symbolic sources changed since the code was generated; run `make generate && make build`",
            changed=changed,
            added=added,
        )
