"""Minimum scaling factor α* between two convex shapes (paper problem 8 / 32) and its KKT sensitivity.

Calls the generated C solver (``codegen/min_scaling.py`` + ``codegen/csrc/min_scaling.c``) through ctypes;
no CasADi at run time. Polygons are (N, 2) vertex arrays [m] in a common frame, 3 ≤ N ≤ n_max, convex,
counter-clockwise or clockwise (clockwise input is reordered inside the solver and the gradients are
returned in the caller's vertex order). Each polygon is padded with the LogSumExp scaling function of
eq. 23 at sharpness κ; its containment offset is :func:`lse_offset`.
"""

from __future__ import annotations

import ctypes as C
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import (
    GeometryError,
    InvalidParameterError,
    NotConvergedError,
    TooManyVerticesError,
)
from runtime.native.contract import current
from runtime.native.library import Library, load_library

Array = NDArray[np.float64]

_CONTRACT = current()  # status codes and flag bits of codegen/contract.py, via the manifest
STATUS_NAMES = {0: "converged", **{c: n.lower() for n, c in _CONTRACT.status.items() if c > 0}}
FLAG_WARM, FLAG_COLD_RESTART, FLAG_DUAL_FALLBACK, FLAG_BOUNDARY = (
    _CONTRACT.flags[k] for k in ("WARM", "COLD_RESTART", "DUAL_FALLBACK", "BOUNDARY"))



def lse_offset(n_edges: int, kappa: float) -> float:
    """Containment offset δ = ln(N)/κ (eq. 22): polygon S ⊂ {F_Ss ≤ α + δ} at α = 1.

    LSE ≥ max gives S_s ⊂ S; LSE ≤ max + ln(N)/κ gives S ⊂ S_s*. So α* > 1 + δ of the padded shapes
    certifies that the polygons themselves are disjoint.
    """
    if n_edges < 3 or not kappa > 0:
        raise InvalidParameterError("need n_edges >= 3 and kappa > 0", n_edges=n_edges, kappa=kappa)
    return math.log(n_edges) / kappa


@dataclass(slots=True)
class MinScaling:
    """Result of one α* solve.

    Attributes
    ----------
    alpha : float
        α* (dimensionless).
    z : (2,) array
        Optimal point z* [m] (common frame).
    lam : float
        Multiplier λ_A* ∈ (0, 1) (λ_B = 1 − λ_A, eq. 10a).
    grad_a, grad_b : arrays or None
        dα*/dθ: (N, 2) per polygon vertex [1/m], or (5,) for an ellipse (c_x, c_y, P11, P12, P22).
        ``None`` if not converged or not requested.
    dz_a, dz_b : arrays or None
        dz*/dθ, (2, N, 2) for polygons, (2, 5) for ellipses, if requested.
    iterations : int
        Newton iterations (all phases).
    converged : bool
    status : str
        ``converged``, ``max_iter``, ``line_search_failed``, ``non_finite`` or ``workspace``.
    residual : float
        Final scaled KKT residual.
    flags : int
        Bits: 1 warm start used, 2 warm start failed and cold restart, 4 dual fallback, 8 boundary λ.
    solve_time : float
        Wall time of the C call [s].
    """

    alpha: float
    z: Array
    lam: float
    grad_a: Array | None
    grad_b: Array | None
    dz_a: Array | None
    dz_b: Array | None
    iterations: int
    converged: bool
    status: str
    residual: float
    flags: int
    solve_time: float

    @property
    def warm_start(self) -> Array:
        """(z_x, z_y, λ) to pass as ``warm_start`` next time."""
        return np.array([self.z[0], self.z[1], self.lam])

    def check(self) -> MinScaling:
        """Return self, or raise :class:`NotConvergedError` with context."""
        if not self.converged:
            raise NotConvergedError(
                "minimum scaling solver did not converge", status=self.status,
                iterations=self.iterations, residual=self.residual, flags=self.flags,
            )
        return self


def _ellipse(e: ArrayLike, which: str) -> Array:
    arr = np.ascontiguousarray(e, dtype=np.float64).ravel()
    if arr.size != 5:
        raise GeometryError(f"ellipse {which} must be (c_x, c_y, P11, P12, P22)", size=arr.size)
    return arr


