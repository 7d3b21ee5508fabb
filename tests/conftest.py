"""Shared fixtures. Tests need the compiled library: `make test` builds it first, and a missing or stale
library fails the tests (it is never skipped)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from tiers import SLOW_FUNCTIONS, SLOW_MODULES  # noqa: E402  (needs the path above)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the slow tier listed in tests/tiers.py (a test may also carry ``@pytest.mark.slow`` itself)."""
    for item in items:
        mod = item.path.stem
        fn = getattr(item, "originalname", item.name)
        if mod in SLOW_MODULES or (mod, fn) in SLOW_FUNCTIONS:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def lib():
    from runtime.native.library import load_library

    return load_library()


@pytest.fixture(scope="session")
def solver(lib):
    from runtime.solver.min_scaling import MinScalingSolver

    return MinScalingSolver(library=lib)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
