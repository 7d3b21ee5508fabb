"""``runtime.DirectionalProjectionCbf`` dispatches on dimension and builds α0 from (τ, δ or a constant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime import DirectionalProjectionCbf
from runtime.errors import GeometryError

RECT = np.array([[-1.5, -1.0], [1.5, -1.0], [1.5, 1.0], [-1.5, 1.0]])


def test_2d_barrier_through_the_facade() -> None:
    cbf = DirectionalProjectionCbf(RECT, RECT, tau=0.5)
    ev = cbf.evaluate(np.zeros(2), 0.0, np.array([1.0, 0.0]), np.array([8.0, 0.5]), 0.0, np.zeros(2))
    assert ev.active and ev.d_min == pytest.approx(5.0)
    assert ev.alpha0 == pytest.approx(math.exp(-0.5 * 5.0))
    assert ev.h == pytest.approx(ev.alpha - ev.alpha0)
    const = DirectionalProjectionCbf(RECT, RECT, alpha0=1.2)
    ev2 = const.evaluate(np.zeros(2), 0.0, np.array([1.0, 0.0]), np.array([8.0, 0.5]), 0.0, np.zeros(2))
    assert ev2.alpha0 == 1.2 and ev2.alpha0_dot == 0.0


def test_3d_barrier_through_the_facade() -> None:
    box = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.05, 0.05) for z in (-0.03, 0.03)])
    cbf = DirectionalProjectionCbf(box, box * 1.5, kappa=20.0, tau=2.0)
    assert cbf.dim == 3
    assert cbf.alpha0.delta == pytest.approx(math.log(8) / 20.0)
    eye = np.eye(3)
    ev = cbf.evaluate(np.zeros(3), eye, np.array([0.3, 0.0, 0.0]),
                      np.array([1.0, 0.05, 0.0]), eye, np.zeros(3))
    assert ev.active and np.isfinite(ev.h) and ev.grad_a.position.shape == (3,)


def test_mixed_dimensions_rejected() -> None:
    with pytest.raises(GeometryError, match="both be 2D or both 3D"):
        DirectionalProjectionCbf(RECT, np.zeros((8, 3)) + np.eye(8, 3))
