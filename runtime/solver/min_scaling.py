"""Minimum scaling factor α* between two convex shapes (paper problem 8 / 32) and its KKT sensitivity.

Calls the generated C solver (``codegen/min_scaling.py`` + ``codegen/csrc/min_scaling.c``) through ctypes;
no CasADi at run time. Polygons are (N, 2) vertex arrays [m] in a common frame, 3 ≤ N ≤ n_max, convex,
counter-clockwise or clockwise (clockwise input is reordered inside the solver and the gradients are
returned in the caller's vertex order). Each polygon is padded with the LogSumExp scaling function of
eq. 23 at sharpness κ; its containment offset is :func:`lse_offset`.

Threads: the C call releases the GIL. A :class:`MinScalingSolver` guards its buffers with its own lock (one
object shared by threads is safe, its calls run one at a time); :func:`min_scaling` keeps one solver per
thread, so threads calling it never wait for each other.
"""

from __future__ import annotations

import ctypes as C
import math
import threading
import time
from collections.abc import Sequence
from numbers import Integral
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from runtime.errors import InvalidParameterError, NotConvergedError, SolverError
from runtime.native.artifacts import library_arg
from runtime.native.library import Library
from runtime.solver.batch import solve_batch
from runtime.solver.inputs import (
    KAPPA_MIN,
    check_kappa,
    check_max_iter,
    check_tol,
    load_ellipse,
    load_kkt_point,
    load_polygon,
    load_warm,
    raise_status,
)
from runtime.solver.result import (
    FLAG_BOUNDARY,
    FLAG_COLD_RESTART,
    FLAG_DUAL_FALLBACK,
    FLAG_SEGMENT_RESTART,
    FLAG_WARM,
    STATUS_NAMES,
    Array,
    MinScaling,
    MinScalingBatch,
)

__all__ = [
    "FLAG_BOUNDARY", "FLAG_COLD_RESTART", "FLAG_DUAL_FALLBACK", "FLAG_SEGMENT_RESTART", "FLAG_WARM",
    "STATUS_NAMES", "PADDINGS", "MinScaling", "MinScalingBatch", "MinScalingSolver", "lse_offset",
    "min_scaling",
]
_AB = {"A": "verts_a", "B": "verts_b"}


#: LogSumExp paddings of the polygon scaling function (``codegen/polygon.py``): the paper's eq. 23, and the
#: edge-length-weighted one (3D barrier option ``padding``), in the C code order (dp3d_args.padding).
PADDINGS = ("uniform", "weighted")


def lse_offset(n_edges: int, kappa: float, padding: str = "uniform") -> float:
    """Containment offset δ of the padding: polygon S ⊂ {F_Ss ≤ α + δ} at α = 1.

    ``"uniform"`` (eq. 22): δ = ln(N)/κ; LSE ≥ max gives S_s ⊂ S, LSE ≤ max + ln(N)/κ gives S ⊂ S_s*.
    ``"weighted"`` (weights ℓ_i/Σℓ_j summing to 1): LSE_w ≤ max gives S ⊂ {F_w ≤ 1}, so δ = 0.
    Either way α* > 1 + δ of the padded shapes certifies that the polygons themselves are disjoint.
    """
    if isinstance(n_edges, bool) or not isinstance(n_edges, Integral) or n_edges < 3:
        raise InvalidParameterError("n_edges must be an integer >= 3", n_edges=n_edges)
    kappa_ = check_kappa(kappa)
    if not isinstance(padding, str) or padding not in PADDINGS:
        raise InvalidParameterError(f"padding must be one of {PADDINGS}", padding=padding)
    return 0.0 if padding == "weighted" else math.log(n_edges) / kappa_


