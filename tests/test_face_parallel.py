"""Issue 9 evidence: α* of the 3D barrier across face-parallel directions, and its safety certificate.

- With the edge-length-weighted padding α* has no jump where a projected outline changes its vertex set
  (Simulation 2's block and cube, axis-aligned and rotated, ±2e-3 rad, 401 samples); the paper's uniform
  padding jumps there. Step ratio as defined in ``bench/face_parallel.py``.
- The analytic ∂α*/∂v_A equals central differences away from the kink.
- α* > 1 + δ (δ = the padding's containment offset) ⇒ the bodies' silhouettes along v_rel are disjoint, so
  the bodies are, checked by an independent LP on the 3D vertex sets (scipy's HiGHS).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from bench.face_parallel import BLOCK, CUBE, SAMPLES, barrier, cases, state, step_ratio, sweep
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3
from runtime.solver.min_scaling import lse_offset

#: Largest accepted step ratio (issue 9: "no step of α* larger than 50× the local slope step").
MAX_RATIO = 50.0


@pytest.mark.parametrize("hull_tol", [1e-8, 5e-3])
@pytest.mark.parametrize("case", cases(), ids=lambda c: c.name)
def test_weighted_padding_alpha_has_no_jump_across_face_parallel(case, hull_tol) -> None:
    _, weighted, _ = sweep(barrier("weighted", hull_tol=hull_tol), case)
    _, uniform, _ = sweep(barrier("uniform", hull_tol=hull_tol), case)
    r_w, r_u = step_ratio(weighted), step_ratio(uniform)
    print(f"{case.name} hull_tol {hull_tol:g}: step ratio weighted {r_w:.1f}, uniform {r_u:.1f}")
    assert r_w < MAX_RATIO
    assert r_u > MAX_RATIO  # the paper's padding jumps there: the sweep does cross a vertex-set change


@pytest.mark.parametrize("case", cases(), ids=lambda c: c.name)
def test_velocity_gradient_matches_central_differences_away_from_the_kink(case) -> None:
    cbf = barrier("weighted")
    thetas, _, grad = sweep(cbf, case)
    h = 1e-7  # |v_rel| = 1 m/s
    checked = 0
    for k in range(0, SAMPLES, 10):
        if abs(thetas[k]) < 2e-4:  # the kink itself: one-sided gradients
            continue
        s = state(case, float(thetas[k]))
        fd = np.zeros(3)
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            up = cbf.evaluate(**{**s, "vel_a": s["vel_a"] + e}).alpha
            down = cbf.evaluate(**{**s, "vel_a": s["vel_a"] - e}).alpha
            fd[i] = (up - down) / (2 * h)
        np.testing.assert_allclose(grad[k], fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()))
        checked += 1
    assert checked >= 30


def _silhouettes_overlap(va: np.ndarray, vb: np.ndarray, v: np.ndarray) -> bool:
    """Independent LP: the smallest t = ‖Σλ_i a_i − Σμ_j b_j − s v‖_∞ over convex weights λ, μ and s ∈ R
    (HiGHS); the silhouettes along v overlap iff some line along v meets both hulls, i.e. t* = 0."""
    ka, kb = len(va), len(vb)
    n = ka + kb + 2  # λ, μ, s, t
    r = np.zeros((3, n))
    r[:, :ka], r[:, ka:ka + kb], r[:, ka + kb] = va.T, -vb.T, -v
    t = np.zeros((3, n))
    t[:, -1] = 1.0
    a_ub = np.vstack([r - t, -r - t])
    a_eq = np.zeros((2, n))
    a_eq[0, :ka], a_eq[1, ka:ka + kb] = 1.0, 1.0
    cost = np.zeros(n)
    cost[-1] = 1.0
    bounds = [(0, None)] * (ka + kb) + [(None, None), (0, None)]
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(6), A_eq=a_eq, b_eq=np.ones(2), bounds=bounds,
                  method="highs")
    assert res.status == 0, res.message
    return bool(res.fun <= 1e-10)


def _random_shape(rng: np.random.Generator) -> ConvexPolytope:
    if rng.uniform() < 0.5:
        return BLOCK if rng.uniform() < 0.5 else CUBE
    return ConvexPolytope.from_points(rng.normal(size=(8, 3)) * 0.06 * rng.uniform(0.4, 1.0, size=3))


def _containment_run(n_configs: int, seed: int) -> dict[str, int]:
    """α* > 1 + δ ⇒ disjoint silhouettes (LP) for both paddings and hull tolerances; counts per padding."""
    rng = np.random.default_rng(seed)
    stats = {"certified": 0, "lp_checked_overlap": 0}
    shapes = [(_random_shape(rng), _random_shape(rng)) for _ in range(12)]
    barriers = {}
    for i in range(n_configs):
        a, b = shapes[i % len(shapes)]
        padding = ("uniform", "weighted")[i % 2]
        hull_tol = (1e-8, 5e-3)[(i // 2) % 2]
        key = (i % len(shapes), padding, hull_tol)
        if key not in barriers:
            from runtime.barriers.cbf import DirectionalProjectionCbf
            barriers[key] = DirectionalProjectionCbf(a, b, kappa=float(rng.choice([20.0, 100.0, 300.0])),
                                                     tau=10.0, padding=padding, hull_tol=hull_tol)
        cbf = barriers[key]
        rot_a, rot_b = exp_so3(rng.normal(size=3) * 2), exp_so3(rng.normal(size=3) * 2)
        offset = rng.normal(size=3)
        offset *= rng.uniform(0.05, 0.3) / np.linalg.norm(offset)
        v = -offset / np.linalg.norm(offset) + rng.normal(size=3) * rng.uniform(0, 0.6)
        if i % 3 == 0:  # along a face of A, tilted by a tiny angle: the outline is near-degenerate
            n = rot_a @ a.normals[int(rng.integers(len(a.normals)))]
            v = v - (v @ n) * n + n * np.linalg.norm(v) * 10.0 ** rng.uniform(-9, -2)
        ev = cbf.evaluate(np.zeros(3), rot_a, -v, offset, rot_b, np.zeros(3))
        va, vb = a.world_vertices(np.zeros(3), rot_a), b.world_vertices(offset, rot_b)
        delta = cbf.alpha0.delta  # the barrier's default: lse_offset(n_max, κ, padding)
        assert delta == lse_offset(cbf.impl.lib.n_max, cbf.impl.kappa, padding)
        if ev.alpha > 1 + delta + 1e-9:
            stats["certified"] += 1
            assert not _silhouettes_overlap(va, vb, v), f"α* = {ev.alpha} > 1 + {delta} but the bodies' " \
                f"silhouettes overlap ({padding}, hull_tol {hull_tol})"
        elif padding == "uniform" and ev.alpha < 1 - 1e-9 and i % 7 == 0:
            # converse for the uniform padding (LSE ≥ max: α*_u ≥ α*_polygon): α* < 1 ⇒ overlap. Shows
            # that the LP does detect overlaps, so the check above is not vacuous.
            assert _silhouettes_overlap(va, vb, v)
            stats["lp_checked_overlap"] += 1
    return stats


def test_alpha_above_one_plus_offset_certifies_disjoint_bodies() -> None:
    """10⁴ random configurations (both paddings, hull_tol 1e-8 and 5e-3, a third near face-parallel), ~8 s."""
    stats = _containment_run(10_000, seed=2)
    print(stats)
    assert stats["certified"] > 2_000 and stats["lp_checked_overlap"] > 50


def test_default_delta_follows_the_padding() -> None:
    from runtime.barriers.cbf import DirectionalProjectionCbf

    u = DirectionalProjectionCbf(BLOCK, CUBE, kappa=100.0, tau=10.0)
    w = DirectionalProjectionCbf(BLOCK, CUBE, kappa=100.0, tau=10.0, padding="weighted")
    assert u.alpha0.delta == math.log(u.impl.lib.n_max) / 100.0
    assert w.alpha0.delta == 0.0
