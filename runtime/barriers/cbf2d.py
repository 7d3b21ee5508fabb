"""2D directional projection CBF h = α − α0 for two rigid convex polygons (paper eqs. 33, 36–38, 42).

Conventions (world frame W, SI units): body A is controlled, B is the obstacle. A body's state is its
position p (the body-frame origin, the centroid for the paper's rectangles) [m], heading θ [rad] (world
vertex w = p + R(θ) v for body-frame vertex v) and the world velocity v of p [m/s]; its heading rate ω
[rad/s] is needed only for α̇0. x_rel = p_B − p_A and v_rel = v_B − v_A (eq. 33).

α and ∂α/∂(p, θ, v) of both bodies come from the generated C function ``<model>_seg2d`` (see
:mod:`codegen.projection2d` for the smoothing of d and the min/max switches); nothing else computes them.

Documented choices
------------------
* Trigger: the constraint is active iff ⟨x_rel, v_rel⟩ ≤ 0 (eq. 36, 42) and |v_rel| ≥ ``v_floor``.
  α depends on v_rel only through its direction, so |∂α/∂v| = |∂α/∂φ| / |v_rel| (φ the direction angle):
  the floor bounds the velocity gradient handed to the QP by |∂α/∂φ| / v_floor. Below the floor the bodies
  close in at less than v_floor, the constraint is off (gradients zero) and α is still reported, evaluated
  along v_rel/|v_rel| (α is continuous across the floor), or along −x_rel (B heading straight at A) when
  v_rel = 0 exactly, or along world x when x_rel = 0 too. No NaN is produced for any finite input.
  The default floor 0.05 m/s is a tenth of the paper's obstacle speeds (0.2–0.54 m/s, section VI-A): the
  velocity gradient is at most 20× its value at 1 m/s, and a closing speed below it is negligible over a
  control step. The constraint switching off/on at the floor is of the same kind as the paper's trigger.
* Smoothing: d in eq. 42 is sqrt(Δc² + ε²) − ε with ε = ``smoothing`` [m] (default 1 mm; conservative:
  α − 2ε/(L_A + L_B) ≤ α_ε ≤ α, so α_ε > 1 still proves the bodies disjoint).
* α0 (eq. 37) uses the exact polygon distance d_min (:mod:`runtime.geometry.distance2d`). α̇0 is analytic by
  default,
  −τ e^{−τ d_min} ḋ_min with ḋ_min from the rigid-body velocities v + ω·perp(w − p) of the witness points;
  ``alpha0_rate="finite_difference"`` gives eq. 38 instead, the forward difference over ``fd_step`` seconds
  of d_min along the same constant-velocity, constant-heading-rate motion. Like eq. 38, α̇0 is a number fed
  into L_f h (:func:`runtime.barriers.barrier.lie_derivatives`): when A's heading rate is itself a control
  input (the
  unicycle's u1), pass the current command estimate; its effect on α0 is then not part of L_g h.

Pipelines
---------
``backend="c"`` (the default when no ``function`` is injected): one call of the hand-written driver
``<model>_dp2d_call`` (``codegen/csrc/dp2d.c``) on a preallocated struct does the whole evaluation (world
vertices, exact d_min with witness points, α0, α̇0, trigger, floor, the generated seg2d); Python copies the
state in and builds the record. ``backend="python"`` (and ``evaluate_reference`` on either backend) is the
NumPy reference of the same definitions (:mod:`runtime.geometry.distance2d` for d_min, the generated or an
injected
``seg2d`` for α); the two agree to rounding (tests/test_dp2d.py).
"""

from __future__ import annotations

import ctypes as C
import math
import time
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.barriers.barrier import Alpha0Schedule, BodyGradient, CbfEvaluation, fast_record
from runtime.errors import GeneratedCodeStale, GeometryError, NonFiniteInputError, ProjectionError
from runtime.geometry.distance2d import DistanceResult, distance_rate, stacked_distance
from runtime.geometry.polygon import check_polygon
from runtime.geometry.polygon2d import as_ccw, pad_vertices
from runtime.native.contract import current

