"""The fixed set of random polygon pairs the α* benchmarks solve.

Shapes follow ``tests/shapes.py`` (vertices on an ellipse at sorted random angles with a minimum gap, sizes
over two decades, random poses up to 100 m from the origin), but with the same vertex count N for both
shapes. Every pair comes with a slightly moved copy for warm-start solves: each shape translated by 1 % of
its size and rotated by 0.01 rad about its centroid (about one 10 ms control step at ~1 m/s for 1 m shapes).
A pair's kind (``separated`` / ``overlapping``) is the truth of the polygons themselves (separating-axis
test), not of the sampling intent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
KINDS = ("separated", "overlapping")
MOVE_FRACTION = 0.01  # translation of each shape per perturbation, in units of its size
MOVE_ANGLE = 0.01  # rotation of each shape per perturbation [rad]


@dataclass(frozen=True)
class PairCase:
    """One benchmark pair: base polygons (CCW, (N, 2)) and their perturbed copies for the warm solve."""

    index: int
    n: int
    kind: str
    va: Array
    vb: Array
    va2: Array
    vb2: Array
    kappa: float | None = None  # the case's own κ (None: the benchmark's)


def random_convex_polygon(rng: np.random.Generator, n: int, size: float = 1.0) -> Array:
    """A random strictly convex CCW polygon with exactly n vertices centred near the origin."""
    while True:
        gaps = rng.uniform(0.3, 1.0, n)
        ang = np.cumsum(gaps / gaps.sum() * 2 * np.pi) + rng.uniform(0, 2 * np.pi)
        v = np.column_stack([size * np.cos(ang), size * rng.uniform(0.3, 1.0) * np.sin(ang)])
        rot = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(rot), np.sin(rot)
        v = v @ np.array([[c, s], [-s, c]])
        e0 = v - np.roll(v, 1, axis=0)
        e1 = np.roll(v, -1, axis=0) - v
        if np.all(e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0] > 1e-6 * size * size):
            return v


def polygons_overlap(a: Array, b: Array) -> bool:
    """Separating-axis test for two convex polygons (touching counts as overlapping)."""
    for p in (a, b):
        edges = np.roll(p, -1, axis=0) - p
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])
        pa, pb = a @ normals.T, b @ normals.T
        if np.any((pa.max(axis=0) < pb.min(axis=0)) | (pb.max(axis=0) < pa.min(axis=0))):
            return False
    return True


def _move(rng: np.random.Generator, v: Array, size: float) -> Array:
    th = rng.uniform(0, 2 * np.pi)
    phi = MOVE_ANGLE * rng.choice((-1.0, 1.0))
    c, s = np.cos(phi), np.sin(phi)
    centre = v.mean(axis=0)
    rotated = (v - centre) @ np.array([[c, s], [-s, c]]) + centre
    return rotated + MOVE_FRACTION * size * np.array([np.cos(th), np.sin(th)])


def _pair(rng: np.random.Generator, n: int, kind: str) -> tuple[Array, Array, float, float]:
    while True:
        sa, sb = 10 ** rng.uniform(-1, 1, size=2)
        a = random_convex_polygon(rng, n, sa)
        b = random_convex_polygon(rng, n, sb)
        factor = rng.uniform(1.0, 6.0) if kind == "separated" else rng.uniform(0.05, 0.8)
        th = rng.uniform(0, 2 * np.pi)
        shift = rng.uniform(-100, 100, size=2)
        a, b = a + shift, b + shift + (sa + sb) * factor * np.array([np.cos(th), np.sin(th)])
        if polygons_overlap(a, b) == (kind == "overlapping"):
            return a, b, sa, sb


def make_cases(sizes: tuple[int, ...], per_kind: int, seed: int = 20240601) -> list[PairCase]:
    """``per_kind`` separated and ``per_kind`` overlapping pairs for every N in ``sizes`` (deterministic)."""
    rng = np.random.default_rng(seed)
    cases: list[PairCase] = []
    for n in sizes:
        for kind in KINDS:
            for _ in range(per_kind):
                a, b, sa, sb = _pair(rng, n, kind)
                cases.append(PairCase(len(cases), n, kind, a, b, _move(rng, a, sa), _move(rng, b, sb)))
    return cases