class MinScalingSolver:
    """Reusable α* solver with preallocated buffers, safe to share between threads (a per-object lock).

    Inputs are copied into solver-owned buffers and the C entry point is called with precomputed
    addresses, which keeps the Python overhead near that of one ctypes call.

    Parameters
    ----------
    max_iter : int
        Newton iteration cap per phase, in [1, 10000].
    tol : float
        Scaled KKT tolerance, in (0, 1).
    library : Library, optional
        Defaults to :func:`runtime.native.library.load_library`.

    Raises
    ------
    InvalidParameterError
        ``max_iter`` or ``tol`` out of range, NaN or not a number.
    """

    def __init__(self, max_iter: int = 50, tol: float = 1e-11, library: Library | None = None) -> None:
        self._max_iter, self._tol = check_max_iter(max_iter), check_tol(tol)
        self.lib = library_arg(library)
        self.n_max = self.lib.n_max
        self._lock = threading.Lock()
        n = self.n_max
        self.va, self.vb, self.out, self._warm = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(7), np.zeros(3)
        self._ga, self._gb = np.zeros((n, 2)), np.zeros((n, 2))
        self._dza, self._dzb = np.zeros((2, n, 2)), np.zeros((2, n, 2))
        self._dla, self._dlb = np.zeros((n, 2)), np.zeros((n, 2))
        self._ea, self._eb = np.zeros(5), np.zeros(5)
        self._pe = self.lib.driver("min_scaling_pe")
        self._ee = self.lib.driver("min_scaling_ee")
        self._kkt = self.lib.driver("min_scaling_pp_kkt_sensitivity")
        names = ("va", "vb", "out", "_warm", "_ga", "_gb", "_dza", "_dzb", "_dla", "_dlb", "_ea", "_eb")
        self._p: dict[str, int] = {k: int(getattr(self, k).ctypes.data) for k in names}
        # The polygon path marshals one struct pointer instead of 13 arguments.
        self._pp_call = self.lib.driver("min_scaling_pp_call")
        _MsArgs = self.lib.contract.struct("ms_args")  # layout checked against the library at load
        p = self._p
        self._args = _MsArgs(va=p["va"], vb=p["vb"], out=p["out"], grad_a=p["_ga"], grad_b=p["_gb"],
                             kappa=20.0, tol=self._tol, max_iter=self._max_iter)
        self._args_ref = C.byref(self._args)
        self._args_grad, self._args_dz = True, False

    @property
    def max_iter(self) -> int:
        """Newton iteration cap per phase (validated on assignment)."""
        return self._max_iter

    @max_iter.setter
    def max_iter(self, value: int) -> None:
        with self._lock:
            self._max_iter = self._args.max_iter = check_max_iter(value)

    @property
    def tol(self) -> float:
        """Scaled KKT tolerance (validated on assignment)."""
        return self._tol

    @tol.setter
    def tol(self, value: float) -> None:
        with self._lock:
            self._tol = self._args.tol = check_tol(value)

    def _warm_ptr(self, warm_start: MinScaling | ArrayLike | None) -> int | None:
        if warm_start is None:
            return None
        w = self._warm
        if isinstance(warm_start, MinScaling):
            w[0], w[1], w[2] = warm_start.z[0], warm_start.z[1], warm_start.lam
        else:
            load_warm(w, warm_start)
        return self._p["_warm"]

    def _result(self, status: int, t: float, ga: Array | None, gb: Array | None, dza: Array | None,
                dzb: Array | None) -> MinScaling:
        alpha, zx, zy, lam, iters, res, flags = self.out.tolist()
        if status == 0:
            return MinScaling(alpha, np.array((zx, zy)), lam, ga, gb, dza, dzb, int(iters), True,
                              "converged", res, int(flags), t)
        if not math.isfinite(alpha + zx + zy):  # status non_finite: never hand back a NaN α
            raise NotConvergedError(
                "the alpha* solver ended in a non-finite iterate (coordinates near the double range, "
                "~1e150 m, or an extreme kappa)", status=STATUS_NAMES.get(status, str(status)),
                iterations=int(iters))
        return MinScaling(alpha, np.array((zx, zy)), lam, None, None, None, None, int(iters), False,
                          STATUS_NAMES.get(status, str(status)), res, int(flags), t)

    def polygons(
        self, verts_a: ArrayLike, verts_b: ArrayLike, kappa: float = 20.0,
        warm_start: MinScaling | ArrayLike | None = None, gradients: bool = True, dz: bool = False,
    ) -> MinScaling:
        """α* between two LSE-padded polygons (eq. 23), with dα*/d vertices (eq. 11) by default.

        Raises :class:`GeometryError` subclasses for bad vertices and :class:`InvalidParameterError` for a
        bad κ or warm start; each names the argument.
        """
        with self._lock:
            na = load_polygon(self.va, verts_a, "verts_a", self.n_max)
            nb = load_polygon(self.vb, verts_b, "verts_b", self.n_max)
            args, p = self._args, self._p
            args.na = na
            args.nb = nb
            if type(kappa) is float and kappa >= KAPPA_MIN:  # the per-call case (C rejects inf)
                args.kappa = kappa
            else:
                try:
                    if isinstance(kappa, bool) or not kappa >= KAPPA_MIN:  # bool, NaN, subnormal
                        raise TypeError
                    args.kappa = kappa  # the C driver rejects κ ≤ 0 and inf
                except (TypeError, ValueError):  # ValueError: an array compared with KAPPA_MIN
                    args.kappa = check_kappa(kappa)  # the typed error, or a Real ctypes does not take
            args.warm = self._warm_ptr(warm_start)
            if gradients != self._args_grad or dz != self._args_dz:
                args.grad_a, args.grad_b = (p["_ga"], p["_gb"]) if gradients else (None, None)
                args.dz_a, args.dz_b = (p["_dza"], p["_dzb"]) if dz else (None, None)
                args.dlam_a, args.dlam_b = (p["_dla"], p["_dlb"]) if dz else (None, None)
                self._args_grad, self._args_dz = gradients, dz
            t0 = time.perf_counter()
            st: int = self._pp_call(self._args_ref)
            t = time.perf_counter() - t0
            if st < 0:
                raise_status(st, {"A": na, "B": nb}, _AB, kappa)
            r = self._result(
                st, t,
                self._ga[:na].copy() if gradients else None, self._gb[:nb].copy() if gradients else None,
                self._dza.reshape(-1)[: 4 * na].reshape(2, na, 2).copy() if dz else None,
                self._dzb.reshape(-1)[: 4 * nb].reshape(2, nb, 2).copy() if dz else None,
            )
            if dz and r.converged:
                r.dlam_a, r.dlam_b = self._dla[:na].copy(), self._dlb[:nb].copy()
            return r

    def batch(
        self, verts_a: Sequence[ArrayLike], verts_b: Sequence[ArrayLike], kappa: float = 20.0
    ) -> MinScalingBatch:
        """α* and gradients for many polygon pairs in one C call (cold starts), e.g. all obstacles at once."""
        return solve_batch(self, verts_a, verts_b, kappa)

    def kkt_sensitivity(
        self, verts_a: ArrayLike, verts_b: ArrayLike, kappa: float, z: ArrayLike, lam: float
    ) -> tuple[Array, Array, Array, Array]:
        """dα*/dθ and dz*/dθ from the KKT linear system (eqs. 11–13) at a given (z [m], λ ∈ (0, 1)).

        The solver's own gradients use the envelope form instead; this is the cross-check.

        Raises
        ------
        GeometryError subclasses, InvalidParameterError
            Bad vertices, κ, z or λ (named).
        SolverError
            The KKT matrix is singular at (z, λ), e.g. for two polygons with the same centroid.
        """
        kappa = check_kappa(kappa)
        with self._lock:
            na = load_polygon(self.va, verts_a, "verts_a", self.n_max)
            nb = load_polygon(self.vb, verts_b, "verts_b", self.n_max)
            load_kkt_point(self._warm, z, lam)
            p = self._p
            st = self._kkt(p["va"], na, p["vb"], nb, kappa, p["_warm"], p["_ga"], p["_gb"], p["_dza"],
                           p["_dzb"])
            if st < 0:
                raise_status(st, {"A": na, "B": nb}, _AB, kappa)
            out = (
                self._ga[:na].copy(), self._gb[:nb].copy(),
                self._dza.reshape(-1)[: 4 * na].reshape(2, na, 2).copy(),
                self._dzb.reshape(-1)[: 4 * nb].reshape(2, nb, 2).copy(),
            )
        if not all(np.isfinite(x).all() for x in out):  # a singular KKT matrix, e.g. coinciding centroids
            raise SolverError("kkt_sensitivity: the KKT system is singular at this (z, lam); no sensitivity",
                              z=np.asarray(z).tolist(), lam=lam, kappa=kappa)
        return out

    def polygon_ellipse(
        self, verts_a: ArrayLike, ellipse_b: ArrayLike, kappa: float = 20.0,
        warm_start: MinScaling | ArrayLike | None = None,
    ) -> MinScaling:
        """α* between an LSE-padded polygon A and an ellipse B, F_B = (z − c)ᵀP(z − c)."""
        kappa = check_kappa(kappa)
        with self._lock:
            na = load_polygon(self.va, verts_a, "verts_a", self.n_max)
            load_ellipse(self._eb, ellipse_b, "ellipse_b")
            p = self._p
            t0 = time.perf_counter()
            st = self._pe(p["va"], na, p["_eb"], kappa, self._warm_ptr(warm_start), self._max_iter,
                          self._tol, p["out"], p["_ga"], p["_gb"], None, None)
            t = time.perf_counter() - t0
            if st < 0:
                raise_status(st, {"A": na}, {"A": "verts_a", "B": "ellipse_b"}, kappa)
            return self._result(st, t, self._ga[:na].copy(), self._gb.reshape(-1)[:5].copy(), None, None)

    def ellipses(
        self, ellipse_a: ArrayLike, ellipse_b: ArrayLike, warm_start: MinScaling | ArrayLike | None = None,
    ) -> MinScaling:
        """α* between two ellipses/balls (section III)."""
        with self._lock:
            load_ellipse(self._ea, ellipse_a, "ellipse_a")
            load_ellipse(self._eb, ellipse_b, "ellipse_b")
            p = self._p
            t0 = time.perf_counter()
            st = self._ee(p["_ea"], p["_eb"], 1.0, self._warm_ptr(warm_start), self._max_iter, self._tol,
                          p["out"], p["_ga"], p["_gb"], None, None)
            t = time.perf_counter() - t0
            if st < 0:
                raise_status(st, {}, {"A": "ellipse_a", "B": "ellipse_b"}, 1.0)
            ga, gb = self._ga.reshape(-1)[:5].copy(), self._gb.reshape(-1)[:5].copy()
            return self._result(st, t, ga, gb, None, None)