Array = NDArray[np.float64]
#: Generated-function protocol: the 11 dense inputs of ``<model>_seg2d`` (column-major flat) in order, returns
#: at least (alpha, grad_a, grad_b, ...) as arrays.
SegFunction = Callable[..., Sequence[Array]]
Backend = Literal["c", "python"]

DEFAULT_V_FLOOR = 0.05  # m/s
DEFAULT_SMOOTHING = 1.0e-3  # m
FUNCTION_NAME = "seg2d"

# Layout of the C pipeline's out buffer (dp2d_result of codegen/contract.py, packed doubles) and its codes.
_CONTRACT = current()
_OUT_SIZE = C.sizeof(_CONTRACT.struct("dp2d_result")) // 8
_OUT_GRAD = _CONTRACT.offset("dp2d_result", "grad_a") // 8
_STATUS_NONFINITE, _STATUS_SEG2D, _STATUS_ALPHA = (
    _CONTRACT.status[k] for k in ("DP2D_NONFINITE", "DP2D_SEG2D_STATUS", "DP2D_ALPHA_NONFINITE"))


class DirectionalProjectionCbf2D:
    """h = α − α0 for a controlled polygon A and an obstacle polygon B (eqs. 36, 37, 42).

    Parameters
    ----------
    shape_a, shape_b : (N, 2) array-like
        Convex body-frame vertices [m] (either winding; stored CCW).
    alpha0 : Alpha0Schedule
        α0 = exp(−τ d_min) + δ (eq. 37) or a constant.
    v_floor : float
        Minimum |v_rel| [m/s] for the constraint to be active (> 0); see the module docstring.
    smoothing : float
        ε [m] > 0 of the smoothed centre distance in eq. 42.
    alpha0_rate : {"analytic", "finite_difference"}
        How α̇0 is computed (witness-point kinematics, or eq. 38).
    fd_step : float
        Δ [s] of eq. 38.
    function : callable, optional
        A ``<model>_seg2d`` implementation for the Python pipeline (e.g. the symbolic one in tests); the
        compiled one is used when omitted.
    n_max : int, optional
        Vertex count the function was generated for; read from the library when omitted.
    record_timings : bool
        Fill ``CbfEvaluation.timings`` [µs]: C pipeline ``c_us`` (the one C call) and ``total_us`` (state
        copies, call and unpacking); Python pipeline ``distance_us`` (d_min, α0, α̇0) and ``seg2d_us``.
    gradients : {"when_active", "always"}
        ``"always"`` returns ∂α/∂x whenever |v_rel| ≥ ``v_floor``, also where the eq. 36 trigger is off, for
        callers that impose the constraint by a rule of their own (a latch); ``active`` still reports eq. 36.
    backend : {"c", "python"}, optional
        Pipeline of :meth:`evaluate` (module docstring). Default: ``"c"`` unless ``function`` is given or
        ``alpha0`` is not a plain :class:`Alpha0Schedule` (then ``"python"``).

    Notes
    -----
    The parameters are copied into the C pipeline's struct at construction: treat them as read-only. Not
    thread-safe: buffers are preallocated and reused (one instance per thread).
    """

    def __init__(
        self,
        shape_a: ArrayLike,
        shape_b: ArrayLike,
        alpha0: Alpha0Schedule,
        v_floor: float = DEFAULT_V_FLOOR,
        *,
        smoothing: float = DEFAULT_SMOOTHING,
        alpha0_rate: Literal["analytic", "finite_difference"] = "analytic",
        fd_step: float = 1.0e-6,
        function: SegFunction | None = None,
        n_max: int | None = None,
        record_timings: bool = False,
        backend: Backend | None = None,
        gradients: Literal["when_active", "always"] = "when_active",
    ) -> None:
        if gradients not in ("when_active", "always"):
            raise ValueError(f"gradients must be 'when_active' or 'always', got {gradients!r}")
        self.always_gradients = gradients == "always"
        for name, val in (("v_floor", v_floor), ("smoothing", smoothing), ("fd_step", fd_step)):
            if not (val > 0 and math.isfinite(val)):
                raise ProjectionError(f"{name} must be positive and finite", **{name: val})
        if alpha0_rate not in ("analytic", "finite_difference"):
            raise ValueError(f"alpha0_rate must be 'analytic' or 'finite_difference', got {alpha0_rate!r}")
        plain_schedule = type(alpha0) is Alpha0Schedule  # the C pipeline implements exactly this class
        if backend is None:
            backend = "c" if function is None and plain_schedule else "python"
        if backend not in ("c", "python"):
            raise ValueError(f"backend must be 'c' or 'python', got {backend!r}")
        if backend == "c" and (function is not None or not plain_schedule):
            raise ValueError("backend 'c' runs the compiled seg2d with an Alpha0Schedule; an injected "
                             "function or another alpha0 schedule needs backend='python'")
        lib = None
        if function is None:
            lib = _library()
            if n_max is not None and n_max != lib.n_max:
                raise GeneratedCodeStale("the library was generated for another n_max; run "
                                         "`python -m codegen --n-max N && make build`", n_max=n_max,
                                         library_n_max=lib.n_max)
            n_max = lib.n_max
        if n_max is None:
            raise GeometryError("n_max is required when a function is passed explicitly")
        self.shape_a = as_ccw(check_polygon(shape_a, name="shape_a"), name="shape_a")
        self.shape_b = as_ccw(check_polygon(shape_b, name="shape_b"), name="shape_b")
        self.alpha0 = alpha0
        self.v_floor = float(v_floor)
        self.smoothing = float(smoothing)
        self.alpha0_rate = alpha0_rate
        self.fd_step = float(fd_step)
        self.record_timings = record_timings
        self.backend: Backend = backend
        self.n_max = int(n_max)
        self._za = self.shape_a.view(np.complex128).ravel().copy()  # body-frame vertices as x + iy
        self._zb = self.shape_b.view(np.complex128).ravel().copy()
        self._na = self.shape_a.shape[0]
        # (n_max, 2) row-major ravel = the (2, n_max) input in column-major order.
        self._va = pad_vertices(self.shape_a, n_max).ravel()
        self._vb = pad_vertices(self.shape_b, n_max).ravel()
        self._ma = (np.arange(n_max) < self.shape_a.shape[0]).astype(float)  # 1 real vertex, 0 padding
        self._mb = (np.arange(n_max) < self.shape_b.shape[0]).astype(float)
        self._eps = np.array([self.smoothing])
        self._fn: SegFunction | None = None
        self._buffers: list[Array] | None = None
        self._pipeline: Any = None
        if backend == "c":
            self._bind_pipeline(lib)
        else:
            self._use_function(function if function is not None else _seg2d_function(lib))

    # --- set-up ------------------------------------------------------------------------------------------
    def _use_function(self, function: SegFunction) -> None:
        """The seg2d of the Python pipeline; a library GeneratedFunction gets its constants written once."""
        self._fn = function
        if hasattr(function, "call_buffers") and hasattr(function, "inputs"):
            bufs = function.inputs
            sizes = [b.size for b in bufs]
            k = self.n_max
            if sizes != [2 * k, k, 2, 1, 2, 2 * k, k, 2, 1, 2, 1]:
                raise GeneratedCodeStale(
                    "seg2d signature differs from this runtime's; run `make generate && make build`",
                    input_sizes=sizes, n_max=k,
                )
            for i, const in ((0, self._va), (1, self._ma), (5, self._vb), (6, self._mb), (10, self._eps)):
                bufs[i][:] = const
            self._buffers = bufs

    def _bind_pipeline(self, lib: Any) -> None:
        """The C pipeline: its function, struct (size-checked against the library) and buffers."""
        fn = lib.driver("dp2d_call")  # typed by native/signatures.py; GeneratedCodeStale if absent
        _Dp2dArgs = lib.contract.struct("dp2d_args")  # layout checked against the library at load
        self._x = np.zeros(12)  # p_A, θ_A, v_A, ω_A, p_B, θ_B, v_B, ω_B (dp2d.h)
        self._out = np.zeros(_OUT_SIZE)
        self._out_head, self._out_grad = self._out[:6], self._out[_OUT_GRAD:]  # h … active; both gradients
        sched = self.alpha0
        a = _Dp2dArgs()
        a.va, a.vb, a.ma, a.mb = (self._va.ctypes.data, self._vb.ctypes.data, self._ma.ctypes.data,
                                  self._mb.ctypes.data)
        a.state, a.out = self._x.ctypes.data, self._out.ctypes.data
        a.v_floor, a.eps, a.fd_step = self.v_floor, self.smoothing, self.fd_step
        a.tau, a.delta = float(sched.tau), float(sched.delta)
        a.alpha0_const = 0.0 if sched.constant is None else float(sched.constant)
        a.na, a.nb = self.shape_a.shape[0], self.shape_b.shape[0]
        a.alpha0_mode = 0 if sched.constant is None else 1
        a.rate_mode = 0 if self.alpha0_rate == "analytic" else 1
        a.grad_mode = 1 if self.always_gradients else 0
        self._args = a  # keeps the struct (and through self, the buffers) alive
        self._pipeline = fn
        self._args_ptr = C.addressof(a)

    # --- evaluation --------------------------------------------------------------------------------------
    def distance(
        self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
    ) -> DistanceResult:
        """Exact d_min and witness points of the two polygons at the given poses (eq. 37; NumPy)."""
        # Complex form w = p + e^{iθ} v of world_vertices(), both polygons in one array for stacked_distance.
        za = self._za * complex(math.cos(heading_a), math.sin(heading_a)) + complex(pos_a[0], pos_a[1])
        zb = self._zb * complex(math.cos(heading_b), math.sin(heading_b)) + complex(pos_b[0], pos_b[1])
        return stacked_distance(np.concatenate((za, zb)), self._na)

    def evaluate(
        self,
        pos_a: ArrayLike,
        heading_a: float,
        vel_a: ArrayLike,
        pos_b: ArrayLike,
        heading_b: float,
        vel_b: ArrayLike,
        *,
        heading_rate_a: float = 0.0,
        heading_rate_b: float = 0.0,
    ) -> CbfEvaluation:
        """Evaluate h, α, α0, α̇0, d_min, the trigger and ∂α/∂(p, θ, v) of both bodies.

        Positions [m], headings [rad], velocities [m/s] and heading rates [rad/s] in W (module docstring).
        The heading rates enter only α̇0; leaving them 0 is exact for non-rotating bodies. For a body whose
        heading rate is a control input, pass the current (previous or nominal) command: eq. 38 in the
        paper uses the same past information.

        Raises
        ------
        NonFiniteInputError
            Any input is NaN or inf.
        ProjectionError
            The generated seg2d failed or returned a non-finite α.
        """
        if self._pipeline is None:
            return self.evaluate_reference(pos_a, heading_a, vel_a, pos_b, heading_b, vel_b,
                                           heading_rate_a=heading_rate_a, heading_rate_b=heading_rate_b)
        timed = self.record_timings
        t0 = time.perf_counter() if timed else 0.0
        self._x[:] = (pos_a[0], pos_a[1], heading_a, vel_a[0], vel_a[1], heading_rate_a,
                      pos_b[0], pos_b[1], heading_b, vel_b[0], vel_b[1], heading_rate_b)  # dp2d.h layout
        t1 = time.perf_counter() if timed else 0.0
        st = self._pipeline(self._args_ptr)
        t2 = time.perf_counter() if timed else 0.0
        if st:
            self._raise(st)
        h, alpha, alpha0, alpha0_dot, d_min, active = self._out_head.tolist()
        g = self._out_grad.copy()  # zero when inactive unless gradients="always" (the C pipeline clears it)
        timings = {"c_us": 1e6 * (t2 - t1), "total_us": 1e6 * (time.perf_counter() - t0)} if timed else {}
        # fast_record: three records per obstacle and step, every field given here (runtime.barriers.barrier).
        return fast_record(CbfEvaluation, {
            "h": h, "alpha": alpha, "alpha0": alpha0, "alpha0_dot": alpha0_dot, "d_min": d_min,
            "active": active != 0.0,
            "grad_a": _gradient_view(g, 0), "grad_b": _gradient_view(g, 5), "timings": timings,
        })

    def evaluate_reference(
        self,
        pos_a: ArrayLike,
        heading_a: float,
        vel_a: ArrayLike,
        pos_b: ArrayLike,
        heading_b: float,
        vel_b: ArrayLike,
        *,
        heading_rate_a: float = 0.0,
        heading_rate_b: float = 0.0,
    ) -> CbfEvaluation:
        """:meth:`evaluate` through the Python pipeline (NumPy d_min, seg2d called from Python).

        The reference the C pipeline is tested against; on a ``backend="c"`` instance it loads the compiled
        seg2d on first use.
        """
        if self._fn is None:
            self._use_function(_seg2d_function(_library()))
        pax, pay, pbx, pby = float(pos_a[0]), float(pos_a[1]), float(pos_b[0]), float(pos_b[1])
        vax, vay, vbx, vby = float(vel_a[0]), float(vel_a[1]), float(vel_b[0]), float(vel_b[1])
        tha, thb = float(heading_a), float(heading_b)
        wa, wb = float(heading_rate_a), float(heading_rate_b)
        if not math.isfinite(pax + pay + pbx + pby + vax + vay + vbx + vby + tha + thb + wa + wb):
            self._raise_nonfinite((pax, pay, tha, vax, vay, wa, pbx, pby, thb, vbx, vby, wb))
        xrx, xry = pbx - pax, pby - pay
        vrx, vry = vbx - vax, vby - vay
        speed = math.hypot(vrx, vry)
        active = xrx * vrx + xry * vry <= 0.0 and speed >= self.v_floor  # eqs. 36, 42 + floor

        t0 = time.perf_counter()
        pa, pb = np.array((pax, pay)), np.array((pbx, pby))
        res = self.distance(pa, tha, pb, thb)
        d_min = res.distance
        alpha0 = self.alpha0.value(d_min)
        if self.alpha0_rate == "analytic":
            d_dot = distance_rate(res, pa, (vax, vay), wa, pb, (vbx, vby), wb)
            alpha0_dot = self.alpha0.rate(d_min, d_dot)
        else:
            dt = self.fd_step
            nxt = self.distance(pa + dt * np.array((vax, vay)), tha + dt * wa,
                                pb + dt * np.array((vbx, vby)), thb + dt * wb)  # fmt: skip
            alpha0_dot = self.alpha0.rate_finite_difference(d_min, nxt.distance, dt)
        t1 = time.perf_counter()

        if speed < self.v_floor:  # α is scale-invariant in v_rel: evaluate along a unit direction instead
            vax, vay = 0.0, 0.0
            vbx, vby = _fallback_direction(vrx, vry, speed, xrx, xry)
        alpha, ga, gb = self._seg2d(pax, pay, tha, vax, vay, pbx, pby, thb, vbx, vby)
        t2 = time.perf_counter()
        if not math.isfinite(alpha):
            raise ProjectionError("generated seg2d returned a non-finite alpha", alpha=alpha, speed=speed)

        if active or (self.always_gradients and speed >= self.v_floor):
            grad_a, grad_b = _body_gradient(ga), _body_gradient(gb)
        else:
            grad_a, grad_b = _zero_gradient(), _zero_gradient()
        timings = {"distance_us": 1e6 * (t1 - t0), "seg2d_us": 1e6 * (t2 - t1)} if self.record_timings else {}
        return CbfEvaluation(
            h=alpha - alpha0,
            alpha=alpha,
            alpha0=alpha0,
            alpha0_dot=alpha0_dot,
            d_min=d_min,
            active=active,
            grad_a=grad_a,
            grad_b=grad_b,
            timings=timings,
        )

    def _seg2d(
        self, pax: float, pay: float, tha: float, vax: float, vay: float,
        pbx: float, pby: float, thb: float, vbx: float, vby: float,
    ) -> tuple[float, Array, Array]:  # fmt: skip
        """α, ∂α/∂x_A, ∂α/∂x_B from the seg2d function (library buffers are reused: copy to keep)."""
        bufs = self._buffers
        fn: Any = self._fn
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
        return float(out[0][0]), out[1], out[2]

    # --- errors ------------------------------------------------------------------------------------------
    def _raise(self, status: int) -> None:
        """Turn a nonzero status of ``dp2d_call`` (codegen/csrc/dp2d.h) into the matching error."""
        if status == _STATUS_NONFINITE:
            self._raise_nonfinite(tuple(self._x.tolist()[:12]))
        ctx: dict[str, Any] = {"status": status}
        if status == _STATUS_ALPHA:
            ctx.update(alpha=float(self._out[1]), speed=float(self._out[7]))
        elif status != _STATUS_SEG2D:
            ctx.update(n_vertices_a=self.shape_a.shape[0], n_vertices_b=self.shape_b.shape[0])
        raise _CONTRACT.error(status, **ctx)  # the error class and message of codegen/contract.py

    @staticmethod
    def _raise_nonfinite(x: tuple[float, ...]) -> None:
        pax, pay, tha, vax, vay, wa, pbx, pby, thb, vbx, vby, wb = x
        raise NonFiniteInputError(
            "CBF state holds NaN or inf",
            pos_a=(pax, pay), heading_a=tha, vel_a=(vax, vay), heading_rate_a=wa,
            pos_b=(pbx, pby), heading_b=thb, vel_b=(vbx, vby), heading_rate_b=wb,
        )  # fmt: skip


