"""Bad-input cases of the α* solver, the polytopes and the library loader (see tests/bad_inputs.py)."""

from __future__ import annotations

import math

import numpy as np
from bad_input_kit import (
    COLLINEAR,
    COMPLEX,
    CUBE,
    DART,
    DUPLICATE,
    NAN_TRI,
    NONAGON,
    RAGGED,
    SQ,
    SQUARE_3D,
    STRINGS,
    TRI,
    Cases,
)

import runtime as rt
from runtime import errors as E

GE, IP, NF = E.GeometryError, E.InvalidParameterError, E.NonFiniteInputError
DG, NC, TM = E.DegeneratePolygonError, E.NonConvexPolygonError, E.TooManyVerticesError
ELL = [5.0, 5.0, 1.0, 0.0, 1.0]  # a unit disc at (5, 5): (c_x, c_y, P11, P12, P22)
ZL = [2.0, 0.5]  # a KKT point z [m]


def solver_cases() -> Cases:
    c = Cases()
    ms, msv = "min_scaling", rt.min_scaling
    c.add(ms, "verts_a ragged", GE, "verts_a", lambda f: msv(RAGGED, TRI))
    c.add(ms, "verts_a strings", GE, "verts_a", lambda f: msv(STRINGS, TRI))
    c.add(ms, "verts_a complex", GE, "verts_a", lambda f: msv(COMPLEX, TRI))
    c.add(ms, "verts_a None", GE, "verts_a", lambda f: msv(None, TRI))
    c.add(ms, "verts_a shape (4, 3)", GE, "verts_a", lambda f: msv(np.zeros((4, 3)), TRI))
    c.add(ms, "verts_a empty (0, 2)", DG, "verts_a", lambda f: msv(np.zeros((0, 2)), TRI))
    c.add(ms, "verts_a 2 vertices", DG, "verts_a", lambda f: msv(SQ[:2], TRI))
    c.add(ms, "verts_a collinear", DG, "verts_a", lambda f: msv(COLLINEAR, TRI))
    c.add(ms, "verts_a duplicate vertex", DG, "verts_a", lambda f: msv(DUPLICATE, TRI))
    c.add(ms, "verts_b non-convex", NC, "verts_b", lambda f: msv(SQ, DART))
    c.add(ms, "verts_b NaN", NF, "verts_b", lambda f: msv(SQ, NAN_TRI))
    c.add(ms, "verts_b of size 1e150 m", E.NotConvergedError, "non-finite", lambda f: msv(SQ, TRI * 1e150))
    c.add(ms, "verts_b 9 vertices (n_max 8)", TM, "verts_b", lambda f: msv(SQ, NONAGON + 5.0))
    for k in (0.0, -1.0, 1e-320, math.nan, math.inf, "20", True, 1j):
        c.add(ms, f"kappa = {k!r}", IP, "kappa", lambda f, k=k: msv(SQ, TRI, k))
    for w, what in ((0.5, "a scalar"), ([1, 2, 0.5, 4], "4 values"), (np.eye(2), "a 2 x 2 matrix"),
                    ([2, 0.5, 1.5], "lambda 1.5"), ([math.nan, 0, 0.5], "NaN"), ("abc", "a string")):
        c.add(ms, f"warm_start {what}", IP, "warm_start", lambda f, w=w: msv(SQ, TRI, warm_start=w))

    new = "MinScalingSolver()"
    for v in (0, -5, 2**32 + 3, 2.5, True, "50"):
        c.add(new, f"max_iter = {v!r}", IP, "max_iter", lambda f, v=v: rt.MinScalingSolver(v))
    for v in (math.nan, 0.0, 1.0, -1e-9, "1e-9"):
        c.add(new, f"tol = {v!r}", IP, "tol", lambda f, v=v: rt.MinScalingSolver(tol=v))
    c.add(new, "library a path string", IP, "library", lambda f: rt.MinScalingSolver(library="libdpcbf.so"))
    c.add("MinScalingSolver.max_iter", "assigned 0", IP, "max_iter",
          lambda f: setattr(rt.MinScalingSolver(), "max_iter", 0))
    c.add("MinScalingSolver.tol", "assigned NaN", IP, "tol",
          lambda f: setattr(rt.MinScalingSolver(), "tol", math.nan))
    pg = "MinScalingSolver.polygons"
    c.add(pg, "verts_b non-convex", NC, "verts_b", lambda f: f.solver.polygons(SQ, DART))
    c.add(pg, "kappa = -1", IP, "kappa", lambda f: f.solver.polygons(SQ, TRI, -1.0))

    b = "MinScalingSolver.batch"
    c.add(b, "verts_a not a sequence (5)", GE, "verts_a", lambda f: f.solver.batch(5, [TRI]))
    c.add(b, "verts_a a dict", GE, "verts_a", lambda f: f.solver.batch({"a": SQ}, [TRI]))
    c.add(b, "2 polygons A, 1 polygon B", GE, "same number", lambda f: f.solver.batch([SQ, SQ], [TRI]))
    c.add(b, "verts_b[1] non-convex", NC, "verts_b[1]", lambda f: f.solver.batch([SQ, SQ], [TRI, DART]))
    c.add(b, "verts_a[0] strings", GE, "verts_a[0]", lambda f: f.solver.batch([STRINGS], [TRI]))
    c.add(b, "verts_b[0] of size 1e150 m", E.NotConvergedError, "pair",
          lambda f: f.solver.batch([SQ], [TRI * 1e150]))
    c.add(b, "kappa = NaN", IP, "kappa", lambda f: f.solver.batch([SQ], [TRI], math.nan))

    pe = "MinScalingSolver.polygon_ellipse"
    c.add(pe, "ellipse_b 4 values", GE, "ellipse_b", lambda f: f.solver.polygon_ellipse(SQ, ELL[:4]))
    c.add(pe, "ellipse_b P not positive definite", GE, "ellipse_b",
          lambda f: f.solver.polygon_ellipse(SQ, [3, 3, 1, 2, 1]))
    c.add(pe, "ellipse_b NaN", NF, "ellipse_b", lambda f: f.solver.polygon_ellipse(SQ, [math.nan, *ELL[1:]]))
    c.add(pe, "ellipse_b strings", GE, "ellipse_b", lambda f: f.solver.polygon_ellipse(SQ, ["5"] * 5))
    c.add(pe, "verts_a non-convex", NC, "verts_a", lambda f: f.solver.polygon_ellipse(DART, ELL))
    c.add(pe, "kappa = 0", IP, "kappa", lambda f: f.solver.polygon_ellipse(SQ, ELL, 0.0))
    c.add("MinScalingSolver.ellipses", "ellipse_a complex", GE, "ellipse_a",
          lambda f: f.solver.ellipses([1j, 0, 1, 0, 1], ELL))

    kk = "MinScalingSolver.kkt_sensitivity"
    c.add(kk, "kappa = -1", IP, "kappa", lambda f: f.solver.kkt_sensitivity(SQ, TRI, -1.0, ZL, 0.5))
    c.add(kk, "z NaN", IP, "z", lambda f: f.solver.kkt_sensitivity(SQ, TRI, 20.0, [math.nan, 0.5], 0.5))
    c.add(kk, "z 3 values", IP, "z", lambda f: f.solver.kkt_sensitivity(SQ, TRI, 20.0, [2.0, 0.5, 1.0], 0.5))
    c.add(kk, "z a string", IP, "z", lambda f: f.solver.kkt_sensitivity(SQ, TRI, 20.0, "z", 0.5))
    for lam in (1.0, 0.0, math.nan, "0.5"):
        c.add(kk, f"lam = {lam!r}", IP, "lam",
              lambda f, lam=lam: f.solver.kkt_sensitivity(SQ, TRI, 20.0, ZL, lam))
    c.add(kk, "verts_b non-convex", NC, "verts_b",
          lambda f: f.solver.kkt_sensitivity(SQ, DART, 20.0, ZL, 0.5))
    c.add(kk, "A = B, z at their centroid (singular KKT)", E.SolverError, "singular",
          lambda f: f.solver.kkt_sensitivity(SQ, SQ, 20.0, [0.5, 0.5], 0.5))
    c.add("lse_offset", "n_edges = 2", IP, "n_edges", lambda f: rt.lse_offset(2, 20.0))
    c.add("lse_offset", "kappa a string", IP, "kappa", lambda f: rt.lse_offset(4, "20"))
    c.add("lse_offset", "n_edges a string", IP, "n_edges", lambda f: rt.lse_offset("4", 20))
    c.add("lse_offset", "padding unknown", IP, "padding", lambda f: rt.lse_offset(4, 20.0, "exact"))
    return c


