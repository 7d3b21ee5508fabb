"""2D directional projection CBF h = α − α0 for two rigid convex polygons (paper eqs. 33, 36–38, 42).

Conventions (world frame W, SI units): body A is controlled, B is the obstacle. A body's state is its
position p (the body-frame origin, the centroid for the paper's rectangles) [m], heading θ [rad] (world
vertex w = p + R(θ) v for body-frame vertex v) and the world velocity v of p [m/s]; its heading rate ω
[rad/s] is needed only for α̇0. x_rel = p_B − p_A and v_rel = v_B − v_A (eq. 33). The speed floor, the
trigger, timings, gradients="always" and thread safety follow :mod:`runtime.barriers.base`.

Kernel and distance oracle: one call of the hand-written driver ``<model>_dp2d_call``
(``codegen/csrc/dp2d.c``) on a preallocated struct does the whole evaluation — world vertices, the exact
polygon distance d_min with witness points (the oracle of eq. 37), α0, α̇0, the trigger, and α with
∂α/∂(p, θ, v) of both bodies from the generated ``<model>_seg2d`` (eq. 42; :mod:`codegen.projection2d`).
Python copies the state in and builds the record. The NumPy reference of the same definitions, which the
C pipeline is tested against, is :mod:`runtime.barriers.reference2d`.

Documented choices
------------------
* Smoothing: d in eq. 42 is sqrt(Δc² + ε²) − ε with ε = ``smoothing`` [m] (default 1 mm; conservative:
  α − 2ε/(L_A + L_B) ≤ α_ε ≤ α, so α_ε > 1 still proves the bodies disjoint).
* α̇0 (analytic) is −τ e^{−τ d_min} ḋ_min with ḋ_min from the rigid-body velocities v + ω·perp(w − p) of the
  witness points; ``alpha0_rate="finite_difference"`` is eq. 38 over ``fd_step`` seconds along the same
  constant-velocity, constant-heading-rate motion. α̇0 is a number fed into L_f h: when A's heading rate is
  itself a control input (the unicycle's u1), pass the current command estimate, or (a departure from
  eq. 40, ``couple_heading_rate=True``, analytic rate only) let the record carry ∂α̇0/∂ω_A =
  τ e^{−τ d_min} ⟨n, perp(w_A − p_A)⟩ / d_min (n = w_B − w_A), so that the Lie derivatives use α̇0 at the
  commanded heading rate instead of the one passed (:func:`runtime.barriers.barrier.lie_derivatives`).
"""

from __future__ import annotations

import ctypes as C
import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from runtime.barriers.abi import DP2D_OUT_GRAD, DP2D_OUT_SIZE, DP2D_OUT_SPEED, DP2D_OUT_WITNESS, Dp2dArgs
from runtime.barriers.barrier import Alpha0Schedule, CbfEvaluation
from runtime.barriers.base import ProjectionBarrier
from runtime.barriers.native import NativeDriver
from runtime.barriers.options import DEFAULT_FD_STEP, DEFAULT_V_FLOOR, BarrierOptions, positive
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.geometry.distance2d import DistanceResult, stacked_distance
from runtime.geometry.polygon import check_polygon
from runtime.geometry.polygon2d import as_ccw, pad_vertices
from runtime.native.artifacts import library_arg
from runtime.solver.inputs import real_array

DEFAULT_SMOOTHING = 1.0e-3  # m
#: The dp2d state (dp2d.h): 12 C doubles, written through ctypes (each entry converted by PyFloat_AsDouble).
_State = C.c_double * 12
#: Per-call buffers: (state, struct address, out head, out gradients, out, state as NumPy, struct).
_Slot = tuple[Any, int, Any, Any, Any, Any, Any]


