"""Machine-independent products of constant arrays for the generators.

NumPy's ``@`` and ``linalg.norm`` go through BLAS, whose kernels are chosen per CPU (FMA or not, another
summation order), so a constant computed at generation time can differ in its last bit between machines,
and so can the emitted C: ``make check-generated`` then fails on a machine that did nothing wrong (seen:
one URDF inertia constant, 5.2878381999606115e-02 vs …108e-02). Every entry here is one correctly
rounded sum (:func:`math.fsum`) of exact IEEE products, the same on every machine.
"""

from __future__ import annotations

import math

import numpy as np


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for 1-D or 2-D float arrays, each entry a correctly rounded sum of products."""
    a2 = np.atleast_2d(np.asarray(a, dtype=float))
    b_in = np.asarray(b, dtype=float)
    b2 = b_in.reshape(-1, 1) if b_in.ndim == 1 else b_in
    if a2.shape[1] != b2.shape[0]:
        raise ValueError(f"shapes {np.shape(a)} and {np.shape(b)} do not multiply")
    out = np.array([[math.fsum(float(x) * float(y) for x, y in zip(row, col, strict=True)) for col in b2.T]
                    for row in a2])
    if b_in.ndim == 1:
        out = out[:, 0]
    return out[0] if np.asarray(a).ndim == 1 else out


def norm(v: np.ndarray) -> float:
    """Euclidean norm, from a correctly rounded sum of squares."""
    return math.sqrt(math.fsum(float(x) * float(x) for x in np.ravel(v)))