def geometry_cases() -> Cases:
    c = Cases()
    fp, pts = "ConvexPolytope.from_points", rt.ConvexPolytope.from_points
    c.add(fp, "points (4, 2)", GE, "points", lambda f: pts(np.zeros((4, 2))))
    c.add(fp, "points NaN", NF, "NaN", lambda f: pts([*CUBE[:7], [math.nan, 0, 0]]))
    c.add(fp, "65 points", TM, "too many points", lambda f: pts(np.arange(195.0).reshape(65, 3) ** 2))
    c.add(fp, "coordinates of 1e200 m", GE, "within", lambda f: pts(np.array(CUBE) * 1e200))
    c.add(fp, "coplanar points", DG, "volume", lambda f: pts(SQUARE_3D))
    c.add(fp, "3 points", DG, "4 points", lambda f: pts(CUBE[:3]))
    c.add(fp, "strings", GE, "points", lambda f: pts([["0", "0", "0"]] * 4))
    c.add(fp, "ragged", GE, "points", lambda f: pts([[0, 0, 0], [1, 0]]))
    c.add(fp, "complex", GE, "points", lambda f: pts(np.array(CUBE) * 1j))
    for v in (0.0, -1.0, math.inf, math.nan, "1", [1.0, 2.0], None, True):
        c.add("ConvexPolytope.box", f"lx = {v!r}", GE, "side lengths",
              lambda f, v=v: rt.ConvexPolytope.box(v, 1.0, 1.0))
    c.add("ConvexPolytope.box", "lx = 1e300", GE, "within", lambda f: rt.ConvexPolytope.box(1e300, 1.0, 1.0))
    for v in ("nope", ["core"], None, 0):
        c.add("load_library", f"artifact = {v!r}", IP, "artifact", lambda f, v=v: rt.load_library(v))
    return c
