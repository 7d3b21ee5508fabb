"""Baseline (c) of issue 11 in 3D: the minimum scaling factor of the full polytopes, without projection, as
an HOCBF (the 2D version is :mod:`runtime.barriers.baselines.min_scaling_hocbf`).

References
----------
Paper problem 8 (α* of two convex sets), eq. 23's LogSumExp scaling function generalised to polytopes in
H-form, the envelope gradient of eq. 11; W. Xiao and C. Belta, "High-order control barrier functions", IEEE
TAC 67(7), 2022.

Definition (world frame W, SI units, conventions of :mod:`runtime.barriers.barrier`). Body A (a robot
body) and body B (an obstacle) are convex polytopes {x : n_i·x ≤ b_i} in their body frames (origin at the
solid centroid, :class:`runtime.geometry.polytope.ConvexPolytope`), posed at (p, ᵂR). With the world rows
w_i = R n_i / b_i [1/m] and s_i(z) = w_i·(z − p), F(z) = (1/κ) ln Σ_i exp(κ s_i) (eq. 23 in 3D) satisfies
max_i s_i ≤ F ≤ max_i s_i + ln(N)/κ. Padding offset δ = ln(max(N_A, N_B))/κ (ln 6/κ for boxes) and

    α̃ = α*(F_A, F_B) − δ,    α*_S − δ ≤ α̃ ≤ α*_S,

α*_S the minimum scaling of the polytopes themselves (the LP min{α : max_i s_i ≤ α for both}): the scaled
polytope {max_i s_i ≤ α} lies in {F − δ ≤ α} ⊂ {max_i s_i ≤ α + δ}. So α̃ > α0 ≥ 1 implies α*_S > 1, i.e.
the polytopes are disjoint (``tests/test_min_scaling3d.py`` checks both bounds against the LP). α* and its
pose gradient come from :class:`runtime.solver.min_scaling3d.MinScaling3D` (NumPy Newton on the KKT system,
warm-started from this pair's previous solve); with q = (p_A, R_A, p_B, R_B), rotations perturbed in W
(R ← exp([ω]×) R), the gradient g = ∂α̃/∂q = (−λ∇F_A, λ∇F_A × (z* − p_A), −(1 − λ)∇F_B, (1 − λ)∇F_B ×
(z* − p_B)) is exact (envelope theorem, eq. 11).

Barrier and HOCBF. h = α̃ − α0, α0 ≥ 1 constant (default 1.02). h depends on the poses only: relative
degree 2 through v̇_A and ω̇_A (both affine in the Franka's task wrench F). The first HOCBF function

    ψ = ḣ + γ1 h = ⟨g_pA, v_A⟩ + ⟨g_ωA, ω_A⟩ + ⟨g_pB, v_B⟩ + ⟨g_ωB, ω_B⟩ + γ1 (α̃ − α0)

is imposed as ψ̇ ≥ −γ ψ (γ the QP's gain). With q̇ = (v_A, ω_A, v_B, ω_B) and D = dg/dt along q̇,

    ψ̇ = ⟨D + γ1 g, q̇⟩ + ⟨g_pA, v̇_A⟩ + ⟨g_ωA, ω̇_A⟩ + ⟨g_pB, v̇_B⟩      (ω̇_B = 0: obstacles do not spin).

The record carries ∂ψ/∂(pose) = D + γ1 g in ``grad_a``/``grad_b`` (position, orientation), ∂ψ/∂v = g_p in
their ``velocity``, so :func:`runtime.barriers.barrier.lie_derivatives` gives every term but ⟨g_ωA, ω̇_A⟩;
that one is in the record's ``omega_gradient_a`` = g_ωA [1/rad] (:class:`MinScalingEvaluation`, a
:class:`~runtime.barriers.barrier.CbfEvaluation` with that one field more), and the caller adds it with
ω̇_A = J_ω q̈ + J̇_ω q̇ (:mod:`sims.franka.controller`). D is the only finite difference: one central
difference of the exact gradient along the motion, D = (g(q ⊕ εq̇) − g(q ⊖ εq̇))/(2ε), ε = ``fd_step``/|q̇|
(p ± εv, R ← exp(±ε[ω]×) R; two warm-started solves). With ψ(0) ≥ 0 and h(0) ≥ 0 the HOCBF keeps h ≥ 0
(Xiao & Belta, Thm. 4). Imposed at every step (``active`` True); ``alpha`` = α̃, ``alpha0`` = α0; ``d_min`` is
the certified lower bound (α̃ − 1)⁺(ρ_A + ρ_B) on the distance [m], ρ = min_i b_i the radius of the largest
ball about the centroid inside the polytope (c + α(S − c) ⊇ S ⊕ (α − 1)ρ·ball for α ≥ 1).

Limitation (as in 2D): where faces of the two boxes turn parallel α̃ has sharp maxima in the rotations
(z* slides along the face), so g_ωA and D change quickly; the row's coefficients then jump between steps.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from runtime.barriers.barrier import Array, BodyGradient, CbfEvaluation, fast_record
from runtime.barriers.baselines.circles import positive
from runtime.barriers.baselines.spheres import vec3
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.geometry.polytope import ConvexPolytope
from runtime.solver.inputs import KAPPA_MAX_BARRIER, check_kappa
from runtime.solver.min_scaling3d import MinScaling3D, Scaling3D, face_rows, lse_offset3d

DEFAULT_KAPPA = 20.0  # κ of eq. 23: δ = ln(6)/20 ≈ 0.090 for boxes
DEFAULT_ALPHA0 = 1.02  # α0 [dimensionless], ≥ 1
DEFAULT_FD_STEP = 1e-5  # ε·|q̇| of the directional difference [m or rad]
_ZERO3 = np.zeros(3)


@dataclass(frozen=True)
class MinScalingEvaluation(CbfEvaluation):
    """A :class:`runtime.barriers.barrier.CbfEvaluation` with ``omega_gradient_a`` (3,) = ∂ψ/∂ω_A [1/rad]:
    ψ depends on A's world angular velocity, so its row holds ⟨omega_gradient_a, ω̇_A⟩, which
    :func:`runtime.barriers.barrier.lie_derivatives` does not take (the caller adds it with its ω̇_A)."""

    omega_gradient_a: Array = field(default_factory=lambda: np.zeros(3))


class MinScalingHocbf3D:
    """ψ = ḣ + γ1 h of h = α̃ − α0 on the full polytopes (module docstring), behind the 3D ``evaluate``
    interface.

    Parameters
    ----------
    shape_a, shape_b : ConvexPolytope
        The robot body and the obstacle, in their body frames [m].
    gamma1 : float
        γ1 > 0 [1/s].
    alpha0 : float
        Threshold α0 ≥ 1 on α̃.
    kappa : float
        LogSumExp sharpness κ of eq. 23, in (0, 1e10].
    fd_step : float
        Step ε·|q̇| > 0 of the central difference for D [m or rad].

    Raises
    ------
    InvalidParameterError
        gamma1 or fd_step not > 0, alpha0 not ≥ 1, kappa out of range, a shape not a ConvexPolytope.
    """

    def __init__(self, shape_a: ConvexPolytope, shape_b: ConvexPolytope, gamma1: float = 5.0, *,
                 alpha0: float = DEFAULT_ALPHA0, kappa: float = DEFAULT_KAPPA,
                 fd_step: float = DEFAULT_FD_STEP) -> None:
        if not (isinstance(shape_a, ConvexPolytope) and isinstance(shape_b, ConvexPolytope)):
            raise InvalidParameterError("shapes must be ConvexPolytope", shape_a=type(shape_a).__name__,
                                        shape_b=type(shape_b).__name__)
        self.gamma1, self.fd_step = positive("gamma1", gamma1), positive("fd_step", fd_step)
        # α0 (not named alpha0: LatchedBarrier reads that attribute as the barrier's eq. 37 schedule)
        self.threshold = positive("alpha0", alpha0)
        if self.threshold < 1.0:
            raise InvalidParameterError("alpha0 must be >= 1 (alpha~ > alpha0 >= 1 certifies disjointness)",
                                        alpha0=alpha0)
        self.kappa = check_kappa(kappa)
        if self.kappa > KAPPA_MAX_BARRIER:
            raise InvalidParameterError(f"kappa must be at most {KAPPA_MAX_BARRIER:g}", kappa=kappa)
        self.shape_a, self.shape_b = shape_a, shape_b
        self._rows_a = face_rows(shape_a.normals, shape_a.offsets)  # body-frame n_i / b_i [1/m]
        self._rows_b = face_rows(shape_b.normals, shape_b.offsets)
        self.offset = lse_offset3d(max(len(self._rows_a), len(self._rows_b)), self.kappa)  # δ
        self.inradius = float(shape_a.offsets.min() + shape_b.offsets.min())  # ρ_A + ρ_B [m]
        self._solver = MinScaling3D()
        self._warm: Scaling3D | None = None
        self._lock = threading.Lock()

    def scaling(self, pos_a: Any, rot_a: Any, pos_b: Any, rot_b: Any) -> tuple[float, Array]:
        """(α̃, g) at the poses; g = ∂α̃/∂(p_A, ω_A, p_B, ω_B) (12,) (module docstring).

        Raises
        ------
        InvalidParameterError, NonFiniteInputError
            A position is not a finite 3-vector or a rotation not a finite (3, 3) array.
        NotConvergedError
            The α* solve did not converge.
        """
        pa, pb = vec3("pos_a", pos_a), vec3("pos_b", pos_b)
        ra, rb = _rotation("rot_a", rot_a), _rotation("rot_b", rot_b)
        with self._lock:
            a, g, r = self._solve(pa, ra, pb, rb, self._warm)
            self._warm = r
        return a, g

    def _solve(self, pa: Array, ra: Array, pb: Array, rb: Array, warm: Scaling3D | None
               ) -> tuple[float, Array, Scaling3D]:
        r = self._solver.solve(self._rows_a @ ra.T, pa, self._rows_b @ rb.T, pb, self.kappa, warm)
        return r.alpha - self.offset, np.concatenate((r.grad_pa, r.grad_wa, r.grad_pb, r.grad_wb)), r

    def evaluate(self, pos_a: Any, rot_a: Any, vel_a: Any, pos_b: Any, rot_b: Any, vel_b: Any, *,
                 omega_a: Any = None, omega_b: Any = None) -> MinScalingEvaluation:
        """ψ and its gradients (module docstring); ``omega_a``, ``omega_b`` the world angular velocities
        [rad/s] (default 0; B's is taken as constant).

        Raises
        ------
        InvalidParameterError
            A vector is not a 3-vector of reals, a rotation not (3, 3), or ψ overflows.
        NonFiniteInputError
            Any input is NaN or inf.
        NotConvergedError
            An α* solve did not converge.
        """
        pa, va, pb, vb = (vec3(n, x) for n, x in (("pos_a", pos_a), ("vel_a", vel_a), ("pos_b", pos_b),
                                                    ("vel_b", vel_b)))
        wa = _ZERO3 if omega_a is None else vec3("omega_a", omega_a)
        wb = _ZERO3 if omega_b is None else vec3("omega_b", omega_b)
        ra, rb = _rotation("rot_a", rot_a), _rotation("rot_b", rot_b)
        qd = np.concatenate((va, wa, vb, wb))
        speed = float(np.linalg.norm(qd))
        if not math.isfinite(speed):
            raise InvalidParameterError("the state is too large: |q_dot| overflows", speed=speed)
        with self._lock:
            alpha, g, r = self._solve(pa, ra, pb, rb, self._warm)
            self._warm = r
            if speed > 0.0:
                e = self.fd_step / speed
                gp = self._solve(pa + e * va, _turn(ra, e * wa), pb + e * vb, _turn(rb, e * wb), r)[1]
                gm = self._solve(pa - e * va, _turn(ra, -e * wa), pb - e * vb, _turn(rb, -e * wb), r)[1]
                dq = (gp - gm) * (0.5 / e) + self.gamma1 * g  # D + γ1 g
            else:
                dq = self.gamma1 * g
        psi = float(g @ qd) + self.gamma1 * (alpha - self.threshold)
        if not (math.isfinite(psi) and np.isfinite(dq).all()):
            raise InvalidParameterError("the state is too large: psi is not finite", psi=psi)
        ga = fast_record(BodyGradient, {"position": dq[0:3], "orientation": dq[3:6], "velocity": g[0:3]})
        gb = fast_record(BodyGradient, {"position": dq[6:9], "orientation": dq[9:12], "velocity": g[6:9]})
        return fast_record(MinScalingEvaluation, {
            "h": psi, "alpha": alpha, "alpha0": self.threshold, "alpha0_dot": 0.0,
            "d_min": max(alpha - 1.0, 0.0) * self.inradius, "active": True, "grad_a": ga, "grad_b": gb,
            "timings": {}, "alpha0_dot_omega_a": 0.0, "omega_a": 0.0, "one_sided": (),
            "omega_gradient_a": g[3:6].copy()})


def _turn(r: Array, w: Array) -> Array:
    """exp([w]×) R (Rodrigues) [rad]."""
    th = float(np.linalg.norm(w))
    if th == 0.0:
        return r
    k = w / th
    kx = np.array(((0.0, -k[2], k[1]), (k[2], 0.0, -k[0]), (-k[1], k[0], 0.0)))
    rot: Array = (np.eye(3) + math.sin(th) * kx + (1.0 - math.cos(th)) * (kx @ kx)) @ r
    return rot


def _rotation(name: str, r: Any) -> Array:
    """``r`` as a finite (3, 3) float array (typed errors otherwise; orthonormality is the caller's)."""
    try:
        m = np.asarray(r)
    except (TypeError, ValueError):
        m = np.zeros(0)
    if m.dtype.kind not in "fiu" or m.shape != (3, 3):
        raise InvalidParameterError(f"{name} must be a (3, 3) rotation matrix", **{name: r})
    out = m.astype(float)
    if not np.isfinite(out).all():
        raise NonFiniteInputError(f"{name} must be finite", **{name: r})
    return out
