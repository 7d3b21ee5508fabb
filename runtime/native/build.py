"""``python -m runtime.native.build [--artifact NAME] [--force]``: compile generated code (``make build``).

Needs a C compiler, not CasADi. Each artifact (``core``: ``generated/`` → ``build/libdpcbf.so``; ``franka``:
``generated/franka/`` → ``build/libdpcbf_franka.so``) is built from its own manifest; the command builds every
artifact whose generated code is present (the core must be), and only those whose library fails its build
stamp (missing, damaged, from other generated code, other compiler flags: :mod:`runtime.native.stamp`), so
``make build`` always runs it and repairs a damaged library. The compiler and flags come from the manifest; a
compile error always raises :class:`BuildError` with the compiler's full output. The library is written
atomically, then its stamp.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from runtime.errors import BuildError
from runtime.native.artifacts import ARTIFACTS, artifact_dir
from runtime.native.drivers import driver_dir, driver_files
from runtime.native.manifest import MANIFEST, check_generated_files, read_manifest
from runtime.native.paths import build_dir, generated_dir
from runtime.native.stamp import needs_build, write_stamp


def library_path(man: dict[str, Any], out_dir: Path | None = None) -> Path:
    return (out_dir or build_dir()) / str(man["build"]["library"])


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
        "-I", str(gen_dir), *(["-I", str(driver_dir(man))] if drivers else []), "-o", str(tmp), *b["libs"],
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
    write_stamp(target, man, compiler, b["cflags"])
    return target


def build_if_needed(
    gen_dir: Path | None = None, out_dir: Path | None = None, cc: str | None = None, force: bool = False,
    announce: bool = False,
) -> tuple[Path, str | None]:
    """Build one artifact's library unless it verifies against its stamp; return (path, why it was built).

    ``announce`` prints one line to stderr before compiling (the runtime's first-use build). Concurrent
    callers are serialised by a lock file in the build folder.
    """
    gen_dir = gen_dir or generated_dir()
    out_dir = out_dir or build_dir()
    man = read_manifest(gen_dir)
    target = library_path(man, out_dir)
    compiler = cc or os.environ.get("CC") or man["build"]["cc"]
    out_dir.mkdir(parents=True, exist_ok=True)
    with _lock(out_dir / f".{target.name}.lock"):
        why = "--force" if force else needs_build(target, man, compiler, man["build"]["cflags"])
        if why is None:
            return target, None
        if announce:
            print(f"dpcbf: compiling {target.name} from {gen_dir} into {out_dir} with {compiler} "
                  f"(first use or rebuild: {why}) ...", file=sys.stderr, flush=True)
        build(gen_dir, out_dir, cc)
    return target, why


@contextmanager
def _lock(path: Path) -> Iterator[None]:
    """An exclusive ``flock`` on ``path`` for the duration of a with-block (POSIX; threads too, since each
    call opens its own file description)."""
    import fcntl

    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m runtime.native.build", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--generated", type=Path, default=None, help="generated root (default: generated/)")
    p.add_argument("--out", type=Path, default=None, help="build folder (default: build/)")
    p.add_argument("--artifact", action="append", choices=sorted(ARTIFACTS), default=None,
                   help="artifact to build (repeatable; default: every one whose generated code is present)")
    p.add_argument("--force", action="store_true", help="rebuild even if the library verifies")
    args = p.parse_args(argv)
    root = args.generated or generated_dir()
    present = [n for n in ARTIFACTS if n == "core" or (artifact_dir(n, root) / MANIFEST).is_file()]
    names = args.artifact or present
    for name in names:
        t0 = time.perf_counter()
        path, why = build_if_needed(artifact_dir(name, root), args.out, force=args.force)
        if why is None:
            print(f"{path} is up to date (size and sha256 match its build stamp)")
        else:
            print(f"built {path} ({why}; {time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
