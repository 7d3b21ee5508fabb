"""Shared fixtures. Tests need the compiled library: `make test` builds it first, and a missing or stale
library fails the tests (it is never skipped)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))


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
