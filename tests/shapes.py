"""Random convex shapes for tests and benchmarks (numpy only)."""

from __future__ import annotations

import numpy as np


def random_convex_polygon(rng: np.random.Generator, n: int, size: float = 1.0, aspect: float | None = None,
                          ) -> np.ndarray:
    """A random strictly convex CCW polygon with exactly n vertices, centred near the origin.

    Vertices on an ellipse at sorted random angles with a minimum angular gap, so no three are collinear.
    """
    while True:
        gaps = rng.uniform(0.3, 1.0, n)
        ang = np.cumsum(gaps / gaps.sum() * 2 * np.pi) + rng.uniform(0, 2 * np.pi)
        ax = size
        ay = size * (aspect if aspect is not None else rng.uniform(0.3, 1.0))
        v = np.column_stack([ax * np.cos(ang), ay * np.sin(ang)])
        rot = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(rot), np.sin(rot)
        v = v @ np.array([[c, s], [-s, c]])
        e0 = v - np.roll(v, 1, axis=0)
        e1 = np.roll(v, -1, axis=0) - v
        cross = e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0]
        if np.all(cross > 1e-6 * size * size):
            return v


def random_pair(rng: np.random.Generator, overlap: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Two random polygons (3–8 vertices, sizes over two decades, random poses)."""
    na, nb = rng.integers(3, 9, size=2)
    sa, sb = 10 ** rng.uniform(-1, 1, size=2)
    a = random_convex_polygon(rng, int(na), sa)
    b = random_convex_polygon(rng, int(nb), sb)
    if overlap is None:
        overlap = rng.random() < 0.3
    dist = (sa + sb) * (rng.uniform(0.05, 0.8) if overlap else rng.uniform(1.0, 6.0))
    th = rng.uniform(0, 2 * np.pi)
    shift = rng.uniform(-100, 100, size=2)
    return a + shift, b + shift + dist * np.array([np.cos(th), np.sin(th)])
