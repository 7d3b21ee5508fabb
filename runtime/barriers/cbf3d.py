"""3D directional projection CBF h = α* − α0 (paper eqs. 33–38, 46) for two convex polyhedra.

One evaluation:

1. d_min, witness points and α0 = exp(−τ d_min) + δ (eq. 37) by GJK (:mod:`runtime.geometry.distance3d`); α̇0
   analytic from the witness points or by the forward difference of eq. 38.
2. One C call (``<model>_dp3d_call``, ``codegen/csrc/dp3d.c``): both vertex sets projected along
   v_rel = v_B − v_A (eqs. 33–35, generated from ``codegen/projection3d.py``), their 2D hulls
   (``hull2d.c``), α* of the LSE-padded hulls (eq. 32, the generated solver) and the chain rule
   dα*/d(state) = Σ_k (∂α*/∂p'_k)(∂p'_k/∂state) over the hull vertices (eqs. 11, 46).

Activity (eq. 36): the barrier is imposed iff ⟨x_rel, v_rel⟩ ≤ 0 (B approaching A) and |v_rel| ≥ v_floor.
- Below the floor the projection direction is undefined: no C call is made, α* = h = +inf (no constraint),
  the gradients are zero and ``active`` is False. Nothing reaching a QP is NaN.
- The velocity gradient scales as 1/|v_rel| (α* depends on v only through its direction, so
  ∂α*/∂v ⟂ v_rel with |∂α*/∂v| = |∂α*/∂u|/|v_rel|); the floor bounds it by |∂α*/∂u|/v_floor.
- Above the floor but with ⟨x_rel, v_rel⟩ > 0, α* and h are computed (for monitoring) but the gradients
  are zero and ``active`` is False.

Hull choice is piecewise constant: the gradients are those of α* with the current hull vertex sets held
fixed (exact between hull switches, one-sided at a switch, where α* can jump by at most ln(N)/κ; see
:mod:`runtime.geometry.hull`). The projection frame's branch switch (u_z = −1/2) does not affect α* or its
gradient
(in-plane rotation invariance, :mod:`runtime.geometry.rotation`).

Head-on approach: when the projected centroids (nearly) coincide (v_rel ∥ x_rel for centrally symmetric
bodies) the assumption c_A ≠ c_B of Lemma 2 fails; α* is then at most ln(N)/κ (the LSE value at the common
centre, so h < 0: deep in the unsafe set), λ sits at its bound and the solver takes its dual fallback
(~50 Newton iterations, ~100 µs). Results stay finite; the next solve starts cold.

Conventions: W frame, SI units, poses (r, ᵂR_body) with r the body centroid (:class:`ConvexPolytope`
frames), ω a world-frame rotation perturbation R ← exp([ω]×) R (see :mod:`runtime.barriers.barrier`).
"""

from __future__ import annotations

import ctypes as C
import math
import time
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.barriers.barrier import Alpha0Schedule, BodyGradient, CbfEvaluation
from runtime.errors import (
    GeneratedCodeStale,
    InvalidParameterError,
    NonFiniteInputError,
    TooManyVerticesError,
)
from runtime.geometry.distance3d import PairDistance
from runtime.geometry.hull import DEFAULT_REL_TOL
from runtime.geometry.polytope import ConvexPolytope
from runtime.native.contract import current
from runtime.native.library import Library, load_library

Array = NDArray[np.float64]

#: Default speed floor [m/s] below which the projection direction is treated as undefined.
V_FLOOR = 1e-2

_CONTRACT = current()  # status codes and flag bits of codegen/contract.py, via the manifest
_FLAG_NO_WARM = _CONTRACT.flags["DUAL_FALLBACK"] | _CONTRACT.flags["BOUNDARY"]
_TOO_MANY = _CONTRACT.status["DP3D_HULL_TOO_MANY"]


