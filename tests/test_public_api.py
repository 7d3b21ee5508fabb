"""The public API: every name ``runtime`` exports resolves, from the layer that defines it."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import runtime


def test_every_exported_name_resolves() -> None:
    for name in runtime.__all__:
        value = getattr(runtime, name)
        assert value is not None, name
        if hasattr(value, "__module__") and callable(value):
            # defined in a layer subpackage (or errors), never re-defined at the top level
            assert value.__module__.startswith("runtime."), (name, value.__module__)


def test_unknown_name_raises_attribute_error() -> None:
    try:
        runtime.NoSuchThing  # noqa: B018
    except AttributeError as e:
        assert "NoSuchThing" in str(e)
    else:
        raise AssertionError("runtime.NoSuchThing did not raise")


def test_version_is_the_package_version() -> None:
    from importlib.metadata import version

    assert runtime.__version__ == version("dpcbf")


def test_import_runtime_is_cheap() -> None:
    """``import runtime`` loads neither OSQP nor the barriers (they are imported on first use)."""
    code = "import sys, runtime; sys.exit(any(m in sys.modules for m in ('osqp', 'runtime.barriers.cbf3d')))"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_layers_import_only_layers_above() -> None:
    """native ← geometry ← solver ← barriers ← control: no module imports a layer below its own."""
    order = ["native", "geometry", "solver", "barriers", "control"]
    for i, layer in enumerate(order):
        pkg = importlib.import_module(f"runtime.{layer}")
        for path in pkg.__path__:
            for f in Path(path).glob("*.py"):
                text = f.read_text()
                for below in order[i + 1:]:
                    assert f"from runtime.{below}" not in text and f"import runtime.{below}" not in text, (
                        f"{f} (layer {layer}) imports runtime.{below}"
                    )
