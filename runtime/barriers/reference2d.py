"""NumPy reference of the 2D DP-CBF (eqs. 36–38, 42): the definitions the C driver is tested against.

:class:`ReferenceCbf2D` computes what :class:`runtime.barriers.cbf2d.DirectionalProjectionCbf2D` computes,
with the same conventions (:mod:`runtime.barriers.base`), from independent parts: d_min and its rate by
:mod:`runtime.geometry.distance2d`, α0 by :class:`~runtime.barriers.barrier.Alpha0Schedule`, and α with its
gradients from a ``seg2d`` callable — the compiled ``<model>_seg2d`` by default, or any function with its
calling convention (the symbolic CasADi one in the tests). For tests and cross-checks, not the control loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.barriers.barrier import Alpha0Schedule, CbfEvaluation
from runtime.barriers.base import ProjectionBarrier, velocity_scale
from runtime.barriers.cbf2d import DEFAULT_SMOOTHING, _library, _point, _scalar, pose_distance
from runtime.barriers.options import DEFAULT_FD_STEP, DEFAULT_V_FLOOR, BarrierOptions, count, positive
from runtime.errors import GeneratedCodeStale, NonFiniteInputError, ProjectionError
from runtime.geometry.distance2d import DistanceResult, distance_rate
from runtime.geometry.polygon import check_polygon
from runtime.geometry.polygon2d import as_ccw, pad_vertices

Array = NDArray[np.float64]
#: Generated-function protocol: the 11 dense inputs of ``<model>_seg2d`` (column-major flat) in order,
#: returning at least (alpha, grad_a, grad_b, ...) as arrays.
SegFunction = Callable[..., Sequence[Array]]


class ReferenceCbf2D(ProjectionBarrier):
    """The 2D barrier evaluated in NumPy around a ``seg2d`` callable (module docstring).

    Parameters
    ----------
    shape_a, shape_b, alpha0, v_floor, smoothing, alpha0_rate, fd_step, record_timings, gradients
        As for :class:`~runtime.barriers.cbf2d.DirectionalProjectionCbf2D`. Timings [s]: ``distance``
        (d_min, α0, α̇0), ``seg2d`` and ``total``.
    function : callable, optional
        A ``<model>_seg2d`` implementation; the compiled one when omitted.
    n_max : int, optional
        Vertex count ``function`` was generated for (required with ``function``).
    """

    def __init__(
        self, shape_a: ArrayLike, shape_b: ArrayLike, alpha0: Alpha0Schedule,
        v_floor: float = DEFAULT_V_FLOOR, *, smoothing: float = DEFAULT_SMOOTHING,
        alpha0_rate: str = "analytic", fd_step: float = DEFAULT_FD_STEP, record_timings: bool = False,
        gradients: str = "when_active", function: SegFunction | None = None, n_max: int | None = None,
    ) -> None:  # fmt: skip
        super().__init__(
            alpha0, BarrierOptions.checked(v_floor, alpha0_rate, fd_step, gradients, record_timings), dim=2
        )
        self.smoothing = positive("smoothing", smoothing)
        if function is None:
            lib = _library()
            if n_max is not None and n_max != lib.n_max:
                raise GeneratedCodeStale(
                    "the library was generated for another n_max; run "
                    "`python -m codegen --n-max N && make build`",
                    n_max=n_max,
                    library_n_max=lib.n_max,
                )
            n_max, function = lib.n_max, lib.function(f"{lib.model}_seg2d")
        if n_max is None:
            raise GeneratedCodeStale("n_max is required when a seg2d function is passed explicitly")
        self.n_max = count("n_max", n_max, 3, 1 << 16)
        self.shape_a = as_ccw(check_polygon(shape_a, name="shape_a"), name="shape_a")
        self.shape_b = as_ccw(check_polygon(shape_b, name="shape_b"), name="shape_b")
        self._za = self.shape_a.view(np.complex128).ravel().copy()
        self._zb = self.shape_b.view(np.complex128).ravel().copy()
        k = self.n_max
        self._va, self._vb = pad_vertices(self.shape_a, k).ravel(), pad_vertices(self.shape_b, k).ravel()
        self._ma = (np.arange(k) < self.shape_a.shape[0]).astype(float)
        self._mb = (np.arange(k) < self.shape_b.shape[0]).astype(float)
        self._eps = np.array([self.smoothing])
        self._fn: Any = function
        self._buffers: list[Array] | None = None
        if hasattr(function, "call_buffers") and hasattr(function, "inputs"):  # a library GeneratedFunction
            bufs = function.inputs
            sizes = [b.size for b in bufs]
            if sizes != [2 * k, k, 2, 1, 2, 2 * k, k, 2, 1, 2, 1]:
                raise GeneratedCodeStale(
                    "seg2d signature differs from this runtime's; run `make generate && make build`",
                    input_sizes=sizes,
                    n_max=k,
                )
            for i, const in ((0, self._va), (1, self._ma), (5, self._vb), (6, self._mb), (10, self._eps)):
                bufs[i][:] = const
            self._buffers = bufs

    def distance(
        self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
    ) -> DistanceResult:
        """Exact d_min and witness points at the given poses (eq. 37)."""
        return pose_distance(self._za, self._zb, pos_a, heading_a, pos_b, heading_b)

    def evaluate(
        self, pos_a: ArrayLike, heading_a: float, vel_a: ArrayLike, pos_b: ArrayLike, heading_b: float,
        vel_b: ArrayLike, *, heading_rate_a: float = 0.0, heading_rate_b: float = 0.0,
    ) -> CbfEvaluation:  # fmt: skip
        """As :meth:`runtime.barriers.cbf2d.DirectionalProjectionCbf2D.evaluate`."""
        (pax, pay), (pbx, pby) = _point("pos_a", pos_a), _point("pos_b", pos_b)
        (vax, vay), (vbx, vby) = _point("vel_a", vel_a), _point("vel_b", vel_b)
        tha, thb = _scalar("heading_a", heading_a), _scalar("heading_b", heading_b)
        wa, wb = _scalar("heading_rate_a", heading_rate_a), _scalar("heading_rate_b", heading_rate_b)
        xrx, xry, vrx, vry = pbx - pax, pby - pay, vbx - vax, vby - vay
        speed = math.hypot(vrx, vry)
        if not math.isfinite(pax + pay + pbx + pby + vax + vay + vbx + vby + tha + thb + wa + wb + speed):
            raise NonFiniteInputError(
                "CBF state holds NaN or inf (or v_rel = v_B − v_A overflows)",
                pos_a=(pax, pay),
                heading_a=tha,
                vel_a=(vax, vay),
                heading_rate_a=wa,
                pos_b=(pbx, pby),
                heading_b=thb,
                vel_b=(vbx, vby),
                heading_rate_b=wb,
            )
        moving = speed >= self.v_floor
        active = xrx * vrx + xry * vry <= 0.0 and moving  # eqs. 36, 42 + floor
        with self._lock:
            t0 = time.perf_counter()
            pa, pb = np.array((pax, pay)), np.array((pbx, pby))
            res = self.distance(pa, tha, pb, thb)
            d_min = res.distance
            alpha0 = self.alpha0.value(d_min)
            if self.alpha0_rate == "analytic":
                alpha0_dot = self.alpha0.rate(
                    d_min, distance_rate(res, pa, (vax, vay), wa, pb, (vbx, vby), wb)
                )
            else:
                dt = self.fd_step
                nxt = self.distance(pa + dt * np.array((vax, vay)), tha + dt * wa,
                                    pb + dt * np.array((vbx, vby)), thb + dt * wb)  # fmt: skip
                alpha0_dot = self.alpha0.rate_finite_difference(d_min, nxt.distance, dt)
            t1 = time.perf_counter()
            if not moving:
                timings = {"distance": t1 - t0, "total": t1 - t0} if self.record_timings else {}
                return self._below_floor(alpha0, alpha0_dot, d_min, timings)
            s = velocity_scale(speed)
            if s != 1.0:  # scale before the kernel squares v_rel (exact: a power of two)
                vax, vay, vbx, vby = 0.0, 0.0, vrx * s, vry * s
            alpha, ga, gb = self._seg2d(pax, pay, tha, vax, vay, pbx, pby, thb, vbx, vby)
            t2 = time.perf_counter()
        if not math.isfinite(alpha):
            raise ProjectionError("generated seg2d returned a non-finite alpha", alpha=alpha, speed=speed)
        if active or self.always_gradients:
            g = np.concatenate((np.ravel(ga), np.ravel(gb))).astype(float)
            g[[3, 4, 8, 9]] *= s
        else:
            g = np.zeros(10)
        timings = {"distance": t1 - t0, "seg2d": t2 - t1, "total": t2 - t0} if self.record_timings else {}
        return self._record(alpha, alpha0, alpha0_dot, d_min, active, g, timings)

    def _seg2d(
        self, pax: float, pay: float, tha: float, vax: float, vay: float,
        pbx: float, pby: float, thb: float, vbx: float, vby: float,
    ) -> tuple[float, Array, Array]:  # fmt: skip
        """α, ∂α/∂x_A, ∂α/∂x_B from the seg2d function (library buffers are reused: copy to keep)."""
        bufs, fn = self._buffers, self._fn
        if bufs is not None:
            pa, ta, wa, pb, tb, wb = bufs[2], bufs[3], bufs[4], bufs[7], bufs[8], bufs[9]
            pa[0], pa[1], ta[0], wa[0], wa[1] = pax, pay, tha, vax, vay
            pb[0], pb[1], tb[0], wb[0], wb[1] = pbx, pby, thb, vbx, vby
            status = fn.call_buffers()
            if status != 0:
                raise ProjectionError("generated seg2d returned an error status", status=status)
            out = fn.outputs
        else:
            out = fn(
                self._va, self._ma, np.array((pax, pay)), np.array((tha,)), np.array((vax, vay)),
                self._vb, self._mb, np.array((pbx, pby)), np.array((thb,)), np.array((vbx, vby)), self._eps,
            )  # fmt: skip
        return (
            float(np.ravel(out[0])[0]),
            np.array(out[1], dtype=float).ravel(),
            np.array(out[2], dtype=float).ravel(),
        )
