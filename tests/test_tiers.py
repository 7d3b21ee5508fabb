"""The slow tier's list (tests/tiers.py) names only tests that exist, so it cannot rot silently."""

from __future__ import annotations

import importlib
from pathlib import Path

from tiers import SLOW_FUNCTIONS, SLOW_MODULES

HERE = Path(__file__).parent


def test_every_slow_module_exists() -> None:
    missing = sorted(m for m in SLOW_MODULES if not (HERE / f"{m}.py").is_file())
    assert not missing, f"tests/tiers.py lists modules that do not exist: {missing}"


def test_every_slow_function_exists() -> None:
    missing = []
    for mod, fn in sorted(SLOW_FUNCTIONS):
        m = importlib.import_module(mod)
        found = hasattr(m, fn) or any(hasattr(v, fn) for v in vars(m).values() if isinstance(v, type))
        if not found:
            missing.append((mod, fn))
    assert not missing, f"tests/tiers.py lists tests that do not exist: {missing}"