class DirectionalProjectionCbf3D:
    """Directional projection CBF between a controlled polyhedron A and an obstacle B (eq. 36).

    Parameters
    ----------
    shape_a, shape_b : ConvexPolytope
        Bodies in their centroid frames, at most ``k_max`` vertices each (generation-time option).
    kappa : float
        LSE sharpness κ of eq. 23 (> 0).
    alpha0 : Alpha0Schedule
        α0 schedule (eq. 37, or constant).
    v_floor : float
        Speed floor [m/s] for the projection direction (module docstring).
    alpha0_rate : "analytic" or "finite_difference"
        How α̇0 is obtained: witness-point velocities (default) or eq. 38 with step ``fd_dt`` [s].
    fd_dt : float
        Step Δ of eq. 38 [s].
    max_iter, tol : int, float
        α* solver iteration cap and scaled KKT tolerance.
    hull_tol : float
        Relative tolerance of the 2D hull (:mod:`runtime.geometry.hull`).
    warm_start : bool
        Start each α* solve from the previous solution (z in plane coordinates, λ).
    record_timings : bool
        Fill ``CbfEvaluation.timings`` with wall times [s]: ``c`` (input copies and the C pipeline call),
        ``gjk`` (coal distance, α0 and α̇0) and ``total`` (including building the records).
    library : Library, optional
        Defaults to :func:`runtime.native.library.load_library`.
    gradients : {"when_active", "always"}
        ``"always"`` returns the analytic gradients whenever |v_rel| ≥ ``v_floor``, also where the eq. 36
        trigger is off, for callers that impose the constraint by a rule of their own (e.g. a latch on a
        shrinking distance, as Simulation 2 does); ``active`` still reports eq. 36.

    Notes
    -----
    Not thread-safe: buffers are preallocated and reused (one instance per thread).
    """

    def __init__(
        self,
        shape_a: ConvexPolytope,
        shape_b: ConvexPolytope,
        kappa: float,
        alpha0: Alpha0Schedule,
        v_floor: float = V_FLOOR,
        alpha0_rate: Literal["analytic", "finite_difference"] = "analytic",
        fd_dt: float = 1e-4,
        max_iter: int = 50,
        tol: float = 1e-11,
        hull_tol: float = DEFAULT_REL_TOL,
        warm_start: bool = True,
        record_timings: bool = False,
        library: Library | None = None,
        gradients: Literal["when_active", "always"] = "when_active",
    ) -> None:
        if not (kappa > 0 and math.isfinite(kappa)):
            raise InvalidParameterError("kappa must be positive and finite", kappa=kappa)
        if not (v_floor > 0 and math.isfinite(v_floor)):
            raise InvalidParameterError("v_floor must be positive and finite", v_floor=v_floor)
        if alpha0_rate not in ("analytic", "finite_difference"):
            raise InvalidParameterError("alpha0_rate must be 'analytic' or 'finite_difference'",
                                        alpha0_rate=alpha0_rate)
        if not (fd_dt > 0 and math.isfinite(fd_dt)):
            raise InvalidParameterError("fd_dt must be positive and finite", fd_dt=fd_dt)
        if gradients not in ("when_active", "always"):
            raise InvalidParameterError("gradients must be 'when_active' or 'always'", gradients=gradients)
        # "always": analytic gradients whenever |v_rel| ≥ v_floor, also where eq. 36 is off (for callers that
        # impose the constraint by a rule of their own, e.g. a latch); ``active`` still reports eq. 36.
        self.always_gradients = gradients == "always"
        self.lib = library or load_library()
        for which, s in (("A", shape_a), ("B", shape_b)):
            if s.n_vertices > self.lib.k_max:
                raise TooManyVerticesError(
                    f"polytope {which} has more vertices than the generated projection supports; "
                    "regenerate with `python -m codegen --k-max K` and rebuild",
                    n_vertices=s.n_vertices, k_max=self.lib.k_max,
                )
        self._fn = _bind_pipeline(self.lib)
        self.shape_a, self.shape_b = shape_a, shape_b
        self.kappa = float(kappa)
        self.alpha0 = alpha0
        self.v_floor = float(v_floor)
        self.alpha0_rate = alpha0_rate
        self.fd_dt = float(fd_dt)
        self.warm_start = bool(warm_start)
        self.record_timings = bool(record_timings)
        self._dist = PairDistance(shape_a, shape_b)
        self._alloc(int(max_iter), float(tol), float(hull_tol))

    def _alloc(self, max_iter: int, tol: float, hull_tol: float) -> None:
        """Preallocated buffers and the argument struct of the C call (one pointer to marshal)."""
        self._qa = np.ascontiguousarray(self.shape_a.vertices, dtype=np.float64)
        self._qb = np.ascontiguousarray(self.shape_b.vertices, dtype=np.float64)
        self._x = np.zeros(27)  # r_a, R_a (row-major), r_b, R_b, v_rel: one buffer, one finiteness check
        self._ra, self._rb, self._v = self._x[0:3], self._x[12:15], self._x[24:27]
        self._rot_a, self._rot_b = self._x[3:12].reshape(3, 3), self._x[15:24].reshape(3, 3)
        self._out = np.zeros(9)
        self._grad = np.zeros(18)
        self._hull_a = np.zeros(self.lib.k_max, dtype=np.int32)
        self._hull_b = np.zeros(self.lib.k_max, dtype=np.int32)
        self._have_warm = False
        a = self.lib.contract.struct("dp3d_args")()  # layout checked against the library at load
        a.qa, a.qb, a.state = self._qa.ctypes.data, self._qb.ctypes.data, self._x.ctypes.data
        a.out, a.hull_a, a.hull_b = self._out.ctypes.data, self._hull_a.ctypes.data, self._hull_b.ctypes.data
        a.kappa, a.tol, a.hull_tol = self.kappa, tol, hull_tol
        a.ka, a.kb, a.max_iter = self._qa.shape[0], self._qb.shape[0], max_iter
        self._args = a
        self._args_ptr = C.addressof(a)
        self._warm_ptr = self._out.ctypes.data + self._out.itemsize  # (z_x, z_y, λ) of the last solve
        self._grad_ptr = self._grad.ctypes.data

    def evaluate(
        self,
        pos_a: ArrayLike, rot_a: ArrayLike, vel_a: ArrayLike,
        pos_b: ArrayLike, rot_b: ArrayLike, vel_b: ArrayLike,
        omega_a: ArrayLike | None = None, omega_b: ArrayLike | None = None,
    ) -> CbfEvaluation:
        """h, α*, α0, α̇0, d_min and the gradients of α* for the given states of A and B.

        Parameters
        ----------
        pos_a, pos_b : (3,) centroid positions in W [m]
        rot_a, rot_b : (3, 3) orientations ᵂR_body (proper rotations; not re-orthonormalised)
        vel_a, vel_b : (3,) centroid velocities in W [m/s]
        omega_a, omega_b : (3,) world-frame angular velocities [rad/s] or None (zero); used by α̇0 only

        Raises
        ------
        NonFiniteInputError, DegeneratePolygonError, TooManyVerticesError, NotConvergedError
        """
        timed = self.record_timings
        t0 = time.perf_counter() if timed else 0.0
        self._ra[:] = pos_a
        self._rot_a[:] = rot_a
        self._rb[:] = pos_b
        self._rot_b[:] = rot_b
        v = self._v
        v[:] = vel_b
        v -= vel_a
        vx, vy, vz = v.tolist()
        moving = math.sqrt(vx * vx + vy * vy + vz * vz) >= self.v_floor  # False for NaN: checked below
        active = False
        if moving:
            # The C pipeline checks every input for NaN/inf first (status −3), before coal sees the poses.
            xa, ya, za = self._ra.tolist()
            xb, yb, zb = self._rb.tolist()
            active = (xb - xa) * vx + (yb - ya) * vy + (zb - za) * vz <= 0.0  # eq. 36 trigger
            args = self._args
            args.warm = self._warm_ptr if self._have_warm else None
            want_grad = active or self.always_gradients
            args.grad = self._grad_ptr if want_grad else None  # inactive: α* for monitoring only
            st = self._fn(self._args_ptr)
            if st != 0:
                self._have_warm = False
                self._raise(st)
        elif not math.isfinite(self._x @ self._x):  # a NaN pose would poison coal's state for later calls
            raise NonFiniteInputError("state holds NaN or inf", state=self._x.tolist())
        t1 = time.perf_counter() if timed else 0.0
        for w in (omega_a, omega_b):
            if w is not None and not math.isfinite((wa := np.asarray(w, dtype=float)) @ wa):
                raise NonFiniteInputError("angular velocity holds NaN or inf", omega_a=omega_a,
                                          omega_b=omega_b)
        d_min, a0, a0dot = self._alpha0(vel_a, vel_b, omega_a, omega_b)
        t2 = time.perf_counter() if timed else 0.0
        if not moving:
            return self._result(math.inf, a0, a0dot, d_min, False, None, t0, t1, t2)
        out = self._out
        if self.warm_start:  # the warm start is out[1:4] = (z, λ) itself (dp3d.h allows the aliasing)
            # A solution on the λ boundary (projected centres (nearly) coincide: head-on approach,
            # α* ≲ ln(N)/κ) or from the dual fallback is a poor Newton start: the next solve starts cold.
            self._have_warm = not (int(out[6]) & _FLAG_NO_WARM)
        return self._result(float(out[0]), a0, a0dot, d_min, active, self._grad if want_grad else None,
                            t0, t1, t2)

    def _alpha0(self, vel_a: ArrayLike, vel_b: ArrayLike, omega_a: ArrayLike | None,
                omega_b: ArrayLike | None) -> tuple[float, float, float]:
        """(d_min [m], α0, α̇0 [1/s]) at the poses in the state buffer (eqs. 37, 38)."""
        ra, rb, rot_a, rot_b = self._ra, self._rb, self._rot_a, self._rot_b
        dist = self._dist.compute(ra, rot_a, rb, rot_b)
        a0 = self.alpha0.value(dist.d_min)
        if self.alpha0_rate == "analytic":
            d_dot = self._dist.rate(dist, self._v, ra, omega_a, rb, omega_b)
            a0dot = self.alpha0.rate(dist.d_min, d_dot)
        else:
            d_now, d_next = self._dist.rate_finite_difference(
                ra, rot_a, vel_a, omega_a, rb, rot_b, vel_b, omega_b, self.fd_dt
            )
            a0dot = self.alpha0.rate_finite_difference(d_now, d_next, self.fd_dt)
        return dist.d_min, float(a0), float(a0dot)

    def _result(self, alpha: float, a0: float, a0dot: float, d_min: float, active: bool,
                grad: Array | None, t0: float, t1: float, t2: float) -> CbfEvaluation:
        g = grad.copy() if grad is not None else np.zeros(18)
        timings: dict[str, float] = {}
        if self.record_timings:
            timings = {"c": t1 - t0, "gjk": t2 - t1, "total": time.perf_counter() - t0}
        return CbfEvaluation(
            h=alpha - a0, alpha=alpha, alpha0=a0, alpha0_dot=a0dot, d_min=d_min, active=active,
            grad_a=BodyGradient(g[0:3], g[3:6], g[6:9]), grad_b=BodyGradient(g[9:12], g[12:15], g[15:18]),
            timings=timings,
        )

    def _raise(self, st: int) -> None:
        """Turn a nonzero status of ``dp3d_call`` (codegen/csrc/dp3d.h) into the matching error."""
        ctx = {"status": st, "n_vertices_a": self._qa.shape[0], "n_vertices_b": self._qb.shape[0]}
        if st > 0:
            ctx.update(reason=_CONTRACT.status_name(st), iterations=int(self._out[4]),
                       residual=float(self._out[5]))
        elif st == _TOO_MANY:
            ctx.update(n_hull_a=int(self._out[7]), n_hull_b=int(self._out[8]), n_max=self.lib.n_max)
        raise _CONTRACT.error(st, "projected hull", **ctx)  # error class and message of codegen/contract.py

    # --- diagnostics ---------------------------------------------------------------------------------------
    @property
    def last_hull_sizes(self) -> tuple[int, int]:
        """Vertex counts (N_A, N_B) of the projected hulls of the last evaluation that reached C."""
        return int(self._out[7]), int(self._out[8])

    def last_hulls(self) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        """Copies of the last hull vertex indices (into each shape's ``vertices``), CCW."""
        na, nb = self.last_hull_sizes
        return self._hull_a[:na].copy(), self._hull_b[:nb].copy()

    @property
    def last_iterations(self) -> int:
        return int(self._out[4])

    def reset_warm_start(self) -> None:
        """Forget the previous solution (next solve starts cold)."""
        self._have_warm = False


def _bind_pipeline(lib: Library) -> C._CFuncPtr:
    """``<model>_dp3d_call`` from the library, after checking it is usable from here."""
    model = lib.model
    if f"{model}_proj3d" not in lib.manifest["functions"]:
        raise GeneratedCodeStale(
            "the generated code lacks the 3D projection: add 'codegen.projection3d' to codegen/registry.py, "
            "then run `make generate && make build`", library=str(lib.path))
    fn = lib.driver("dp3d_call")  # typed by native/signatures.py; GeneratedCodeStale if absent
    return fn
