"""Bad arguments to the α* solver raise typed errors that name the argument (issue 10, "MinScalingSolver:"
typed-errors line): never a bare ValueError/TypeError, a silent truncation or wrap, or a NaN result."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from runtime.errors import DpcbfError, GeometryError, InvalidParameterError, NonConvexPolygonError
from runtime.solver.min_scaling import MinScalingSolver

SQ = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
FAR = SQ + [3.0, 0.5]


@pytest.mark.parametrize("max_iter", [0, -5, 2**32, 2**32 + 3, 2.5, "50", True, None])
def test_bad_max_iter(solver: MinScalingSolver, max_iter: object) -> None:
    with pytest.raises(InvalidParameterError, match="max_iter"):
        MinScalingSolver(max_iter=max_iter, library=solver.lib)  # type: ignore[arg-type]


def test_max_iter_is_checked_on_assignment_too(solver: MinScalingSolver) -> None:
    s = MinScalingSolver(library=solver.lib)
    with pytest.raises(InvalidParameterError, match="max_iter"):
        s.max_iter = 2**32 + 3
    assert s.max_iter == 50
    s.max_iter = np.int64(7)  # numpy integers are integers
    assert s.max_iter == 7 and s.polygons(SQ, FAR).converged


@pytest.mark.parametrize("tol", [float("nan"), 0.0, -1e-9, 1.0, float("inf"), "1e-9", None])
def test_bad_tol(solver: MinScalingSolver, tol: object) -> None:
    with pytest.raises(InvalidParameterError, match="tol"):
        MinScalingSolver(tol=tol, library=solver.lib)  # type: ignore[arg-type]
    s = MinScalingSolver(library=solver.lib)
    with pytest.raises(InvalidParameterError, match="tol"):
        s.tol = tol  # type: ignore[assignment]


@pytest.mark.parametrize("verts, what", [
    ([[0, 0], [1, 0], [1]], "rectangular"),  # ragged
    ([["a", "b"], ["c", "d"], ["e", "f"]], "real numbers"),  # strings
    (np.array([["0", "0"], ["1", "0"], ["0", "1"]]), "real numbers"),  # a string ndarray
    ([[0, 0], [1, 0], [0, None]], "real numbers"),  # None → object dtype
    (np.array([[0, 0], [1, 0], [0, 1]]) + 1j, "real numbers"),  # complex: never drop the imaginary part
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], r"\(N, 2\)"),  # 3D points
    ("square", "real numbers"),
])
@pytest.mark.parametrize("which", ["verts_a", "verts_b"])
def test_bad_vertices(solver: MinScalingSolver, verts: object, what: str, which: str) -> None:
    args = (verts, FAR) if which == "verts_a" else (SQ, verts)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would mean the value was coerced
        with pytest.raises(GeometryError, match=which) as err:
            solver.polygons(*args)  # type: ignore[arg-type]
        assert what in str(err.value) or err.match(what)
        with pytest.raises(GeometryError, match=which):
            solver.kkt_sensitivity(*args, 20.0, [1.5, 0.5], 0.5)  # type: ignore[arg-type]


def test_bad_vertices_in_a_batch_name_the_pair(solver: MinScalingSolver) -> None:
    with pytest.raises(GeometryError, match=r"verts_b\[1\]"):
        solver.batch([SQ, SQ], [FAR, [[0, 0], [1, 0], [1]]])


@pytest.mark.parametrize("ellipse, name", [([1.0, 2.0, 3.0], "ellipse_b"), ([0, 0, 1, 0, 1j], "ellipse_b"),
                                           (np.eye(5)[:, :1], "ellipse_b")])
def test_bad_ellipse(solver: MinScalingSolver, ellipse: object, name: str) -> None:
    with pytest.raises(GeometryError, match=name):
        solver.polygon_ellipse(SQ, ellipse)  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match="ellipse_a"):
        solver.ellipses(ellipse, [3.0, 0.0, 1.0, 0.0, 1.0])  # type: ignore[arg-type]


@pytest.mark.parametrize("warm", [0.5, [1.0, 2.0], [1.0, 2.0, 0.5, 0.1], [[1.0, 2.0], [0.5, 0.1]],
                                  [1.0, 2.0, float("nan")], [1.0, float("inf"), 0.5], [1.0, 2.0, 1.5],
                                  [1.0, 2.0, 0.0], ["a", "b", "c"], [1.0, 2.0, 0.5j]])
def test_bad_warm_start(solver: MinScalingSolver, warm: object) -> None:
    with pytest.raises(InvalidParameterError, match="warm_start"):
        solver.polygons(SQ, FAR, warm_start=warm)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="warm_start"):
        solver.polygon_ellipse(SQ, [3.5, 0.5, 1.0, 0.0, 1.0], warm_start=warm)  # type: ignore[arg-type]


def test_good_warm_start_forms_are_accepted(solver: MinScalingSolver) -> None:
    ref = solver.polygons(SQ, FAR)
    for warm in (ref, ref.warm_start, list(ref.warm_start), tuple(ref.warm_start)):
        r = solver.polygons(SQ, FAR, warm_start=warm)
        assert r.converged and r.alpha == pytest.approx(ref.alpha, rel=1e-12) and r.flags & 1


@pytest.mark.parametrize("kappa", [-1.0, 0.0, float("nan"), float("inf"), "20"])
def test_kkt_sensitivity_bad_kappa(solver: MinScalingSolver, kappa: object) -> None:
    with pytest.raises(InvalidParameterError, match="kappa"):
        solver.kkt_sensitivity(SQ, FAR, kappa, [1.5, 0.5], 0.5)  # type: ignore[arg-type]


@pytest.mark.parametrize("z, lam, name", [
    ([float("nan"), 0.5], 0.5, "z"), ([1.5, float("inf")], 0.5, "z"), ([1.5], 0.5, "z"),
    ([1.5, 0.5, 0.1], 0.5, "z"), ([1.5, 0.5], float("nan"), "lam"), ([1.5, 0.5], 1.0, "lam"),
    ([1.5, 0.5], -0.5, "lam"), ([1.5, 0.5], "0.5", "lam"),
])
def test_kkt_sensitivity_bad_point(solver: MinScalingSolver, z: object, lam: object, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        solver.kkt_sensitivity(SQ, FAR, 20.0, z, lam)  # type: ignore[arg-type]


def test_kkt_sensitivity_good_point_is_finite(solver: MinScalingSolver) -> None:
    r = solver.polygons(SQ, FAR, 20.0)
    out = solver.kkt_sensitivity(SQ, FAR, 20.0, r.z, r.lam)
    assert all(np.all(np.isfinite(x)) for x in out)


@pytest.mark.parametrize("kappa", [-1.0, 0.0, float("nan"), "20", None])
def test_bad_kappa_everywhere(solver: MinScalingSolver, kappa: object) -> None:
    for call in (lambda: solver.polygons(SQ, FAR, kappa), lambda: solver.batch([SQ], [FAR], kappa),
                 lambda: solver.polygon_ellipse(SQ, [3.5, 0.5, 1.0, 0.0, 1.0], kappa)):
        with pytest.raises(InvalidParameterError, match="kappa"):
            call()  # type: ignore[no-untyped-call]


def test_every_error_is_a_dpcbf_error() -> None:
    assert issubclass(InvalidParameterError, DpcbfError) and issubclass(GeometryError, DpcbfError)
    assert issubclass(InvalidParameterError, ValueError) and issubclass(GeometryError, ValueError)


@pytest.mark.parametrize("n, step", [(5, 2), (7, 2), (7, 3), (8, 3)])
@pytest.mark.parametrize("reverse", [False, True])
def test_star_polygons_are_not_convex(solver: MinScalingSolver, n: int, step: int, reverse: bool) -> None:
    """Every turn of a star polygon {n/step} has the same sign, but it winds `step` times: the check counts
    the windings without atan2 (codegen/csrc/shapes.c)."""
    t = np.arange(n) * 2 * np.pi / n
    star = np.column_stack([np.cos(t), np.sin(t)])[(np.arange(n) * step) % n]
    with pytest.raises(NonConvexPolygonError):
        solver.polygons(star[::-1] if reverse else star, star + 3.0)
