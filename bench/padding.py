"""The generated solver's shape preparation, ported to numpy (``prep_polygon``/``shift_poly`` of
``codegen/csrc/min_scaling.c``): CCW order, padding to n_max with the edge mask, centroid, radius, and the
local frame centred between the two centroids. Used by the CasADi-VM port and the C harness's KKT probe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PaddedPolygon:
    """One polygon as the generated functions take it, in the pair's local frame."""

    theta: Array  # (2 n_max,) x0, y0, x1, y1, ... (= the (2, n_max) input in column-major order)
    mask: Array  # (n_max,) 1 for real edges, 0 for padding
    center: Array  # (2,) centroid (eq. 16) [m]
    radius: float  # sqrt(area / π) [m]
    order: NDArray[np.intp]  # order[q]: caller's index of padded CCW vertex q (q < n)
    n: int


@dataclass(frozen=True)
class PreparedPair:
    a: PaddedPolygon
    b: PaddedPolygon
    origin: Array  # local frame origin in the caller's frame [m]
    scale: float  # pair length scale ℓ [m] of the residual test


def _pad(v: Array, n_max: int) -> PaddedPolygon:
    n = v.shape[0]
    x, y = v[:, 0] - v[0, 0], v[:, 1] - v[0, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    order = np.arange(n)[::-1].copy() if area2 < 0 else np.arange(n)
    src = order[np.minimum(np.arange(n_max), n - 1)]
    theta = v[src].ravel().copy()
    mask = np.array([1.0 if (q < n - 1 or q == n_max - 1) else 0.0 for q in range(n_max)])
    xs, ys = x[order], y[order]
    xn, yn = np.roll(xs, -1), np.roll(ys, -1)
    cr = xs * yn - xn * ys
    a2 = float(cr.sum())
    center = np.array([float(((xs + xn) * cr).sum()) / (3 * a2) + v[0, 0],
                       float(((ys + yn) * cr).sum()) / (3 * a2) + v[0, 1]])
    return PaddedPolygon(theta, mask, center, math.sqrt(0.5 * abs(a2) / math.pi), order, n)


def _shift(p: PaddedPolygon, o: Array) -> PaddedPolygon:
    th = p.theta.copy()
    th[0::2] -= o[0]
    th[1::2] -= o[1]
    return PaddedPolygon(th, p.mask, p.center - o, p.radius, p.order, p.n)


def prepare_pair(va: Array, vb: Array, n_max: int) -> PreparedPair:
    """Both polygons padded, CCW and shifted to the frame centred between their centroids."""
    pa, pb = _pad(np.asarray(va, dtype=float), n_max), _pad(np.asarray(vb, dtype=float), n_max)
    o = 0.5 * (pa.center + pb.center)
    pa, pb = _shift(pa, o), _shift(pb, o)
    scale = float(np.hypot(*(pb.center - pa.center))) + pa.radius + pb.radius
    return PreparedPair(pa, pb, o, scale)


def fold_gradient(p: PaddedPolygon, g_pad: Array) -> Array:
    """Padded dα/dθ (2 n_max,) back to the caller's (n, 2) vertex layout (``fold_poly``)."""
    n_max = p.mask.size
    g = np.zeros((p.n, 2))
    gp = np.asarray(g_pad, dtype=float).reshape(n_max, 2)
    for q in range(n_max):
        g[p.order[min(q, p.n - 1)]] += gp[q]
    return g
