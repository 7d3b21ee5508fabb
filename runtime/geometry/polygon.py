"""Validation of convex polygon input, shared by every runtime entry point.

The checks are the C solver's own (``dpcbf_check_polygon`` in ``codegen/csrc/min_scaling.c``), so a shape
accepted here is accepted by the α* solver: 3 ≤ N ≤ n_max vertices, finite, no duplicate or collinear
vertices, non-zero area, convex and winding once. Clockwise input is valid (it is reordered, not rejected).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import (
    DegeneratePolygonError,
    GeometryError,
    NonConvexPolygonError,
    NonFiniteInputError,
    TooManyVerticesError,
)

SHAPE_ERRORS: dict[int, tuple[type[GeometryError], str]] = {
    1: (DegeneratePolygonError, "fewer than 3 vertices"),
    2: (TooManyVerticesError, "more vertices than the generated code supports (n_max)"),
    3: (NonFiniteInputError, "NaN or inf in the shape"),
    4: (DegeneratePolygonError, "duplicate or collinear vertices, or zero area"),
    5: (NonConvexPolygonError, "vertices do not form a convex polygon (in either orientation)"),
    6: (GeometryError, "ellipse matrix P is not symmetric positive definite"),
}


def shape_error(code: int, which: str, **context: object) -> GeometryError:
    """The typed error for a C shape code (see ``min_scaling.h``)."""
    cls, what = SHAPE_ERRORS.get(code, (GeometryError, f"invalid shape (code {code})"))
    return cls(f"{which}: {what}", **context)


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