def _raise_input(status: int, shapes: dict[str, int], kappa: float, pair: int | None = None) -> None:
    which = "A" if status > _CONTRACT.status["SHAPE_B"] else "B"
    where = f"shape {which}" if pair is None else f"pair {pair}, shape {which}"
    ctx = {"kappa": kappa} if status == _CONTRACT.status["BAD_KAPPA"] else {"n_vertices": shapes.get(which)}
    raise _CONTRACT.error(status, where, **ctx)


class MinScalingSolver:
    """Reusable α* solver with preallocated buffers (not thread-safe: one per thread).

    Inputs are copied into solver-owned buffers and the C entry point is called with precomputed
    addresses, which keeps the Python overhead near that of one ctypes call.

    Parameters
    ----------
    max_iter : int
        Newton iteration cap per phase.
    tol : float
        Scaled KKT tolerance.
    library : Library, optional
        Defaults to :func:`runtime.native.library.load_library`.
    """

    def __init__(self, max_iter: int = 50, tol: float = 1e-11, library: Library | None = None) -> None:
        self.lib = library or load_library()
        self.n_max = self.lib.n_max
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        n = self.n_max
        self.va = np.zeros((n, 2))
        self.vb = np.zeros((n, 2))
        self.out = np.zeros(7)
        self._warm = np.zeros(3)
        self._ga = np.zeros((n, 2))
        self._gb = np.zeros((n, 2))
        self._dza = np.zeros((2, n, 2))
        self._dzb = np.zeros((2, n, 2))
        self._ea = np.zeros(5)
        self._eb = np.zeros(5)
        self._pe = self.lib.driver("min_scaling_pe")
        self._ee = self.lib.driver("min_scaling_ee")
        self._kkt = self.lib.driver("min_scaling_pp_kkt_sensitivity")
        ptr = lambda a: a.ctypes.data  # noqa: E731
        names = ("va", "vb", "out", "_warm", "_ga", "_gb", "_dza", "_dzb", "_ea", "_eb")
        self._p = {k: ptr(getattr(self, k)) for k in names}
        # The polygon path marshals one struct pointer instead of 13 arguments.
        self._pp_call = self.lib.driver("min_scaling_pp_call")
        _MsArgs = self.lib.contract.struct("ms_args")  # layout checked against the library at load
        p = self._p
        self._args = _MsArgs(va=p["va"], vb=p["vb"], out=p["out"], grad_a=p["_ga"], grad_b=p["_gb"],
                             kappa=20.0, tol=self.tol, max_iter=self.max_iter)
        self._args_ref = C.byref(self._args)
        self._args_grad, self._args_dz = True, False

    def _load_polygon(self, dst: Array, v: ArrayLike, which: str) -> int:
        arr = v if isinstance(v, np.ndarray) else np.asarray(v, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise GeometryError(f"polygon {which} must be an (N, 2) array", shape=arr.shape)
        n = arr.shape[0]
        if n > self.n_max:
            raise TooManyVerticesError(
                f"polygon {which} has more vertices than the generated code supports; regenerate with "
                "`python -m codegen --n-max N` and rebuild", n_vertices=n, n_max=self.n_max,
            )
        dst[:n] = arr
        return n

    def _warm_ptr(self, warm_start: MinScaling | ArrayLike | None) -> int | None:
        if warm_start is None:
            return None
        w = self._warm
        if isinstance(warm_start, MinScaling):
            w[0] = warm_start.z[0]
            w[1] = warm_start.z[1]
            w[2] = warm_start.lam
        else:
            w[:] = np.asarray(warm_start, dtype=float).ravel()[:3]
        return self._p["_warm"]

    def _result(self, status: int, t: float, ga, gb, dza, dzb) -> MinScaling:
        alpha, zx, zy, lam, iters, res, flags = self.out.tolist()
        if status == 0:
            return MinScaling(alpha, np.array((zx, zy)), lam, ga, gb, dza, dzb, int(iters), True,
                              "converged", res, int(flags), t)
        return MinScaling(alpha, np.array((zx, zy)), lam, None, None, None, None, int(iters), False,
                          STATUS_NAMES.get(status, str(status)), res, int(flags), t)

    def polygons(
        self, verts_a: ArrayLike, verts_b: ArrayLike, kappa: float = 20.0,
        warm_start: MinScaling | ArrayLike | None = None, gradients: bool = True, dz: bool = False,
    ) -> MinScaling:
        """α* between two LSE-padded polygons (eq. 23), with dα*/d vertices (eq. 11) by default."""
        na = self._load_polygon(self.va, verts_a, "A")
        nb = self._load_polygon(self.vb, verts_b, "B")
        args, p = self._args, self._p
        args.na = na
        args.nb = nb
        args.kappa = kappa
        args.warm = self._warm_ptr(warm_start)
        if gradients != self._args_grad or dz != self._args_dz:
            args.grad_a, args.grad_b = (p["_ga"], p["_gb"]) if gradients else (None, None)
            args.dz_a, args.dz_b = (p["_dza"], p["_dzb"]) if dz else (None, None)
            self._args_grad, self._args_dz = gradients, dz
        t0 = time.perf_counter()
        st = self._pp_call(self._args_ref)
        t = time.perf_counter() - t0
        if st < 0:
            _raise_input(st, {"A": na, "B": nb}, kappa)
        return self._result(
            st, t,
            self._ga[:na].copy() if gradients else None, self._gb[:nb].copy() if gradients else None,
            self._dza.reshape(-1)[: 4 * na].reshape(2, na, 2).copy() if dz else None,
            self._dzb.reshape(-1)[: 4 * nb].reshape(2, nb, 2).copy() if dz else None,
        )

    def batch(
        self, verts_a: Sequence[ArrayLike], verts_b: Sequence[ArrayLike], kappa: float = 20.0
    ) -> MinScalingBatch:
        """α* and gradients for many polygon pairs in one C call (cold starts), e.g. all obstacles at once."""
        return _batch(self, verts_a, verts_b, kappa)

    def kkt_sensitivity(
        self, verts_a: ArrayLike, verts_b: ArrayLike, kappa: float, z: ArrayLike, lam: float
    ) -> tuple[Array, Array, Array, Array]:
        """dα*/dθ and dz*/dθ from the KKT linear system (eqs. 11–13) at a given (z, λ).

        The solver's own gradients use the envelope form instead; this is the cross-check.
        """
        na = self._load_polygon(self.va, verts_a, "A")
        nb = self._load_polygon(self.vb, verts_b, "B")
        self._warm[:2] = np.asarray(z, dtype=float)
        self._warm[2] = lam
        p = self._p
        st = self._kkt(p["va"], na, p["vb"], nb, kappa, p["_warm"], p["_ga"], p["_gb"], p["_dza"], p["_dzb"])
        if st < 0:
            _raise_input(st, {"A": na, "B": nb}, kappa)
        return (
            self._ga[:na].copy(), self._gb[:nb].copy(),
            self._dza.reshape(-1)[: 4 * na].reshape(2, na, 2).copy(),
            self._dzb.reshape(-1)[: 4 * nb].reshape(2, nb, 2).copy(),
        )

    def polygon_ellipse(
        self, verts_a: ArrayLike, ellipse_b: ArrayLike, kappa: float = 20.0,
        warm_start: MinScaling | ArrayLike | None = None,
    ) -> MinScaling:
        """α* between an LSE-padded polygon A and an ellipse B, F_B = (z − c)ᵀP(z − c)."""
        na = self._load_polygon(self.va, verts_a, "A")
        self._eb[:] = _ellipse(ellipse_b, "B")
        p = self._p
        t0 = time.perf_counter()
        st = self._pe(p["va"], na, p["_eb"], kappa, self._warm_ptr(warm_start), self.max_iter, self.tol,
                      p["out"], p["_ga"], p["_gb"], None, None)
        t = time.perf_counter() - t0
        if st < 0:
            _raise_input(st, {"A": na}, kappa)
        return self._result(st, t, self._ga[:na].copy(), self._gb.reshape(-1)[:5].copy(), None, None)

    def ellipses(
        self, ellipse_a: ArrayLike, ellipse_b: ArrayLike, warm_start: MinScaling | ArrayLike | None = None,
    ) -> MinScaling:
        """α* between two ellipses/balls (section III)."""
        self._ea[:] = _ellipse(ellipse_a, "A")
        self._eb[:] = _ellipse(ellipse_b, "B")
        p = self._p
        t0 = time.perf_counter()
        st = self._ee(p["_ea"], p["_eb"], 1.0, self._warm_ptr(warm_start), self.max_iter, self.tol,
                      p["out"], p["_ga"], p["_gb"], None, None)
        t = time.perf_counter() - t0
        if st < 0:
            _raise_input(st, {}, 1.0)
        ga, gb = self._ga.reshape(-1)[:5].copy(), self._gb.reshape(-1)[:5].copy()
        return self._result(st, t, ga, gb, None, None)


@dataclass(slots=True)
class MinScalingBatch:
    """Results of :meth:`MinScalingSolver.batch` for n pairs (one C call).

    Attributes
    ----------
    alpha, lam : (n,) arrays
    z : (n, 2) array [m]
    converged : (n,) bool array
    iterations : (n,) int array
    grad_a, grad_b : lists of (N_i, 2) / (M_i, 2) arrays, dα*/d vertices (zeros where not converged)
    solve_time : float
        Wall time of the C call for all pairs [s].
    """

    alpha: Array
    z: Array
    lam: Array
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    grad_a: list[Array]
    grad_b: list[Array]
    solve_time: float


def _batch(solver: MinScalingSolver, verts_a: Sequence[ArrayLike], verts_b: Sequence[ArrayLike],
           kappa: float) -> MinScalingBatch:
    n, nm = len(verts_a), solver.n_max
    if len(verts_b) != n:
        raise GeometryError("verts_a and verts_b must hold the same number of polygons",
                            n_a=n, n_b=len(verts_b))
    va, vb = np.zeros((n, nm, 2)), np.zeros((n, nm, 2))
    na, nb = np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int32)
    for i in range(n):
        na[i] = solver._load_polygon(va[i], verts_a[i], f"A[{i}]")
        nb[i] = solver._load_polygon(vb[i], verts_b[i], f"B[{i}]")
    out, status = np.zeros((n, 7)), np.zeros(n, dtype=np.int32)
    ga, gb = np.zeros((n, nm, 2)), np.zeros((n, nm, 2))
    t0 = time.perf_counter()
    solver.lib.driver("min_scaling_pp_batch")(
        n, va.ctypes.data, na.ctypes.data, 2 * nm, vb.ctypes.data, nb.ctypes.data, 2 * nm, kappa,
        solver.max_iter, solver.tol, out.ctypes.data, status.ctypes.data, ga.ctypes.data, gb.ctypes.data)
    t = time.perf_counter() - t0
    bad = np.flatnonzero(status < 0)
    if bad.size:
        i = int(bad[0])
        _raise_input(int(status[i]), {"A": int(na[i]), "B": int(nb[i])}, kappa, pair=i)
    ok = status == 0
    return MinScalingBatch(
        alpha=out[:, 0].copy(), z=out[:, 1:3].copy(), lam=out[:, 3].copy(), converged=ok,
        iterations=out[:, 4].astype(np.int64), grad_a=[ga[i, : na[i]] * ok[i] for i in range(n)],
        grad_b=[gb[i, : nb[i]] * ok[i] for i in range(n)], solve_time=t,
    )


