"""``python -m runtime.native.build``: compile ``generated/`` into the shared library (``make build``).

Needs a C compiler, not CasADi. The compiler and flags come from the manifest; a compile error always raises
:class:`BuildError` with the compiler's full output. The library is written atomically.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

from runtime.errors import BuildError
from runtime.native.drivers import driver_dir, driver_files
from runtime.native.manifest import check_generated_files, read_manifest
from runtime.native.paths import build_dir, generated_dir


def library_path(man: dict, out_dir: Path | None = None) -> Path:
    return (out_dir or build_dir()) / man["build"]["library"]


def build(gen_dir: Path | None = None, out_dir: Path | None = None, cc: str | None = None) -> Path:
    """Compile the generated C sources and the hand-written drivers into one shared library (its path)."""
    gen_dir = gen_dir or generated_dir()
    out_dir = out_dir or build_dir()
    man = read_manifest(gen_dir)
    check_generated_files(man, gen_dir)
    drivers = driver_files(man)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = library_path(man, out_dir)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    b = man["build"]
    compiler = cc or os.environ.get("CC") or b["cc"]
    cmd = [
        compiler, *b["cflags"], *[str(gen_dir / s) for s in b["sources"]], *map(str, drivers),
        "-I", str(gen_dir), "-I", str(driver_dir(man)), "-o", str(tmp), *b["libs"],
    ]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise BuildError(f"C compiler {compiler!r} not found", command=shlex.join(cmd)) from exc
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildError(
            f"compiling the generated code failed (exit {proc.returncode}):\n{proc.stdout}{proc.stderr}",
            command=shlex.join(cmd),
        )
    os.replace(tmp, target)
    return target


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m runtime.native.build", description=__doc__)
    p.add_argument("--generated", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    path = build(args.generated, args.out)
    print(f"built {path} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