_local = threading.local()


def _thread_solver() -> MinScalingSolver:
    """This thread's solver for :func:`min_scaling` (created on first use)."""
    s: Any = getattr(_local, "solver", None)
    if s is None:
        s = _local.solver = MinScalingSolver()
    return s  # type: ignore[no-any-return]


def min_scaling(
    verts_a: ArrayLike, verts_b: ArrayLike, kappa: float = 20.0,
    warm_start: MinScaling | ArrayLike | None = None, dz: bool = False,
) -> MinScaling:
    """α* between two convex polygons padded by eq. 23, with gradients w.r.t. both polygons' vertices.

    Thread-safe: each thread uses its own solver.

    Parameters
    ----------
    verts_a, verts_b : (N, 2), (M, 2) arrays
        Convex polygon vertices [m], same frame; CCW or CW; 3 ≤ N, M ≤ n_max.
    kappa : float
        LogSumExp sharpness κ > 0.
    warm_start : MinScaling or (z_x, z_y, λ), optional
        A previous solution; a failed warm start is retried from a cold start (flag bit 2).
    dz : bool
        Also return dz*/dθ and dλ*/dθ (eq. 12), e.g. for :meth:`MinScaling.predicted_warm_start`.

    Returns
    -------
    MinScaling
        ``.alpha``, ``.z``, ``.lam``, ``.grad_a`` (N, 2), ``.grad_b`` (M, 2), ``.iterations``, ``.converged``.

    Raises
    ------
    GeometryError subclasses
        Non-convex, degenerate, non-finite, non-real or too many vertices (the argument is named).
    InvalidParameterError
        κ not positive and finite, or a malformed warm start.
    """
    return _thread_solver().polygons(verts_a, verts_b, kappa, warm_start, dz=dz)
