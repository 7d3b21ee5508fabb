"""Validation of convex polygon input, shared by every runtime entry point.

The checks are the C solver's own (``dpcbf_check_polygon`` in ``codegen/csrc/min_scaling.c``), so a shape
accepted here is accepted by the α* solver: 3 ≤ N ≤ n_max vertices, finite, no duplicate or collinear
vertices, non-zero area, convex and winding once. Clockwise input is valid (it is reordered, not rejected).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import GeometryError


def shape_error(code: int, which: str, **context: object) -> GeometryError:
    """The typed error for a C shape code (``DPCBF_SHAPE_*`` of codegen/contract.py, via the manifest)."""
    from runtime.native.contract import current

    c = current()
    err = c.error(c.status["SHAPE_A"] - code, which, **context)
    return err if isinstance(err, GeometryError) else GeometryError(f"{which}: invalid shape (code {code})",
                                                                    **context)


def check_polygon(vertices: ArrayLike, name: str = "polygon") -> NDArray[np.float64]:
    """Validate a convex polygon and return it as a CCW (N, 2) float array (a copy).

    Raises
    ------
    GeometryError subclasses
        With ``name`` in the message: too few/many vertices, NaN/inf, duplicate or collinear vertices,
        non-convex.
    """
    from runtime.native.library import load_library

    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise GeometryError(f"{name} must be an (N, 2) array", shape=v.shape)
    code = load_library().driver("check_polygon")(v.ctypes.data, v.shape[0])
    if code:
        raise shape_error(code, name, n_vertices=v.shape[0])
    x, y = v[:, 0], v[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return v.copy() if area2 > 0 else v[::-1].copy()
