"""The predicted warm start (issue 12 item 2): dλ*/dθ from the KKT system (eq. 12) and the first-order
prediction (z + dz/dθ·Δθ, λ + dλ/dθ·Δθ) of :meth:`MinScaling.predicted_warm_start`.

Its error is second order in the move, where the plain warm start's is first order, so Newton needs one step
fewer from it. Counts, not times (the times are the benchmark's, ``bench.ms_worst``).
"""

from __future__ import annotations

import numpy as np
import pytest
from shapes import random_pair

from runtime.errors import InvalidParameterError
from runtime.solver.min_scaling import FLAG_WARM, MinScalingSolver

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _move(rng: np.random.Generator, v: np.ndarray, frac: float, angle: float) -> np.ndarray:
    """Rotate by ±angle about the vertex mean and translate by frac × the shape's size."""
    c, size = v.mean(0), np.ptp(v, axis=0).max()
    th, phi = rng.uniform(0, 2 * np.pi), angle * rng.choice((-1.0, 1.0))
    rot = np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]])
    return (v - c) @ rot + c + frac * size * np.array([np.cos(th), np.sin(th)])


def test_dlam_matches_finite_differences(solver: MinScalingSolver) -> None:
    rng = np.random.default_rng(3)
    for _ in range(3):
        a, b = random_pair(rng)
        r = solver.polygons(a, b, 20.0, dz=True)
        assert r.dlam_a is not None and r.dlam_b is not None
        for v, other, dl, first in ((a, b, r.dlam_a, True), (b, a, r.dlam_b, False)):
            h = 1e-6 * np.ptp(v, axis=0).max()
            fd = np.zeros_like(v)
            for idx in np.ndindex(v.shape):
                vp, vm = v.copy(), v.copy()
                vp[idx] += h
                vm[idx] -= h
                lp = solver.polygons(vp, other, 20.0) if first else solver.polygons(other, vp, 20.0)
                lm = solver.polygons(vm, other, 20.0) if first else solver.polygons(other, vm, 20.0)
                fd[idx] = (lp.lam - lm.lam) / (2 * h)
            np.testing.assert_allclose(dl, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_no_dlam_without_dz(solver: MinScalingSolver) -> None:
    r = solver.polygons(SQUARE, SQUARE + [3.0, 0.5], 20.0)
    assert r.dlam_a is None and r.dlam_b is None
    with pytest.raises(InvalidParameterError, match="dz=True"):
        r.predicted_warm_start(np.zeros((4, 2)), np.zeros((4, 2)))


@pytest.mark.parametrize("move", [np.zeros((3, 2)), np.full((4, 2), np.nan), "x"])
def test_bad_move_is_named(solver: MinScalingSolver, move: object) -> None:
    r = solver.polygons(SQUARE, SQUARE + [3.0, 0.5], 20.0, dz=True)
    with pytest.raises(InvalidParameterError, match="d_verts_a"):
        r.predicted_warm_start(move, np.zeros((4, 2)))


def test_prediction_is_second_order(solver: MinScalingSolver) -> None:
    """Halving the move quarters the prediction's error (and only halves the plain warm start's)."""
    rng = np.random.default_rng(8)
    a, b = random_pair(rng)
    da, db = _move(rng, a, 0.01, 0.01) - a, _move(rng, b, 0.01, 0.01) - b
    r0 = solver.polygons(a, b, 20.0, dz=True)
    err = []
    for s in (1.0, 0.5, 0.25):
        r = solver.polygons(a + s * da, b + s * db, 20.0)
        w = r0.predicted_warm_start(s * da, s * db)
        err.append(np.abs(w[:2] - r.z).max())
    assert err[1] < 0.3 * err[0] and err[2] < 0.3 * err[1], err


def test_predicted_warm_start_needs_at_most_two_newton_steps_on_small_moves(solver: MinScalingSolver) -> None:
    """300 random pairs, κ 5–100, each shape moved by 0.1 % of its size and 0.001 rad: ≥ 90 % of the predicted
    warm solves take ≤ 2 Newton steps, none more than 3 (the 3s: far pairs, where a rotation moves the contact
    by α* times the move), and one step fewer than the plain warm start on average."""
    rng = np.random.default_rng(4)
    pred, plain = [], []
    for _ in range(300):
        a, b = random_pair(rng)
        kappa = float(10 ** rng.uniform(np.log10(5.0), 2.0))
        a2, b2 = _move(rng, a, 1e-3, 1e-3), _move(rng, b, 1e-3, 1e-3)
        r0 = solver.polygons(a, b, kappa, dz=True)
        rp = solver.polygons(a2, b2, kappa, warm_start=r0.predicted_warm_start(a2 - a, b2 - b))
        rw = solver.polygons(a2, b2, kappa, warm_start=r0)
        assert rp.converged and rp.flags == FLAG_WARM, (rp.status, rp.flags)  # no cold restart
        assert rw.converged and rw.flags & FLAG_WARM, (rw.status, rw.flags)
        assert abs(rp.alpha - rw.alpha) <= 1e-10 * max(1.0, rw.alpha)
        pred.append(rp.iterations)
        plain.append(rw.iterations)
    pred_a, plain_a = np.array(pred), np.array(plain)
    assert pred_a.max() <= 3, np.bincount(pred_a)
    assert np.mean(pred_a <= 2) >= 0.9, np.bincount(pred_a)
    assert pred_a.mean() <= plain_a.mean() - 1.0, (pred_a.mean(), plain_a.mean())
