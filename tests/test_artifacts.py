"""The generated artifacts (issue 8 item 5): the core and the Franka model each have their own folder,
manifest, sources and library; the core regenerates without any robot package; the URDF pin and the
dependency's version agree; the installed-wheel layout of the paths."""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import tomllib

from codegen.registry import ARTIFACTS as CODEGEN_ARTIFACTS
from runtime.errors import GeneratedCodeStale, InvalidParameterError
from runtime.native import paths
from runtime.native.artifacts import ARTIFACTS, artifact_dir
from runtime.native.library import auto_build
from runtime.native.manifest import check_sources, read_manifest
from runtime.native.paths import REPO_ROOT
from runtime.robots import urdf


def test_runtime_and_codegen_agree_on_the_artifacts() -> None:
    assert ARTIFACTS == {a.name: a.subdir for a in CODEGEN_ARTIFACTS.values()}
    for name, spec in CODEGEN_ARTIFACTS.items():
        man = read_manifest(artifact_dir(name, REPO_ROOT / "generated"))
        assert (man["artifact"], man["model"]) == (name, spec.model)
        assert man["build"]["library"] == f"lib{spec.model}.so"
        assert all(f.startswith(spec.model + "_") for f in man["functions"])
    with pytest.raises(InvalidParameterError, match="artifact"):
        artifact_dir("panda")


def test_franka_manifest_records_the_pinned_urdf() -> None:
    man = read_manifest(REPO_ROOT / "generated" / "franka")
    assert man["inputs"]["urdf"] == {"distribution": "example-robot-data", "version": urdf.URDF_VERSION,
                                     "path": urdf.URDF_IN_DISTRIBUTION, "sha256": urdf.URDF_SHA256}
    assert read_manifest(REPO_ROOT / "generated")["inputs"] == {}  # the core needs no robot description


def test_dependency_pin_matches_the_urdf_hash() -> None:
    """pyproject pins exactly the example-robot-data version whose panda.urdf has the pinned sha256."""
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
    specs = [d for deps in project["optional-dependencies"].values() for d in deps
             if d.startswith("example-robot-data")]
    assert specs and set(specs) == {f"example-robot-data=={urdf.URDF_VERSION}"}
    assert importlib.metadata.version("example-robot-data") == urdf.URDF_VERSION
    assert urdf.pinned_urdf() == urdf.urdf_path()  # the installed file has the pinned hash


