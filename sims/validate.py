"""Checks for scenario files shared by the simulations: each raises ValueError naming the field."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray


def positive(name: str, x: Any) -> float:
    """x as a float, which must be positive and finite."""
    x = float(x)
    if not (x > 0 and math.isfinite(x)):
        raise ValueError(f"scenario: {name} must be positive and finite, got {x!r}")
    return x


def nonnegative(name: str, x: Any) -> float:
    """x as a float, which must be non-negative and finite."""
    x = float(x)
    if not (x >= 0 and math.isfinite(x)):
        raise ValueError(f"scenario: {name} must be non-negative and finite, got {x!r}")
    return x


def vector(name: str, x: Any, n: int, positive: bool = False) -> NDArray[np.float64]:
    """x as an (n,) float array of finite (optionally positive) numbers."""
    a = np.array(x, dtype=float)
    if a.shape != (n,) or not np.all(np.isfinite(a)) or (positive and np.any(a <= 0)):
        kind = "finite positive" if positive else "finite"
        raise ValueError(f"scenario: {name} must be {n} {kind} numbers, got {x!r}")
    return a
