"""`pip install .` (not editable) gives a working runtime (issue 8 item 8): the wheel ships the generated code
as package data, and the installed runtime compiles its libraries on first use, with a message, then solves
α* (eq. 32), evaluates a 2D barrier (eq. 42) and the Franka terms — in a fresh venv without CasADi, run from
outside the checkout, whose results match the checkout's to the last bits."""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from runtime.native.paths import REPO_ROOT

pytestmark = pytest.mark.slow

# The runtime's third-party packages (and what osqp imports), given to the fresh venv through a .pth file.
THIRD_PARTY = ("numpy", "scipy", "osqp", "jinja2", "markupsafe", "joblib")

SCRIPT = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path
    try:
        import casadi  # noqa: F401
        raise SystemExit("casadi is importable in the wheel venv")
    except ImportError:
        pass
    import numpy as np
    import runtime
    from runtime import DirectionalProjectionCbf, FrankaModel, min_scaling
    from runtime.native.library import load_library

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    r = min_scaling(sq, sq + [3.0, 0.4], kappa=20.0)
    rect = np.array([[-1.5, -1.0], [1.5, -1.0], [1.5, 1.0], [-1.5, 1.0]])
    cbf = DirectionalProjectionCbf(rect, rect, tau=0.3, delta=0.05)
    ev = cbf.evaluate(np.zeros(2), 0.0, np.array([1.0, 0.0]),
                      np.array([10.0, 2.5]), 0.0, np.array([-0.5, 0.0]))
    q0 = np.radians([0, -45, 0, -135, 0, 90, 45])
    terms = FrankaModel().evaluate(q0, np.zeros(7))
    print(json.dumps({
        "runtime": runtime.__file__, "library": str(load_library().path),
        "franka_library": str(load_library("franka").path), "casadi_loaded": "casadi" in sys.modules,
        "alpha": r.alpha, "converged": bool(r.converged), "grad_a": r.grad_a.tolist(),
        "h": ev.h, "barrier_alpha": ev.alpha, "mass": terms.mass.tolist(),
    }))
    """
)


def _sh(args: list[str], **kw: object) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, **kw)  # type: ignore[call-overload]
    assert proc.returncode == 0, f"{args}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _can_build_without_isolation() -> bool:
    try:
        major = int(importlib.metadata.version("setuptools").split(".")[0])
        importlib.metadata.version("wheel")
    except importlib.metadata.PackageNotFoundError:
        return False
    return major >= 77


def _build_wheel(tmp: Path) -> Path:
    """The wheel of this tree, built from a copy (no build outputs left in the checkout)."""
    import shutil

    src = tmp / "src"
    for d in ("codegen", "generated", "runtime", "sims", "bench"):
        shutil.copytree(REPO_ROOT / d, src / d, ignore=shutil.ignore_patterns("__pycache__", "_build"))
    for f in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO_ROOT / f, src / f)
    # Offline when this interpreter has the build backend; else an isolated build as `make venv` does.
    isolation = ["--no-build-isolation"] if _can_build_without_isolation() else []
    _sh([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q", "-w", str(tmp / "dist"),
         str(src)])
    (wheel,) = (tmp / "dist").glob("dpcbf-*.whl")
    return wheel


def _fresh_venv(tmp: Path) -> Path:
    """A venv of the base interpreter (no access to the shared venv, so no editable dpcbf), with only the
    runtime's third-party packages linked in through a .pth file."""
    venv = tmp / "venv"
    base = Path(sys.base_prefix) / "bin" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    _sh([str(base), "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    purelib = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site = Path(_sh([str(py), "-c", purelib]).stdout.strip())
    third = tmp / "third_party"
    third.mkdir()
    for name in THIRD_PARTY:
        dist = importlib.metadata.distribution(name)
        tops = {Path(str(f)).parts[0] for f in dist.files or [] if not str(f).startswith("..")}
        for top in tops:
            target = Path(str(dist.locate_file(top)))
            if target.exists() and not (third / top).exists():
                (third / top).symlink_to(target)
    (site / "third_party.pth").write_text(str(third) + "\n")
    return py


def _run(py: Path, cwd: Path) -> tuple[dict[str, object], str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("DPCBF_", "PYTHON"))}
    proc = _sh([str(py), "-I", "-c", SCRIPT], cwd=cwd, env=env)
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def test_wheel_installs_a_working_runtime(tmp_path: Path) -> None:
    t0 = time.perf_counter()
    wheel = _build_wheel(tmp_path)
    py = _fresh_venv(tmp_path)
    _sh([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q",
         str(wheel)])
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    got, err = _run(py, elsewhere)
    venv = py.parent.parent
    assert Path(str(got["runtime"])).is_relative_to(venv), got["runtime"]  # not the checkout
    assert not got["casadi_loaded"]
    for key in ("library", "franka_library"):
        lib = Path(str(got[key]))
        assert lib.is_relative_to(venv) and lib.with_name(lib.name + ".stamp.json").is_file()
    assert "dpcbf: compiling libdpcbf.so" in err and "dpcbf: compiling libdpcbf_franka.so" in err, err
    # the same numbers as the checkout's runtime
    from runtime import DirectionalProjectionCbf, FrankaModel, min_scaling

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    r = min_scaling(sq, sq + [3.0, 0.4], kappa=20.0)
    assert got["converged"] and got["alpha"] == r.alpha and np.array_equal(got["grad_a"], r.grad_a)
    rect = np.array([[-1.5, -1.0], [1.5, -1.0], [1.5, 1.0], [-1.5, 1.0]])
    ev = DirectionalProjectionCbf(rect, rect, tau=0.3, delta=0.05).evaluate(
        np.zeros(2), 0.0, np.array([1.0, 0.0]), np.array([10.0, 2.5]), 0.0, np.array([-0.5, 0.0]))
    assert got["h"] == ev.h and got["barrier_alpha"] == ev.alpha and np.isfinite(ev.h)
    mass = FrankaModel().evaluate(np.radians([0, -45, 0, -135, 0, 90, 45]), np.zeros(7)).mass
    assert np.array_equal(got["mass"], mass)
    # second process: the libraries verify against their stamps, nothing is compiled again
    again, err2 = _run(py, elsewhere)
    assert "compiling" not in err2 and again["alpha"] == got["alpha"]
    print(f"wheel test: {time.perf_counter() - t0:.1f} s")
