"""Missing or stale generated code is detected, not guessed; compiler errors always raise."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from runtime.errors import BuildError, GeneratedCodeMissing, GeneratedCodeStale
from runtime.native.build import build
from runtime.native.library import Library
from runtime.native.paths import REPO_ROOT

# each test compiles the whole library (~5 s)
pytestmark = pytest.mark.slow


@pytest.fixture
def workspace(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Path]:
    """A private copy of generated/ and of the symbolic sources, with its own build folder."""
    gen = tmp_path / "generated"
    shutil.copytree(REPO_ROOT / "generated", gen)
    src = tmp_path / "src"
    shutil.copytree(REPO_ROOT / "codegen", src / "codegen", ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path / "build"
    monkeypatch.setenv("DPCBF_SOURCE_ROOT", str(src))
    return {"gen": gen, "src": src, "out": out}


def _load(ws: dict[str, Path]) -> Library:
    return Library(ws["gen"], ws["out"] / "libdpcbf.so")


def test_fresh_build_loads(workspace) -> None:
    build(workspace["gen"], workspace["out"])
    lib = _load(workspace)
    assert lib.driver("manifest_hash")().decode() == lib.manifest["hash"]


def test_missing_manifest(workspace) -> None:
    (workspace["gen"] / "manifest.json").unlink()
    with pytest.raises(GeneratedCodeMissing, match="make generate"):
        _load(workspace)


def test_missing_library(workspace) -> None:
    with pytest.raises(GeneratedCodeMissing, match="make build"):
        _load(workspace)


def test_edited_symbolic_source_is_stale(workspace) -> None:
    build(workspace["gen"], workspace["out"])
    p = workspace["src"] / "codegen" / "polygon.py"
    p.write_text(p.read_text() + "\n# an edit\n")
    with pytest.raises(GeneratedCodeStale, match="make generate") as exc:
        _load(workspace)
    assert "codegen/polygon.py" in exc.value.context["changed"]


def test_new_symbolic_source_is_stale(workspace) -> None:
    build(workspace["gen"], workspace["out"])
    (workspace["src"] / "codegen" / "new_shape.py").write_text("x = 1\n")
    with pytest.raises(GeneratedCodeStale) as exc:
        _load(workspace)
    assert "codegen/new_shape.py" in exc.value.context["added"]


def test_hand_edited_generated_file_is_stale(workspace) -> None:
    build(workspace["gen"], workspace["out"])
    p = workspace["gen"] / "dpcbf_contract.c"
    p.write_text(p.read_text() + "\n/* edit */\n")
    with pytest.raises(GeneratedCodeStale, match="dpcbf_contract.c"):
        _load(workspace)


def test_edited_driver_source_is_stale_at_load_and_build(workspace) -> None:
    """The drivers compile from codegen/csrc (not copied into generated/): an edit there is still caught."""
    build(workspace["gen"], workspace["out"])
    p = workspace["src"] / "codegen" / "csrc" / "dp2d.c"
    p.write_text(p.read_text() + "\n/* edit */\n")
    with pytest.raises(GeneratedCodeStale, match="make generate") as exc:
        _load(workspace)
    assert "codegen/csrc/dp2d.c" in exc.value.context["changed"]
    with pytest.raises(GeneratedCodeStale, match="driver sources changed") as exc:
        build(workspace["gen"], workspace["out"])
    assert exc.value.context["changed"] == ["codegen/csrc/dp2d.c"]


def test_library_from_other_generation_is_stale(workspace) -> None:
    build(workspace["gen"], workspace["out"])
    man_path = workspace["gen"] / "manifest.json"
    man = json.loads(man_path.read_text())
    man["hash"] = "0" * 64  # as if generated again after the library was built
    man_path.write_text(json.dumps(man))
    with pytest.raises(GeneratedCodeStale, match="make build"):
        _load(workspace)


def test_compiler_error_raises_with_output(workspace) -> None:
    p = workspace["gen"] / "dpcbf_meta.c"
    p.write_text(p.read_text() + "\nthis is not C;\n")
    man_path = workspace["gen"] / "manifest.json"
    man = json.loads(man_path.read_text())
    from runtime.native.manifest import sha256_file

    man["files"]["dpcbf_meta.c"] = sha256_file(p)
    man_path.write_text(json.dumps(man))
    with pytest.raises(BuildError, match="error") as exc:
        build(workspace["gen"], workspace["out"])
    assert "dpcbf_meta.c" in str(exc.value)
    assert not list(workspace["out"].glob("*.so"))


def test_committed_generated_code_matches_codegen(tmp_path: Path) -> None:
    """What `make check-generated` checks: regenerating every artifact gives byte-identical files."""
    from codegen.emit import generate_all

    generate_all(tmp_path)
    committed = REPO_ROOT / "generated"
    rel = sorted(p.relative_to(committed) for p in committed.rglob("*") if p.is_file())
    for r in rel:
        assert (tmp_path / r).read_bytes() == (committed / r).read_bytes(), f"{r} is stale: run make generate"
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file()) == rel
