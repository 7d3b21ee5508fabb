"""On-disk cache of evaluation records, keyed by (scene seed, run, code hash) (issue 11 item 4).

The code hash is the SHA-256 of every source file that can change a record: the runtime, the generated
code's manifests, Simulation 1, the suite and the evaluation's run code (not its report and figures, so
that editing the report recomputes nothing). A run's key adds its seed and its full definition (name,
scenario overrides, noise level), so a changed method or scene recomputes only that method or scene.
Records that raised are not cached (they are rerun).
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
#: Globs (relative to the repository root) whose contents enter the code hash.
SOURCES = ("runtime/**/*.py", "generated/**/manifest.json", "sims/mobile/*.py", "sims/mobile/*.json",
           "sims/suite/*.py", "sims/config/*.py", "sims/*.py", "sims/eval/noise.py", "sims/eval/methods.py",
           "sims/eval/run.py")


@lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 (hex, first 16) over the :data:`SOURCES` files' paths and contents, in sorted order."""
    h = hashlib.sha256()
    files = sorted({p for g in SOURCES for p in ROOT.glob(g) if p.is_file()})
    for p in files:
        h.update(str(p.relative_to(ROOT)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def run_key(seed: int, run: Any) -> str:
    """Cache key of one (seed, run) under the current code."""
    spec = json.dumps({"seed": seed, "name": run.name, "overrides": run.overrides, "use_cbf": run.use_cbf,
                       "noise": getattr(run, "noise", "0"), "code": code_hash()}, sort_keys=True)
    return hashlib.sha256(spec.encode()).hexdigest()[:24]


class Cache:
    """Records stored as ``DIR/<key>.json``."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)

    def get(self, seed: int, run: Any) -> dict[str, Any] | None:
        p = self.folder / f"{run_key(seed, run)}.json"
        if not p.exists():
            return None
        try:
            rec: dict[str, Any] = json.loads(p.read_text())
        except json.JSONDecodeError:  # a file cut short by an interrupted run: recompute it
            return None
        return rec

    def put(self, rec: dict[str, Any], run: Any) -> None:
        if rec.get("error") is not None:
            return
        p = self.folder / f"{run_key(rec['seed'], run)}.json"
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(rec))
        tmp.replace(p)