_default: MinScalingSolver | None = None


def min_scaling(
    verts_a: ArrayLike, verts_b: ArrayLike, kappa: float = 20.0,
    warm_start: MinScaling | ArrayLike | None = None, dz: bool = False,
) -> MinScaling:
    """α* between two convex polygons padded by eq. 23, with gradients w.r.t. both polygons' vertices.

    Parameters
    ----------
    verts_a, verts_b : (N, 2), (M, 2) arrays
        Convex polygon vertices [m], same frame; CCW or CW; 3 ≤ N, M ≤ n_max.
    kappa : float
        LogSumExp sharpness κ > 0.
    warm_start : MinScaling or (z_x, z_y, λ), optional
        A previous solution; a failed warm start is retried from a cold start (flag bit 2).
    dz : bool
        Also return dz*/dθ.

    Returns
    -------
    MinScaling
        ``.alpha``, ``.z``, ``.lam``, ``.grad_a`` (N, 2), ``.grad_b`` (M, 2), ``.iterations``, ``.converged``.

    Raises
    ------
    GeometryError subclasses
        Non-convex, degenerate, non-finite or too many vertices (which shape is named).
    """
    global _default
    if _default is None:
        _default = MinScalingSolver()
    return _default.polygons(verts_a, verts_b, kappa, warm_start, dz=dz)
