"""A damaged library or manifest never kills the process (issue 10 item 2): the library is checked against
its build stamp (size, sha256) before ``dlopen`` and every damage raises a typed error naming the fix; the
builder, which ``make build`` always runs, repairs it. Every case works on copies in a temporary folder."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from runtime.errors import CorruptArtifactError, GeneratedCodeMissing, GeneratedCodeStale
from runtime.native.build import build_if_needed
from runtime.native.library import Library
from runtime.native.paths import REPO_ROOT, build_dir
from runtime.native.stamp import needs_build, stamp_path, verify_library, write_stamp

LIB = "libdpcbf.so"


@pytest.fixture
def ws(tmp_path: Path, lib) -> dict[str, Path]:
    """Copies of generated/ and of the built core library with its stamp (no compile)."""
    gen = tmp_path / "generated"
    shutil.copytree(REPO_ROOT / "generated", gen)
    out = tmp_path / "build"
    out.mkdir()
    for name in (LIB, LIB + ".stamp.json"):
        shutil.copy2(build_dir() / name, out / name)
    return {"gen": gen, "out": out, "lib": out / LIB}


def _load(ws: dict[str, Path]) -> Library:
    return Library(ws["gen"], ws["lib"])


def test_intact_copy_loads_and_needs_no_build(ws) -> None:
    lib = _load(ws)
    assert lib.driver("manifest_hash")().decode() == lib.manifest["hash"]
    assert needs_build(ws["lib"], lib.manifest, "gcc", lib.manifest["build"]["cflags"]) is None


@pytest.mark.parametrize("damage", ["truncated", "text", "empty", "flipped byte"])
def test_damaged_library_raises_typed_error(ws, damage: str) -> None:
    data = ws["lib"].read_bytes()
    ws["lib"].write_bytes({
        "truncated": data[: len(data) // 3],
        "text": b"this is not a shared object\n",
        "empty": b"",
        "flipped byte": data[:1000] + bytes([data[1000] ^ 0xFF]) + data[1001:],
    }[damage])
    with pytest.raises(CorruptArtifactError, match="make build"):
        _load(ws)


def test_loader_rejection_is_typed_even_with_a_matching_stamp(ws) -> None:
    """A text file stamped as if it were the build (e.g. a stamp written by hand): dlopen's OSError becomes a
    typed error naming the fix."""
    ws["lib"].write_bytes(b"not an ELF file\n")
    man = json.loads((ws["gen"] / "manifest.json").read_text())
    write_stamp(ws["lib"], man, "gcc", man["build"]["cflags"])
    with pytest.raises(GeneratedCodeStale, match="dynamic loader rejected.*make build"):
        _load(ws)


def test_missing_library_and_stamp(ws) -> None:
    stamp_path(ws["lib"]).unlink()
    with pytest.raises(GeneratedCodeStale, match="no build stamp.*make build"):
        _load(ws)
    ws["lib"].unlink()
    with pytest.raises(GeneratedCodeMissing, match="make build"):
        _load(ws)


@pytest.mark.parametrize("stamp", ['{"size": 3', "[]", '{"stamp_version": 1}'])
def test_damaged_stamp_raises_typed_error(ws, stamp: str) -> None:
    stamp_path(ws["lib"]).write_text(stamp)
    with pytest.raises(CorruptArtifactError, match="stamp.*make build"):
        _load(ws)


def test_stamp_from_other_generated_code_is_stale(ws) -> None:
    p = stamp_path(ws["lib"])
    st = json.loads(p.read_text())
    st["manifest_hash"] = "0" * 64
    p.write_text(json.dumps(st))
    with pytest.raises(GeneratedCodeStale, match="other generated code"):
        _load(ws)


@pytest.mark.parametrize("content", ["truncated", "not an object", "binary"])
def test_damaged_manifest_raises_typed_error(ws, content: str) -> None:
    p = ws["gen"] / "manifest.json"
    text = p.read_bytes()
    p.write_bytes({"truncated": text[: len(text) // 2], "not an object": b"[1, 2]",
                   "binary": b"\xff\xfe\x00garbage"}[content])
    with pytest.raises(CorruptArtifactError, match="manifest.json.*make generate"):
        _load(ws)


def test_truncated_library_does_not_kill_the_process(ws) -> None:
    """The reproduction of the issue (first third of the library → SIGBUS) in a child process."""
    data = ws["lib"].read_bytes()
    ws["lib"].write_bytes(data[: len(data) // 3])
    script = textwrap.dedent(f"""
        from pathlib import Path
        from runtime.errors import CorruptArtifactError
        from runtime.native.library import Library
        try:
            Library(Path({str(ws["gen"])!r}), Path({str(ws["lib"])!r}))
        except CorruptArtifactError as exc:
            print("TYPED", exc)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT,
                          env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "TYPED" in proc.stdout and "make build" in proc.stdout


@pytest.mark.slow
def test_builder_repairs_a_truncated_library(ws) -> None:
    data = ws["lib"].read_bytes()
    ws["lib"].write_bytes(data[: len(data) // 3])
    path, why = build_if_needed(ws["gen"], ws["out"])
    assert path == ws["lib"] and why is not None and "damaged" in why
    lib = _load(ws)  # verifies against the new stamp
    assert lib.driver("manifest_hash")().decode() == lib.manifest["hash"]
    assert build_if_needed(ws["gen"], ws["out"])[1] is None  # now up to date: no second compile


@pytest.mark.slow
def test_make_build_repairs_a_damaged_library(tmp_path: Path) -> None:
    """`make build` in a copy of the tree: a truncated library is rebuilt, never "Nothing to be done"."""
    if shutil.which("make") is None:
        pytest.fail("make is needed for `make build` (apt-get install make)")
    tree = tmp_path / "tree"
    for d in ("codegen", "generated", "runtime"):
        shutil.copytree(REPO_ROOT / d, tree / d, ignore=shutil.ignore_patterns("__pycache__"))
    for f in ("Makefile", "pyproject.toml"):
        shutil.copy2(REPO_ROOT / f, tree / f)
    stamp = tmp_path / "venv-stamp"
    stamp.touch()  # stands for .venv/.stamp-install: never install anything from this test
    for m in tree.glob("generated/**/manifest.json"):
        os.utime(m, (stamp.stat().st_mtime + 10,) * 2)  # newer than sources and stamp: no regeneration
    args = ["make", "-C", str(tree), "build", f"PY={sys.executable}", f"STAMP={stamp}"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("DPCBF_")}
    first = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stdout + first.stderr
    lib = tree / "build" / LIB
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 3])
    second = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "Nothing to be done" not in second.stdout and f"built {lib}" in second.stdout
    assert "codegen" not in first.stdout + second.stdout  # only the builder ran
    man = json.loads((tree / "generated" / "manifest.json").read_text())
    verify_library(lib, man)  # size and sha256 match the new stamp
    assert lib.stat().st_size == len(data)
    third = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
    assert "is up to date" in third.stdout and "built " not in third.stdout