def test_editing_the_franka_model_does_not_stale_the_core(tmp_path: Path) -> None:
    for d in ("codegen", "runtime/robots"):
        shutil.copytree(REPO_ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__"))
    core = read_manifest(REPO_ROOT / "generated")
    franka = read_manifest(REPO_ROOT / "generated" / "franka")
    check_sources(core, tmp_path)
    check_sources(franka, tmp_path)
    p = tmp_path / "codegen" / "franka.py"
    p.write_text(p.read_text() + "\n# an edit\n")
    check_sources(core, tmp_path)  # the core does not depend on the robot model
    with pytest.raises(GeneratedCodeStale) as exc:
        check_sources(franka, tmp_path)
    assert exc.value.context["changed"] == ["codegen/franka.py"]
    u = tmp_path / "runtime" / "robots" / "urdf.py"
    p.write_text((REPO_ROOT / "codegen" / "franka.py").read_text())
    u.write_text(u.read_text() + "\n# another pin\n")
    with pytest.raises(GeneratedCodeStale):
        check_sources(franka, tmp_path)
    q = tmp_path / "codegen" / "polygon.py"
    q.write_text(q.read_text() + "\n# an edit\n")
    with pytest.raises(GeneratedCodeStale):
        check_sources(core, tmp_path)


BLOCK_ROBOTS = textwrap.dedent(
    """
    import importlib.metadata as md, sys
    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in ("example_robot_data", "pinocchio", "cmeel") or name == "codegen.franka":
                raise ImportError(f"{name} is blocked in this test")
    sys.meta_path.insert(0, Block())
    real = md.distribution
    def distribution(name):
        if name.replace("_", "-") == "example-robot-data":
            raise md.PackageNotFoundError(name)
        return real(name)
    md.distribution = distribution
    from codegen.__main__ import main
    """
)


def test_core_generation_needs_no_robot_package(tmp_path: Path) -> None:
    """`python -m codegen --artifact core` with example-robot-data (and pinocchio) unavailable gives the
    committed core code byte for byte; generating the Franka artifact then fails with a typed error."""
    script = BLOCK_ROBOTS + textwrap.dedent(
        f"""
        main(["--artifact", "core", "--out", {str(tmp_path / "core")!r}])
        assert "codegen.franka" not in sys.modules
        try:
            main(["--artifact", "franka", "--out", {str(tmp_path / "all")!r}])
        except ImportError as exc:
            print("FRANKA BLOCKED", exc)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=REPO_ROOT,
                          env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "FRANKA BLOCKED" in proc.stdout
    committed = REPO_ROOT / "generated"
    files = sorted(p.name for p in committed.iterdir() if p.is_file())
    assert sorted(p.name for p in (tmp_path / "core").iterdir()) == files
    for name in files:
        assert (tmp_path / "core" / name).read_bytes() == (committed / name).read_bytes(), name


def test_missing_urdf_distribution_is_a_typed_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(urdf.importlib.metadata, "distribution", missing)
    with pytest.raises(urdf.RobotDescriptionError, match="example-robot-data==6.0.0"):
        urdf.urdf_path()


def test_installed_layout(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Without a checkout: package data in runtime/_generated, library in runtime/_build or, when the package
    folder is read-only, a per-user cache folder; no source check; first-use build on."""
    for k in ("DPCBF_GENERATED_DIR", "DPCBF_BUILD_DIR", "DPCBF_SOURCE_ROOT", "DPCBF_AUTO_BUILD"):
        monkeypatch.delenv(k, raising=False)
    assert paths.is_checkout() and not auto_build()
    monkeypatch.setattr(paths, "is_checkout", lambda: False)
    import runtime.native.library as library

    monkeypatch.setattr(library, "is_checkout", lambda: False)
    assert paths.generated_dir() == paths.PACKAGE_ROOT / "_generated"
    assert paths.source_root() is None and auto_build()
    monkeypatch.setattr(paths, "_writable", lambda folder: folder == paths.INSTALLED_BUILD)
    assert paths.build_dir() == paths.INSTALLED_BUILD
    monkeypatch.setattr(paths, "_writable", lambda folder: False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert paths.build_dir().parent == tmp_path / "dpcbf"
    monkeypatch.setenv("DPCBF_AUTO_BUILD", "0")
    assert not auto_build()


def test_writable_probe(tmp_path: Path) -> None:
    assert paths._writable(tmp_path / "new" / "folder")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert not paths._writable(blocker / "sub")  # a file is in the way: cannot create the folder



@pytest.mark.parametrize("cc", ["false", "no-such-compiler-dpcbf"])
def test_first_use_build_compiler_failure_raises_build_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                              cc: str) -> None:
    """The installed runtime's first-use build: a failing or missing compiler is a BuildError, and nothing
    half-built is left to load."""
    from runtime.errors import BuildError
    from runtime.native.library import load_library

    gen = tmp_path / "generated"
    shutil.copytree(REPO_ROOT / "generated", gen)
    monkeypatch.setenv("DPCBF_GENERATED_DIR", str(gen))
    monkeypatch.setenv("DPCBF_BUILD_DIR", str(tmp_path / "out"))
    monkeypatch.setenv("DPCBF_AUTO_BUILD", "1")
    monkeypatch.setenv("CC", cc)
    with pytest.raises(BuildError, match="compil"):
        load_library()
    assert not [p.name for p in (tmp_path / "out").iterdir() if p.name.startswith("libdpcbf")]


def test_builder_needs_only_the_core(tmp_path: Path, lib, capsys: pytest.CaptureFixture[str]) -> None:
    """`python -m runtime.native.build` on a generated root without the Franka artifact builds (here: finds
    up to date) the core and does not ask for the Franka model."""
    from runtime.native.build import main
    from runtime.native.paths import build_dir

    gen = tmp_path / "generated"
    shutil.copytree(REPO_ROOT / "generated", gen, ignore=shutil.ignore_patterns("franka"))
    out = tmp_path / "build"
    out.mkdir()
    for name in ("libdpcbf.so", "libdpcbf.so.stamp.json"):
        shutil.copy2(build_dir() / name, out / name)
    assert main(["--generated", str(gen), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "libdpcbf.so is up to date" in printed and "franka" not in printed


def test_generation_reads_no_generated_code(tmp_path: Path) -> None:
    """Regenerating must work when generated/ is missing or damaged: nothing codegen imports (it uses
    ``runtime.robots.urdf``) may read the manifest or load a library."""
    env = {**os.environ, "DPCBF_GENERATED_DIR": str(tmp_path / "absent"),
           "DPCBF_BUILD_DIR": str(tmp_path / "build")}
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "codegen", "--out", str(out)], env=env, capture_output=True,
                          text=True, cwd=Path(__file__).resolve().parent.parent)
    assert proc.returncode == 0, proc.stderr
    assert (out / "manifest.json").is_file() and (out / "franka" / "manifest.json").is_file()
