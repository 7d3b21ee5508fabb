"""3D directional projection CBF h = α* − α0 (paper eqs. 33–38, 46) for two convex polyhedra.

Kernel: one C call (``<model>_dp3d_call``, ``codegen/csrc/dp3d.c``) projects both vertex sets along
v_rel = v_B − v_A (eqs. 33–35, generated from ``codegen/projection3d.py``), takes their exact 2D hulls and
the outlines that contain them (``hull2d.c``, :mod:`runtime.geometry.hull`: near-degenerate corners are
merged only by dropping edge half-planes, so the outline never shrinks, and grows by at most
hull_tol · diagonal), solves α* of the LSE-padded outlines (eq. 32) and applies the chain rule
dα*/d(state) = Σ_k (∂α*/∂p'_k)(∂p'_k/∂state) over the projected points (eqs. 11, 46; a merged outline
vertex is a line intersection and depends on four points).
Distance oracle: d_min and witness points by GJK (:mod:`runtime.geometry.distance3d`) for α0 (eq. 37);
α̇0 analytic from the witness points or by eq. 38. The speed floor, the trigger, timings,
gradients="always" and thread safety follow :mod:`runtime.barriers.base`; above the floor with
⟨x_rel, v_rel⟩ > 0, α* and h are computed (for monitoring) with zero gradients and ``active`` False.

Hull choice is piecewise constant: the gradients are those of α* with the current hull vertex sets and
outline merges held fixed (exact between switches, one-sided at a switch). With the paper's uniform padding
α* jumps at a vertex-set switch (a new edge of zero length adds a full LogSumExp term, issue 9).
With ``kink_angle`` > 0 the record also carries the one-sided gradients within that window of a switch
(``one_sided``, :mod:`runtime.barriers.kinks`), for one CBF-QP row per side.
The projection frame's branch switch does not affect α* or its gradient.
Head-on approach (projected centroids coincide, Lemma 2's c_A ≠ c_B fails): α* ≤ ln(N)/κ, h < 0, the solver
takes its dual fallback (~50 Newton iterations); results stay finite and the next solve starts cold.
Shapes whose outline along some direction has more than n_max vertices are rejected at construction.

Conventions: W frame, SI units, poses (r, ᵂR_body) with r the body centroid (:class:`ConvexPolytope`
frames), ω a world-frame rotation perturbation R ← exp([ω]×) R (see :mod:`runtime.barriers.barrier`).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.barriers.abi import (
    DP3D_BAD_ROTATION,
    DP3D_OUT_FLAGS,
    DP3D_OUT_HULLS,
    DP3D_OUT_ITER,
    DP3D_OUT_SIZE,
    FLAG_NO_WARM,
    Dp3dArgs,
)
from runtime.barriers.barrier import Alpha0Schedule, CbfEvaluation
from runtime.barriers.base import SPEED_RANGE, ProjectionBarrier, velocity_scale
from runtime.barriers.kinks import MAX_ANGLE, switching_normals, tilted_velocities
from runtime.barriers.native import NativeDriver
from runtime.barriers.options import (
    DEFAULT_FD_STEP,
    DEFAULT_V_FLOOR,
    BarrierOptions,
    choice,
    count,
    flag,
    non_negative,
    positive,
)
from runtime.barriers.state3d import check_omega, check_rotations, state_error
from runtime.errors import (
    GeneratedCodeStale,
    InvalidParameterError,
    NonFiniteInputError,
    TooManyVerticesError,
)
from runtime.geometry.distance3d import PairDistance
from runtime.geometry.hull import DEFAULT_REL_TOL
from runtime.geometry.polytope import ConvexPolytope
from runtime.native.artifacts import library_arg
from runtime.native.library import Library
from runtime.solver.inputs import KAPPA_MAX_BARRIER, KAPPA_MIN
from runtime.solver.min_scaling import PADDINGS

Array = NDArray[np.float64]
#: Largest α* iteration cap accepted.
MAX_ITER_LIMIT = 10_000
_SPEED_LO = 1.0 / SPEED_RANGE


class DirectionalProjectionCbf3D(ProjectionBarrier):
    """Directional projection CBF between a controlled polyhedron A and an obstacle B (eq. 36).

    Parameters
    ----------
    shape_a, shape_b : ConvexPolytope
        Bodies in their centroid frames, at most ``k_max`` vertices each and no outline (projection along
        any direction) with more than ``n_max`` vertices (generation-time options).
    kappa : float
        LSE sharpness κ of eq. 23 (> 0).
    alpha0 : Alpha0Schedule
        α0 schedule (eq. 37, or constant).
    v_floor, alpha0_rate, fd_step, gradients, record_timings
        The shared options (:class:`runtime.barriers.options.BarrierOptions`); ``fd_step`` in seconds.
        Timings [s]: ``c`` (input copies and the C call), ``distance`` (GJK, α0, α̇0), ``total``.
    max_iter, tol : int, float
        α* solver iteration cap (1 … 10,000) and scaled KKT tolerance (> 0).
    hull_tol : float
        Merge tolerance of the projected outlines (:func:`runtime.geometry.hull.outline`), > 0: edges shorter
        than hull_tol · diagonal and turns with |sin| ≤ hull_tol are merged by dropping edge half-planes
        (the outline contains the silhouette and lies within hull_tol · diagonal of it).
    warm_start : bool
        Start each α* solve from the previous solution (z in plane coordinates, λ).
    padding : {"uniform", "weighted"}
        LogSumExp padding of the projected outlines (``codegen/polygon.py``): ``"uniform"``, the paper's
        eq. 23 (containment offset ln N/κ; α* jumps where an outline gains or loses a vertex), or
        ``"weighted"``, weights ℓ_i/Σℓ_j (offset 0, α* continuous through vertex-set changes; see
        :func:`runtime.solver.min_scaling.lse_offset`).
    kink_angle : float
        Window [rad] around a switching direction (v_rel parallel to a face of either body) within which the
        record also carries the one-sided gradients of α* (``one_sided``, :mod:`runtime.barriers.kinks`),
        one more α* solve per side; 0 (default) turns it off, at most ``kinks.MAX_ANGLE``. Needs gradients.
    library : Library, optional
        Defaults to :func:`runtime.native.library.load_library`.
    """

    OPTIONS = (*ProjectionBarrier.OPTIONS, "max_iter", "tol", "hull_tol", "warm_start", "padding",
               "kink_angle", "library")

    def __init__(
        self,
        shape_a: ConvexPolytope,
        shape_b: ConvexPolytope,
        kappa: float,
        alpha0: Alpha0Schedule,
        v_floor: float = DEFAULT_V_FLOOR,
        alpha0_rate: str = "analytic",
        fd_step: float = DEFAULT_FD_STEP,
        max_iter: int = 50,
        tol: float = 1e-11,
        hull_tol: float = DEFAULT_REL_TOL,
        warm_start: bool = True,
        padding: str = "uniform",
        record_timings: bool = False,
        library: Library | None = None,
        gradients: str = "when_active",
        kink_angle: float = 0.0,
    ) -> None:
        super().__init__(
            alpha0, BarrierOptions.checked(v_floor, alpha0_rate, fd_step, gradients, record_timings), dim=3
        )
        self.kappa = positive("kappa", kappa, KAPPA_MIN)  # subnormal κ: ln(N)/κ overflows
        if self.kappa > KAPPA_MAX_BARRIER:
            raise InvalidParameterError(
                f"kappa must be <= {KAPPA_MAX_BARRIER:g} (the α* solve cannot resolve a sharper padding)",
                kappa=kappa)
        self.warm_start = flag("warm_start", warm_start)
        self.padding = choice("padding", padding, PADDINGS)
        self.kink_angle = non_negative("kink_angle", kink_angle)
        if self.kink_angle > MAX_ANGLE:
            raise InvalidParameterError(f"kink_angle must be <= {MAX_ANGLE} rad", kink_angle=kink_angle)
        self._sin_kink = math.sin(self.kink_angle)
        iters, tol_, htol = (
            count("max_iter", max_iter, 1, MAX_ITER_LIMIT),
            positive("tol", tol),
            positive("hull_tol", hull_tol),
        )
        self.lib = library_arg(library)
        for name, s in (("shape_a", shape_a), ("shape_b", shape_b)):
            _check_shape(name, s, self.lib.k_max, self.lib.n_max)
        if f"{self.lib.model}_proj3d" not in self.lib.manifest["functions"]:
            raise GeneratedCodeStale(
                "the generated code lacks the 3D projection: add 'codegen.projection3d' to "
                "codegen/registry.py, then run `make generate && make build`",
                library=str(self.lib.path),
            )
        self._driver = NativeDriver(self.lib, "dp3d", Dp3dArgs)
        self._cfn, self._cptr = self._driver.bound_call()  # the per-call path calls ctypes directly
        self.shape_a, self.shape_b = shape_a, shape_b
        self._dist = PairDistance(shape_a, shape_b)
        self._alloc(iters, tol_, htol)

    def _alloc(self, max_iter: int, tol: float, hull_tol: float) -> None:
        """Preallocated buffers and the argument struct of the C call (one pointer to marshal)."""
        self._qa = np.ascontiguousarray(self.shape_a.vertices, dtype=np.float64)
        self._qb = np.ascontiguousarray(self.shape_b.vertices, dtype=np.float64)
        self._x = np.zeros(27)  # r_a, R_a (row-major), r_b, R_b, v_rel: one buffer, one finiteness check
        self._ra, self._rb, self._v = self._x[0:3], self._x[12:15], self._x[24:27]
        self._rot_a, self._rot_b = self._x[3:12].reshape(3, 3), self._x[15:24].reshape(3, 3)
        self._out = np.zeros(DP3D_OUT_SIZE)
        self._grad = np.zeros(18)
        self._hull_a = np.zeros(self.lib.k_max, dtype=np.int32)
        self._hull_b = np.zeros(self.lib.k_max, dtype=np.int32)
        self._have_warm = False
        a = self._driver.args
        a.qa, a.qb, a.state = self._qa.ctypes.data, self._qb.ctypes.data, self._x.ctypes.data
        a.out, a.hull_a, a.hull_b = self._out.ctypes.data, self._hull_a.ctypes.data, self._hull_b.ctypes.data
        a.kappa, a.tol, a.hull_tol = self.kappa, tol, hull_tol
        a.ka, a.kb, a.max_iter = self._qa.shape[0], self._qb.shape[0], max_iter
        a.padding = PADDINGS.index(self.padding)
        self._warm_ptr = self._out.ctypes.data + self._out.itemsize  # (z_x, z_y, λ) of the last solve
        self._warm_side = np.zeros(3)  # the main solve's (z, λ): the start of the one-sided solves
        self._grad_ptr = self._grad.ctypes.data

    def evaluate(
        self,
        pos_a: ArrayLike,
        rot_a: ArrayLike,
        vel_a: ArrayLike,
        pos_b: ArrayLike,
        rot_b: ArrayLike,
        vel_b: ArrayLike,
        omega_a: ArrayLike | None = None,
        omega_b: ArrayLike | None = None,
    ) -> CbfEvaluation:
        """h, α*, α0, α̇0, d_min and the gradients of α* for the given states of A and B.

        Parameters
        ----------
        pos_a, pos_b : (3,) centroid positions in W [m]
        rot_a, rot_b : (3, 3) orientations ᵂR_body (proper rotations to 1e-6; not re-orthonormalised)
        vel_a, vel_b : (3,) centroid velocities in W [m/s]
        omega_a, omega_b : (3,) world-frame angular velocities [rad/s] or None (zero); used by α̇0 only

        Raises
        ------
        InvalidParameterError, NonFiniteInputError, DegeneratePolygonError, TooManyVerticesError,
        NotConvergedError
        """
        timed = self.record_timings
        lock = self._lock
        lock.acquire()  # not `with`: half the cost per call on CPython 3.11
        try:
            t0 = time.perf_counter() if timed else 0.0
            try:
                pa: Any = pos_a
                pb: Any = pos_b
                va: Any = vel_a
                vb: Any = vel_b
                if len(pa) != 3 or len(va) != 3 or len(pb) != 3 or len(vb) != 3:  # no scalar broadcast
                    raise ValueError("not 3-vectors")
                self._ra[:] = pos_a
                self._rot_a[:] = rot_a
                self._rb[:] = pos_b
                self._rot_b[:] = rot_b
                v = self._v
                v[:] = vel_b
                v -= va
            except (TypeError, ValueError, IndexError):
                raise state_error(pos_a, rot_a, vel_a, pos_b, rot_b, vel_b) from None
            x = self._x.tolist()
            vx, vy, vz = x[24:27]
            speed = math.hypot(vx, vy, vz)
            if not math.isfinite(speed + sum(x)):  # a NaN pose would poison coal's state for later calls
                raise NonFiniteInputError("state holds NaN or inf (or v_B − v_A overflows)", state=x)
            moving = speed >= self.v_floor
            if not moving:  # no C call below the floor: check the rotations here (else dp3d_call does)
                check_rotations(x)
            active = want_grad = False
            s = 1.0
            if moving:
                active = (x[12] - x[0]) * vx + (x[13] - x[1]) * vy + (x[14] - x[2]) * vz <= 0.0  # eq. 36
                s = 1.0 if _SPEED_LO <= speed <= SPEED_RANGE else velocity_scale(speed)  # 1.0 in range
                if s != 1.0:  # scale before the kernel squares v_rel (exact: a power of two)
                    v *= s
                args = self._driver.args
                args.warm = self._warm_ptr if self._have_warm else None
                want_grad = active or self.always_gradients
                args.grad = self._grad_ptr if want_grad else None  # inactive: α* for monitoring only
                st = self._cfn(self._cptr)
                if s != 1.0:
                    v[:] = x[24:27]  # α̇0 below uses the true v_rel
                if st != 0:
                    self._have_warm = False
                    if st == DP3D_BAD_ROTATION:
                        check_rotations(x)  # raises, naming the matrix and its deviation
                    raise self._driver.error(st, **self._context())
            t1 = time.perf_counter() if timed else 0.0
            check_omega("omega_a", omega_a)
            check_omega("omega_b", omega_b)
            d_min, a0, a0dot = self._alpha0(vel_a, vel_b, omega_a, omega_b)
            if not math.isfinite(a0 + a0dot + d_min):  # e.g. ḋ_min overflows for huge states
                raise NonFiniteInputError("the state is too large: d_min, alpha0 or its rate is not finite",
                                          d_min=d_min, alpha0=a0, alpha0_dot=a0dot)
            t2 = time.perf_counter() if timed else 0.0
            if moving and self.warm_start:  # the warm start is out[1:4] = (z, λ) itself (dp3d.h aliasing)
                # A solution on the λ boundary (head-on) or from the dual fallback is a poor Newton start.
                self._have_warm = not (int(self._out[DP3D_OUT_FLAGS]) & FLAG_NO_WARM)
            alpha = float(self._out[0])
            grad = self._grad.copy() if want_grad else np.zeros(18)
            sides = self._one_sided(s) if want_grad and self._sin_kink > 0.0 else []
        finally:
            lock.release()
        if want_grad and s != 1.0:
            grad[6:9] *= s
            grad[15:18] *= s
        timings = {"c": t1 - t0, "distance": t2 - t1, "total": time.perf_counter() - t0} if timed else {}
        if not moving:
            return self._below_floor(a0, a0dot, d_min, timings)
        ev = self._record(alpha, a0, a0dot, d_min, active, grad, timings)
        if sides:
            ev.__dict__["one_sided"] = tuple(self._body_gradients(g) for g in sides)
        return ev

    def _one_sided(self, s: float) -> list[Array]:
        """Gradients (18,) of α* at v_rel tilted to ``kink_angle`` on both sides of each switching plane near
        it (:mod:`runtime.barriers.kinks`); the buffers of the main solve are restored afterwards. Holds the
        lock; ``s`` is the velocity scale of the main call (the buffer holds the true v_rel)."""
        v = self._v.copy()
        normals = switching_normals(v, self._rot_a, self.shape_a.normals, self._rot_b, self.shape_b.normals,
                                    self._sin_kink)
        if not normals:
            return []
        saved = self._out.copy(), self._hull_a.copy(), self._hull_b.copy()
        args = self._driver.args
        self._warm_side[:] = self._out[1:4]
        args.warm, args.grad = self._warm_side.ctypes.data, self._grad_ptr
        out = []
        try:
            for vs in tilted_velocities(v, normals, self.kink_angle):
                self._v[:] = vs * s
                st = self._cfn(self._cptr)
                if st != 0:
                    raise self._driver.error(st, **self._context(), one_sided=True)
                g = self._grad.copy()
                if s != 1.0:
                    g[6:9] *= s
                    g[15:18] *= s
                out.append(g)
        finally:
            self._v[:] = v
            self._out[:], self._hull_a[:], self._hull_b[:] = saved
        return out

    def _alpha0(
        self, vel_a: Any, vel_b: Any, omega_a: Any, omega_b: Any
    ) -> tuple[float, float, float]:
        """(d_min [m], α0, α̇0 [1/s]) at the poses in the state buffer (eqs. 37, 38)."""
        ra, rb, rot_a, rot_b = self._ra, self._rb, self._rot_a, self._rot_b
        dist = self._dist.compute(ra, rot_a, rb, rot_b)
        a0 = self.alpha0.value(dist.d_min)
        if self.alpha0_rate == "analytic":
            d_dot = self._dist.rate(dist, self._v, ra, omega_a, rb, omega_b)
            a0dot = self.alpha0.rate(dist.d_min, d_dot)
        else:
            d_now, d_next = self._dist.rate_finite_difference(
                ra, rot_a, vel_a, omega_a, rb, rot_b, vel_b, omega_b, self.fd_step
            )
            a0dot = self.alpha0.rate_finite_difference(d_now, d_next, self.fd_step)
        return dist.d_min, float(a0), float(a0dot)

    def _context(self) -> dict[str, Any]:
        out = self._out
        return {
            "n_vertices_a": self._qa.shape[0],
            "n_vertices_b": self._qb.shape[0],
            "iterations": int(out[DP3D_OUT_ITER]),
            "residual": float(out[DP3D_OUT_ITER + 1]),
            "n_hull_a": int(out[DP3D_OUT_HULLS]),
            "n_hull_b": int(out[DP3D_OUT_HULLS + 1]),
            "n_max": self.lib.n_max,
        }

    # --- diagnostics ---------------------------------------------------------------------------------------
    @property
    def last_hull_sizes(self) -> tuple[int, int]:
        """Vertex counts (N_A, N_B) of the projected hulls of the last evaluation that reached C."""
        return int(self._out[DP3D_OUT_HULLS]), int(self._out[DP3D_OUT_HULLS + 1])

    def last_hulls(self) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
        """Copies of the last hull vertex indices (into each shape's ``vertices``), CCW."""
        na, nb = self.last_hull_sizes
        return self._hull_a[:na].copy(), self._hull_b[:nb].copy()

    @property
    def last_iterations(self) -> int:
        return int(self._out[DP3D_OUT_ITER])

    def reset_warm_start(self) -> None:
        """Forget the previous solution (next solve starts cold)."""
        with self._lock:
            self._have_warm = False


def _check_shape(name: str, shape: Any, k_max: int, n_max: int) -> None:
    """A ConvexPolytope within the generated limits: ≤ k_max vertices, every outline ≤ n_max (issue 10.8)."""
    if not isinstance(shape, ConvexPolytope):
        raise InvalidParameterError(f"{name} must be a ConvexPolytope", **{name: type(shape).__name__})
    if shape.n_vertices > k_max:
        raise TooManyVerticesError(
            f"{name} has more vertices than the generated projection supports (k_max); "
            "regenerate with `python -m codegen --k-max K` and rebuild",
            n_vertices=shape.n_vertices,
            k_max=k_max,
        )
    outline = shape.max_outline_vertices()
    if outline > n_max:
        raise TooManyVerticesError(
            f"{name}'s outline along some directions has more vertices than the α* "
            "solver supports (n_max); regenerate with `python -m codegen --n-max N` "
            "and rebuild",
            max_outline_vertices=outline,
            n_max=n_max,
        )
