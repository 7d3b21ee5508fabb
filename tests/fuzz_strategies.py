"""Hypothesis strategies of random and hostile inputs for tests/test_fuzz_inputs.py: NaN/inf, huge and tiny
magnitudes, wrong shapes and dtypes, strings, empty arrays, clockwise, non-convex and degenerate polygons,
improper rotations, degenerate point clouds."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import strategies as st

# --- strategies ------------------------------------------------------------------------------------------
nasty_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-320, 1e-300, 1e-154, 1.3e154, 1e300, 1.7e308, -1e308, math.nan, math.inf]),
    st.floats(-1e3, 1e3),
)
junk = st.one_of(st.none(), st.text(max_size=3), st.booleans(), st.complex_numbers(max_magnitude=10),
                 st.just([]), st.just([[1.0, 2.0], [3.0]]), st.just({"x": 1}), st.just(np.zeros((2, 2, 2))))
nasty_scalar = st.one_of(nasty_float, st.integers(-2**40, 2**40), junk)
positive = st.floats(1e-3, 1e3)


def vector(n: int, elements: st.SearchStrategy[Any] = nasty_float) -> st.SearchStrategy[Any]:
    """An n-vector of hostile floats, sometimes of the wrong length or not a vector at all."""
    right = st.lists(elements, min_size=n, max_size=n)
    return st.one_of(right, right, right, st.lists(elements, max_size=n + 2), junk)


@st.composite
def convex_polygon(draw: st.DrawFn, n_max: int = 8) -> np.ndarray:
    """A strictly convex polygon of 3 … n_max vertices at a random size and place, in either winding."""
    n = draw(st.integers(3, n_max))
    gaps = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    ang = np.cumsum(gaps / gaps.sum() * 2 * np.pi) + draw(st.floats(0, 2 * np.pi))
    size = 10.0 ** draw(st.floats(-3, 3))
    aspect = draw(st.floats(0.2, 1.0))
    v = np.column_stack([np.cos(ang), aspect * np.sin(ang)]) * size
    v += np.array(draw(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))))
    return v[::-1].copy() if draw(st.booleans()) else v


@st.composite
def hostile_polygon(draw: st.DrawFn) -> Any:
    """Mostly valid polygons; otherwise a non-convex, degenerate, too large, non-finite or ill-typed one."""
    v = draw(convex_polygon())
    kind = draw(st.sampled_from(["ok"] * 6 + ["dent", "collinear", "duplicate", "nan", "many", "tiny", "huge",
                                              "junk", "shape", "empty"]))
    if kind == "dent" and len(v) >= 4:
        v = v.copy()
        v[1] = 0.5 * (v[0] + v[2]) * 0.999 + 0.001 * v.mean(axis=0)  # pushed inwards: reflex or collinear
    elif kind == "collinear":
        v = np.column_stack([np.arange(4.0), np.zeros(4)])
    elif kind == "duplicate":
        v = np.vstack([v[:1], v])
    elif kind == "nan":
        v = v.copy()
        v[0, draw(st.integers(0, 1))] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    elif kind == "many":
        a = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        v = np.column_stack([np.cos(a), np.sin(a)])
    elif kind == "tiny":
        v = (v - v.mean(axis=0)) * 1e-150
    elif kind == "huge":
        v = v * 1e150
    elif kind == "junk":
        return draw(junk)
    elif kind == "shape":
        return np.zeros((draw(st.integers(0, 5)), draw(st.sampled_from([1, 3]))))
    elif kind == "empty":
        return np.zeros((0, 2))
    return v


@st.composite
def rotation(draw: st.DrawFn) -> Any:
    """Mostly proper rotations (random unit quaternion); sometimes scaled, reflected, sheared or junk."""
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    if np.linalg.norm(q) < 1e-3:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    w, x, y, z = q / np.linalg.norm(q)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    kind = draw(st.sampled_from(["ok"] * 6 + ["scaled", "reflected", "sheared", "nan", "junk"]))
    if kind == "scaled":
        return 2.0 * r
    if kind == "reflected":
        return -r
    if kind == "sheared":
        return r + 1e-3 * np.triu(np.ones((3, 3)), 1)
    if kind == "nan":
        r[0, 0] = math.nan
        return r
    if kind == "junk":
        return draw(junk)
    return r


@st.composite
def point_cloud(draw: st.DrawFn) -> Any:
    n = draw(st.integers(0, 16))
    scale = 10.0 ** draw(st.floats(-4, 4))
    coords = draw(st.lists(st.tuples(*[st.floats(-1, 1)] * 3), min_size=n, max_size=n))
    p = np.array(coords, float).reshape(-1, 3)
    kind = draw(st.sampled_from(["ok"] * 4 + ["flat", "dup", "nan", "junk"]))
    if kind == "flat" and n:
        p[:, 2] = 0.0
    elif kind == "dup" and n:
        p = np.vstack([p, p[:1]])
    elif kind == "nan" and n:
        p[0, 0] = math.nan
    elif kind == "junk":
        return draw(junk)
    return p * scale