def _fallback_direction(vrx: float, vry: float, speed: float, xrx: float, xry: float) -> tuple[float, float]:
    """Unit stand-in for v_rel below the floor: v_rel/|v_rel|, else −x_rel/|x_rel|, else world x."""
    if speed > 0.0:
        return vrx / speed, vry / speed
    dist = math.hypot(xrx, xry)
    if dist > 0.0:
        return -xrx / dist, -xry / dist
    return 1.0, 0.0


def _body_gradient(g: Array) -> BodyGradient:
    g = np.array(g, dtype=float).ravel()  # copy: the library reuses its output buffers
    return BodyGradient(position=g[0:2], orientation=g[2:3], velocity=g[3:5])


def _gradient_view(g: Array, i: int) -> BodyGradient:
    """BodyGradient of views into g[i : i + 5] = ∂α/∂(p, θ, v) (STATE_LAYOUT of codegen/projection2d.py)."""
    return fast_record(BodyGradient, {"position": g[i:i + 2], "orientation": g[i + 2:i + 3],
                                      "velocity": g[i + 3:i + 5]})


def _zero_gradient() -> BodyGradient:
    return BodyGradient(position=np.zeros(2), orientation=np.zeros(1), velocity=np.zeros(2))


def _library() -> Any:
    """The checked compiled library (lazy import: the class is usable with an injected function)."""
    from runtime.native.library import load_library

    return load_library()


def _seg2d_function(lib: Any) -> SegFunction:
    """The compiled ``<model>_seg2d`` (its own buffers)."""
    return lib.function(f"{lib.model}_{FUNCTION_NAME}")