class DirectionalProjectionCbf2D(ProjectionBarrier):
    """h = α − α0 for a controlled polygon A and an obstacle polygon B (eqs. 36, 37, 42).

    Parameters
    ----------
    shape_a, shape_b : (N, 2) array-like
        Convex body-frame vertices [m] (either winding; stored CCW), 3 ≤ N ≤ the library's n_max.
    alpha0 : Alpha0Schedule
        α0 = exp(−τ d_min) + δ (eq. 37) or a constant.
    v_floor : float
        Speed floor [m/s] of the trigger (:mod:`runtime.barriers.base`).
    smoothing : float
        ε [m] > 0 of the smoothed centre distance in eq. 42.
    alpha0_rate, fd_step, gradients, record_timings
        The shared options (:class:`runtime.barriers.options.BarrierOptions`); ``fd_step`` in seconds.
    couple_heading_rate : bool
        Report ∂α̇0/∂ω_A in the record (module docstring; needs ``alpha0_rate="analytic"``). Default
        False: α̇0 at the heading rate passed, as in eq. 40.
    library : Library, optional
        Defaults to :func:`runtime.native.library.load_library`.
    """

    OPTIONS = (*ProjectionBarrier.OPTIONS, "smoothing", "couple_heading_rate", "library")

    def __init__(
        self,
        shape_a: ArrayLike,
        shape_b: ArrayLike,
        alpha0: Alpha0Schedule,
        v_floor: float = DEFAULT_V_FLOOR,
        *,
        smoothing: float = DEFAULT_SMOOTHING,
        alpha0_rate: str = "analytic",
        fd_step: float = DEFAULT_FD_STEP,
        record_timings: bool = False,
        gradients: str = "when_active",
        couple_heading_rate: bool = False,
        library: Any = None,
    ) -> None:
        opts = BarrierOptions.checked(v_floor, alpha0_rate, fd_step, gradients, record_timings)
        super().__init__(alpha0, opts, dim=2)
        self.smoothing = positive("smoothing", smoothing)
        if type(couple_heading_rate) is not bool:
            raise InvalidParameterError("couple_heading_rate must be True or False",
                                        couple_heading_rate=couple_heading_rate)
        if couple_heading_rate and self.alpha0_rate != "analytic":
            raise InvalidParameterError("couple_heading_rate needs alpha0_rate='analytic' (eq. 38 is not "
                                        "affine in the heading rate)", alpha0_rate=self.alpha0_rate)
        self.couple_heading_rate = couple_heading_rate
        self._couple = couple_heading_rate and alpha0.constant is None and float(alpha0.tau) != 0.0
        lib = library_arg(library)
        self.n_max = int(lib.n_max)
        # real_array first: strings, ragged, complex or object input get a GeometryError naming the shape
        self.shape_a = as_ccw(check_polygon(real_array(shape_a, "shape_a"), name="shape_a"), name="shape_a")
        self.shape_b = as_ccw(check_polygon(real_array(shape_b, "shape_b"), name="shape_b"), name="shape_b")
        self._za = self.shape_a.view(np.complex128).ravel().copy()  # body-frame vertices as x + iy
        self._zb = self.shape_b.view(np.complex128).ravel().copy()
        self._na = self.shape_a.shape[0]
        self._bind(lib)

    def _bind(self, lib: Any) -> None:
        """The driver, its struct and the buffers it points to (kept alive by self)."""
        self._driver = NativeDriver(lib, "dp2d", Dp2dArgs)
        k = self.n_max
        self._va = pad_vertices(self.shape_a, k).ravel()  # (n_max, 2) row-major = (2, n_max) column-major
        self._vb = pad_vertices(self.shape_b, k).ravel()
        self._ma = (np.arange(k) < self.shape_a.shape[0]).astype(float)  # 1 real vertex, 0 padding
        self._mb = (np.arange(k) < self.shape_b.shape[0]).astype(float)
        self._cfn, self._cptr = self._driver.bound_call()  # the per-call path calls ctypes directly
        sched, a = self.alpha0, self._driver.args
        a.va, a.vb, a.ma, a.mb = (
            self._va.ctypes.data,
            self._vb.ctypes.data,
            self._ma.ctypes.data,
            self._mb.ctypes.data,
        )
        a.v_floor, a.eps, a.fd_step = self.v_floor, self.smoothing, self.fd_step
        a.tau, a.delta = float(sched.tau), float(sched.delta)
        a.alpha0_const = 0.0 if sched.constant is None else float(sched.constant)
        a.na, a.nb = self.shape_a.shape[0], self.shape_b.shape[0]
        a.alpha0_mode = 0 if sched.constant is None else 1
        a.rate_mode = 0 if self.alpha0_rate == "analytic" else 1
        a.grad_mode = 1 if self.always_gradients else 0
        # The first buffer set uses the driver's own struct (``_args``, ``_x``, ``_out``); a call that finds
        # the pool empty (another thread is inside evaluate) gets a set of its own (``_buffers``).
        first = self._buffers(a)
        self._xc, self._x, self._out = first[0], first[5], first[4]
        self._pool = [first]

    def _buffers(self, args: Any | None = None) -> _Slot:
        """One set of per-call buffers: the state (ctypes array; ``x``, its NumPy view), the outputs and a
        dp2d struct pointing at them (a copy of ``_args`` unless ``args`` is given)."""
        a = type(self._args).from_buffer_copy(self._args) if args is None else args
        xc = _State()
        x = np.ctypeslib.as_array(xc)
        out = np.zeros(DP2D_OUT_SIZE)
        a.state, a.out = x.ctypes.data, out.ctypes.data
        # h … active, overlap, |v_rel| (contract order: one tolist per call); both gradients
        return xc, C.addressof(a), out[:DP2D_OUT_SPEED + 1], out[DP2D_OUT_GRAD:], out, x, a

    @property
    def _args(self) -> Any:  # the manifest-built dp2d_args (abi.Dp2dArgs)
        return self._driver.args

    def distance(
        self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
    ) -> DistanceResult:
        """Exact d_min and witness points of the two polygons at the given poses (eq. 37; NumPy)."""
        return pose_distance(self._za, self._zb, pos_a, heading_a, pos_b, heading_b)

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

        Positions (2,) [m], headings [rad], velocities (2,) [m/s] and heading rates [rad/s] in W (module
        docstring). The heading rates enter only α̇0; leaving them 0 is exact for non-rotating bodies.

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 2-vector, or a heading or rate is not a real number.
        NonFiniteInputError
            Any input is NaN or inf, or v_B − v_A overflows.
        ProjectionError
            The generated seg2d failed or returned a non-finite α.
        """
        timed = self.record_timings
        pool = self._pool
        try:  # list.pop is atomic: no lock (~1 µs per step and obstacle in Simulation 1), no waiting either
            slot = pool.pop()
        except IndexError:  # another thread is inside evaluate
            slot = self._buffers()
        try:
            xc, ptr, head, grad, _, _, _ = slot
            t0 = time.perf_counter() if timed else 0.0
            try:
                pa: Any = pos_a
                va: Any = vel_a
                pb: Any = pos_b
                vb: Any = vel_b
                if len(pa) != 2 or len(va) != 2 or len(pb) != 2 or len(vb) != 2:
                    raise ValueError("not 2-vectors")
                # The ctypes copy converts each entry with PyFloat_AsDouble: a string, bytes, None or a
                # sequence raises TypeError (a NumPy copy would parse "1.5" as a number), NumPy scalars,
                # 0-d arrays and ints convert as NumPy would. The values are bit-identical either way.
                xc[:] = (pa[0], pa[1], heading_a, va[0], va[1], heading_rate_a,  # dp2d.h layout
                         pb[0], pb[1], heading_b, vb[0], vb[1], heading_rate_b)  # fmt: skip
            except (TypeError, ValueError, IndexError):
                raise _state_error(
                    pos_a, heading_a, vel_a, pos_b, heading_b, vel_b, heading_rate_a, heading_rate_b
                ) from None
            t1 = time.perf_counter() if timed else 0.0
            st = self._cfn(ptr)
            t2 = time.perf_counter() if timed else 0.0
            if st:
                raise self._driver.error(st, **self._context(slot))
            _, alpha, alpha0, alpha0_dot, d_min, active, _, speed = head.tolist()
            g = grad.copy()  # zero when inactive unless gradients="always" (the C pipeline clears it)
            coupled = self._couple and d_min > 0.0
            sens = self._rate_sensitivity(slot, d_min) if coupled else 0.0
        finally:
            pool.append(slot)
        if not math.isfinite(alpha0 + alpha0_dot + d_min):  # e.g. ḋ_min overflows at ~1e300 m
            raise NonFiniteInputError("the state is too large: d_min, alpha0 or its rate is not finite",
                                      d_min=d_min, alpha0=alpha0, alpha0_dot=alpha0_dot)
        timings = {"c": t2 - t1, "total": time.perf_counter() - t0} if timed else {}
        if speed < self.v_floor:
            ev = self._below_floor(alpha0, alpha0_dot, d_min, timings)
        else:
            ev = self._record(alpha, alpha0, alpha0_dot, d_min, active != 0.0, g, timings)
        if coupled:
            ev.__dict__.update(alpha0_dot_omega_a=sens, omega_a=float(heading_rate_a))
        return ev

    def _rate_sensitivity(self, slot: _Slot, d_min: float) -> float:
        """∂α̇0/∂ω_A from the witness points of the call that just ran on ``slot`` (module docstring)."""
        out, x = slot[4], slot[5]
        wax, way, wbx, wby = out[DP2D_OUT_WITNESS:DP2D_OUT_WITNESS + 4].tolist()
        ax, ay = wax - float(x[0]), way - float(x[1])
        nx, ny = wbx - wax, wby - way
        tau = float(self.alpha0.tau)
        return float(-tau * math.exp(-tau * d_min) * (nx * ay - ny * ax) / d_min)

    def _context(self, slot: _Slot) -> dict[str, Any]:
        """The state and set-up of the call that failed on ``slot``, for the error."""
        out = slot[4]
        x = slot[5].tolist()
        return {
            "pos_a": (x[0], x[1]),
            "heading_a": x[2],
            "vel_a": (x[3], x[4]),
            "heading_rate_a": x[5],
            "pos_b": (x[6], x[7]),
            "heading_b": x[8],
            "vel_b": (x[9], x[10]),
            "heading_rate_b": x[11],
            "alpha": float(out[1]),
            "speed": float(out[DP2D_OUT_SPEED]),
            "n_vertices_a": self.shape_a.shape[0],
            "n_vertices_b": self.shape_b.shape[0],
        }


def pose_distance(
    za: Any, zb: Any, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
) -> DistanceResult:
    """d_min and witness points of body-frame polygons ``za``, ``zb`` (vertices as x + iy) at two poses."""
    pa, pb = _point("pos_a", pos_a), _point("pos_b", pos_b)
    wa = za * complex(math.cos(heading_a), math.sin(heading_a)) + complex(*pa)  # w = p + e^{iθ} v
    wb = zb * complex(math.cos(heading_b), math.sin(heading_b)) + complex(*pb)
    return stacked_distance(np.concatenate((wa, wb)), za.shape[0])


def _point(name: str, p: Any) -> tuple[float, float]:
    """A 2-vector as two floats (InvalidParameterError naming ``name`` otherwise)."""
    try:
        raw = np.asarray(p)
        arr = raw.astype(float) if raw.dtype.kind in "fiu" else np.zeros(0)  # no strings parsed as numbers
    except (TypeError, ValueError):  # ragged
        arr = np.zeros(0)
    if arr.shape != (2,):
        raise InvalidParameterError(f"{name} must be a 2-vector", **{name: p, "shape": arr.shape})
    return float(arr[0]), float(arr[1])


def _scalar(name: str, v: Any) -> float:
    """A real scalar (0-d arrays included) as a float (InvalidParameterError naming ``name`` otherwise)."""
    if isinstance(v, (bool, str, bytes)) or getattr(v, "shape", ()) != () or isinstance(v, complex):
        raise InvalidParameterError(f"{name} must be a real number (not an array)", **{name: v})
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a real number", **{name: v}) from None


def _state_error(
    pos_a: Any, heading_a: Any, vel_a: Any, pos_b: Any, heading_b: Any, vel_b: Any, rate_a: Any, rate_b: Any
) -> Exception:
    """The typed error for a state that does not fit the (p, θ, v, ω) layout (slow path only)."""
    try:
        for name, p in (("pos_a", pos_a), ("vel_a", vel_a), ("pos_b", pos_b), ("vel_b", vel_b)):
            _point(name, p)
        for name, v in (
            ("heading_a", heading_a),
            ("heading_b", heading_b),
            ("heading_rate_a", rate_a),
            ("heading_rate_b", rate_b),
        ):
            _scalar(name, v)
    except (InvalidParameterError, TypeError, ValueError) as err:
        return err if isinstance(err, InvalidParameterError) else InvalidParameterError(str(err))
    return InvalidParameterError("CBF state does not fit (p, θ, v, ω) of both bodies")


def _library() -> Any:
    """The checked compiled library (lazy import)."""
    from runtime.native.library import load_library

    return load_library()
