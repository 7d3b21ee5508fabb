"""Baseline (c) of issue 11: the minimum scaling factor of the full shapes, without projection, as an HOCBF.

References
----------
Paper problem 8 (α* of two convex sets) with the LogSumExp polygon scaling function of eqs. 21–23 (its
equivalent form 32); W. Xiao and C. Belta, "High-order control barrier functions", IEEE TAC 67(7), 2022.

Definition (world frame W, SI units, conventions of :mod:`runtime.barriers.cbf2d`). Body A (the robot) and
body B (the obstacle) are convex polygons with world vertices w = p + R(θ) o. The pose vector is
q = (p_A, θ_A, p_B, θ_B) [m, rad]. For a polygon S = {z : max_i s_i(z) ≤ 1}, s_i = a_i·(z − c) (eqs. 14,
17), eq. 23 gives F(z) = (1/κ) ln Σ_i exp(κ s_i) with max_i s_i ≤ F ≤ max_i s_i + ln(N)/κ. Padding offset
δ = max(ln N_A, ln N_B)/κ and the padded scaling function F̃ = F − δ.

Containment: S ⊂ {F̃ ≤ 1} for each body, and more generally c + α(S − c) ⊂ {F̃ ≤ α} for every α > 0
(max_i s_i ≤ α gives F ≤ α + ln(N)/κ ≤ α + δ). Hence, with α̃ = min{α : F̃_A(z) ≤ α, F̃_B(z) ≤ α for some
z} = α*(eq. 23 shapes) − δ and α*_S the minimum scaling of the polygons themselves,

    α*_S − δ ≤ α̃ ≤ α*_S,

so α̃ > α0 ≥ 1 implies α*_S > 1, i.e. the polygons are disjoint (``tests/test_min_scaling_hocbf.py``
checks both bounds against a linear program and the disjointness against the exact distance). α* and
dα*/d(vertices) (the envelope gradient, eq. 11) come from the generated solver
(:class:`runtime.solver.min_scaling.MinScalingSolver`, warm-started from the previous call); the chain rule
through w = p + R(θ) o gives the pose gradient g = ∂α̃/∂q exactly:

    ∂α̃/∂p = Σ_i ∂α*/∂w_i,     ∂α̃/∂θ = Σ_i ⟨∂α*/∂w_i, perp(R(θ) o_i)⟩.

Barrier and HOCBF. h = α̃ − α0 with a constant α0 ≥ 1 (default 1.02: 2 % of scaling headroom for the
10 ms sampling). h has no velocity in it: for the unicycle (θ̇ = u1, v̇ = u2, eq. 1) it has relative degree
2 in u2 but relative degree 1 in u1 through θ_A (mixed relative degree), so ψ = ḣ + γ1 h contains u1
directly. Departure from a textbook HOCBF (dynamic extension): A's heading rate ω_A is made a state of an
extended system whose value is the heading rate last applied (``heading_rate_a``), so that

    ψ(x, ω_A) = ⟨g, q̇⟩ + γ1 h,    q̇ = (v_A, ω_A, v_B, ω_B),

and its rate is ω̇_A = (u1 − ω_A)/dt under the zero-order hold of period dt [s] (affine in u1). The CBF-QP
(eq. 41) imposes ψ̇ ≥ −γψ on the record's h = ψ, with the gradient (H = ∂²α̃/∂q², symmetric)

    ∂ψ/∂q = H q̇ + γ1 g,     ∂ψ/∂v_A = ∂α̃/∂p_A,     ∂ψ/∂v_B = ∂α̃/∂p_B    (exact),
    ∂ψ/∂ω_A = ∂α̃/∂θ_A,      entered as ``alpha0_dot_omega_a`` = −(∂α̃/∂θ_A)/dt, ``omega_a`` = ω_A,

so that :func:`runtime.barriers.barrier.lie_derivatives` adds (∂α̃/∂θ_A)(u1 − ω_A)/dt to L_f ψ + L_g ψ u
(``alpha0_dot`` = 0; there is no α0 rate). H q̇ is the only finite difference: one central difference of
the exact gradient along q̇, (g(q + ε q̇) − g(q − ε q̇))/(2ε) with ε = ``fd_step``/|q̇| (two warm-started
solves). ω_B (``heading_rate_b``) is a parameter of ψ, constant along the obstacle motions used (arcs);
θ_A's own rate in ψ̇ is u1 (the input row of the unicycle), which is what the held input realizes.

The one-step prediction is exact to O(dt) except for the product (u1 − ω_A)·d(∂α̃/∂θ_A)/dt, which is
quadratic in u1 and cannot enter an affine QP row; it is O(dt) when the applied u1 is continuous. With
ψ(0) ≥ 0 and h(0) ≥ 0 the continuous-time HOCBF keeps h ≥ 0 (Xiao & Belta, Thm. 4); where ψ < 0 the record
shows it as an activation with h < 0. The constraint is imposed at every step (no trigger). ``alpha`` is
α̃ and ``alpha0`` is α0 (h = alpha − alpha0 is the barrier under ψ). ``d_min`` is the certified lower bound
(α̃ − 1)⁺(ρ_A + ρ_B) on the polygon distance, ρ the radius of the largest disc about the centroid inside the
polygon: for convex S and α ≥ 1, c + α(S − c) = S ⊕ (α − 1)(S − c) ⊇ S ⊕ (α − 1)ρ·disc, so polygons closer
than (α*_S − 1)(ρ_A + ρ_B) would still meet below the scale α*_S (the exact distance is :meth:`distance`).

Limitation (measured, README "Against baselines"). α̃ is smooth but not uniformly so: when faces of the two
polygons turn parallel, α̃ has a sharp maximum in θ_A (turning either way brings a corner closer) and z*
slides along the face, so ∂α̃/∂θ_A changes sign within ~1 mrad at κ = 20 (test_parallel_faces_flip_the_
heading_gradient) and H is of order 10² there. ψ then jumps by ω_A·Δ(∂α̃/∂θ_A) from one step to the next
and the row's u1 coefficient (∂α̃/∂θ_A)/dt flips sign; in closed loop this defeats the constraint (19/20
collisions on the evaluation seeds 0–19). A smaller κ rounds the faces (fewer collisions, measured) at the
price of a larger δ. κ = 20 is the solver's default, δ = ln(4)/20 ≈ 0.069 for rectangles.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from runtime.barriers.barrier import Array, BodyGradient, CbfEvaluation, fast_record
from runtime.barriers.baselines.circles import PolygonPair, positive, state
from runtime.errors import InvalidParameterError, NonFiniteInputError, NotConvergedError, TooManyVerticesError
from runtime.geometry.distance2d import DistanceResult
from runtime.solver.inputs import KAPPA_MAX_BARRIER, check_kappa
from runtime.solver.min_scaling import MinScaling, MinScalingSolver, lse_offset

DEFAULT_KAPPA = 20.0  # κ of eq. 23: δ = ln(4)/20 ≈ 0.069 for rectangles
DEFAULT_ALPHA0 = 1.02  # α0 [dimensionless], ≥ 1
DEFAULT_FD_STEP = 1e-5  # ε·|q̇| of the directional difference [m or rad]


class MinScalingHocbf2D:
    """ψ = ḣ + γ1 h of h = α̃ − α0 on the full polygons (module docstring), behind the evaluate interface.

    Parameters
    ----------
    shape_a, shape_b : (N, 2) array-like
        Convex body-frame vertices [m] of the robot and the obstacle, 3 ≤ N ≤ the library's n_max.
    gamma1 : float
        γ1 > 0 [1/s] of ψ = ḣ + γ1 h.
    dt : float
        Control period [s] > 0 over which the applied heading rate is held (ω̇_A = (u1 − ω_A)/dt).
    alpha0 : float
        Constant threshold α0 ≥ 1 on α̃.
    kappa : float
        LogSumExp sharpness κ of eq. 23, in (0, 1e10].
    fd_step : float
        Step ε·|q̇| > 0 of the central difference for H q̇ [m or rad].
    solver : MinScalingSolver, optional
        The α* solver (a new one by default; one per barrier keeps its warm start).

    Raises
    ------
    InvalidParameterError
        gamma1, dt or fd_step not > 0, alpha0 not ≥ 1, kappa out of range.
    GeometryError
        A shape is not a convex polygon or has more vertices than the library supports.
    """

    def __init__(self, shape_a: ArrayLike, shape_b: ArrayLike, gamma1: float = 1.0, *, dt: float,
                 alpha0: float = DEFAULT_ALPHA0, kappa: float = DEFAULT_KAPPA,
                 fd_step: float = DEFAULT_FD_STEP, solver: MinScalingSolver | None = None) -> None:
        self.polygons = PolygonPair(shape_a, shape_b)
        self.gamma1, self.dt = positive("gamma1", gamma1), positive("dt", dt)
        self.fd_step = positive("fd_step", fd_step)
        self.alpha0 = positive("alpha0", alpha0)
        if self.alpha0 < 1.0:
            raise InvalidParameterError("alpha0 must be >= 1 (alpha~ > alpha0 >= 1 certifies disjointness)",
                                        alpha0=alpha0)
        self.kappa = check_kappa(kappa)
        if self.kappa > KAPPA_MAX_BARRIER:
            raise InvalidParameterError(f"kappa must be at most {KAPPA_MAX_BARRIER:g}", kappa=kappa)
        self._solver = MinScalingSolver() if solver is None else solver
        na, nb = len(self.polygons.shape_a), len(self.polygons.shape_b)
        if max(na, nb) > self._solver.n_max:
            raise TooManyVerticesError("a shape has more vertices than the generated solver supports",
                                       n_vertices=(na, nb), n_max=self._solver.n_max)
        self.offset = max(lse_offset(na, self.kappa), lse_offset(nb, self.kappa))  # δ
        self._za, self._zb = self.polygons._za, self.polygons._zb  # body-frame vertices as x + iy
        self.inradius = inradius(self.polygons.shape_a) + inradius(self.polygons.shape_b)  # ρ_A + ρ_B
        self._warm: MinScaling | None = None
        self._lock = threading.Lock()

    def distance(self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
                 ) -> DistanceResult:
        """Exact polygon distance at the given poses [m]."""
        return self.polygons.distance(pos_a, heading_a, pos_b, heading_b)

    def scaling(self, pos_a: ArrayLike, heading_a: float, pos_b: ArrayLike, heading_b: float
                ) -> tuple[float, Array]:
        """(α̃, g = ∂α̃/∂q) at the poses (module docstring); q = (p_A, θ_A, p_B, θ_B).

        Raises
        ------
        InvalidParameterError, NonFiniteInputError
            A pose is not real, finite and of the right shape.
        NotConvergedError
            The α* solve did not converge from a warm nor from a cold start.
        """
        z = np.zeros(2)
        pa, tha, _, pb, thb, _, _ = state(pos_a, heading_a, z, pos_b, heading_b, z, 0.0)
        with self._lock:
            a, g, r = self._solve((pa[0], pa[1], tha, pb[0], pb[1], thb), self._warm)
            self._warm = r
        return a, g

    def _solve(self, q: Any, warm: MinScaling | None) -> tuple[float, Array, MinScaling]:
        """α̃, its pose gradient (6,) and the solver's result at q (warm-started, then cold)."""
        ra = self._za * complex(math.cos(q[2]), math.sin(q[2]))  # R(θ) o as x + iy
        rb = self._zb * complex(math.cos(q[5]), math.sin(q[5]))
        wa = (ra + complex(q[0], q[1])).view(np.float64).reshape(-1, 2)
        wb = (rb + complex(q[3], q[4])).view(np.float64).reshape(-1, 2)
        r = self._solver.polygons(wa, wb, self.kappa, warm)
        if not r.converged and warm is not None:
            r = self._solver.polygons(wa, wb, self.kappa)
        if not r.converged or r.grad_a is None or r.grad_b is None:
            raise NotConvergedError("the alpha* solve did not converge", status=r.status, pose=list(q))
        ga = r.grad_a.view(np.complex128).ravel()  # ∂α*/∂w_i as x + iy
        gb = r.grad_b.view(np.complex128).ravel()
        sa, sb = complex(ga.sum()), complex(gb.sum())
        # ⟨g_i, perp(R o_i)⟩ = Re(conj(g_i)·i·(R o_i)) = −Im(conj(g_i)·(R o_i)), summed over i
        g = np.array((sa.real, sa.imag, -np.vdot(ga, ra).imag, sb.real, sb.imag, -np.vdot(gb, rb).imag))
        return r.alpha - self.offset, g, r

    def evaluate(self, pos_a: ArrayLike, heading_a: float, vel_a: ArrayLike, pos_b: ArrayLike,
                 heading_b: float, vel_b: ArrayLike, *, heading_rate_a: float = 0.0,
                 heading_rate_b: float = 0.0) -> CbfEvaluation:
        """ψ and its gradient (module docstring), imposed at every step.

        ``heading_rate_a`` is ω_A, the heading rate applied over the last period [rad/s] (the extended
        state); ``heading_rate_b`` is ω_B [rad/s].

        Raises
        ------
        InvalidParameterError
            A position or velocity is not a 2-vector, a heading or rate not a real number, or ψ overflows.
        NonFiniteInputError
            Any input is NaN or inf.
        NotConvergedError
            An α* solve did not converge.
        """
        pa, tha, va, pb, thb, vb, wb = state(pos_a, heading_a, vel_a, pos_b, heading_b, vel_b, heading_rate_b)
        wa = _rate(heading_rate_a)
        q = (*pa.tolist(), tha, *pb.tolist(), thb)
        qd = (*va.tolist(), wa, *vb.tolist(), wb)
        speed = math.hypot(*qd)  # |q̇| without overflow of the squares
        if speed > 0.0 and not (speed < math.inf and self.fd_step / speed > 0.0):
            raise InvalidParameterError("the state is too large: |q_dot| overflows the difference step",
                                        speed=speed)
        with self._lock:
            alpha, g, r = self._solve(q, self._warm)
            self._warm = r
            if speed > 0.0:
                e = self.fd_step / speed
                gp = self._solve([x + e * y for x, y in zip(q, qd, strict=True)], r)[1]
                gm = self._solve([x - e * y for x, y in zip(q, qd, strict=True)], r)[1]
                dq = (gp - gm) * (0.5 / e) + self.gamma1 * g  # H q̇ + γ1 g
            else:
                dq = self.gamma1 * g
        psi = float(g @ qd) + self.gamma1 * (alpha - self.alpha0)
        if not (math.isfinite(psi) and np.isfinite(dq).all()):
            raise InvalidParameterError("the state is too large: psi is not finite", psi=psi)
        ga = fast_record(BodyGradient, {"position": dq[0:2], "orientation": dq[2:3], "velocity": g[0:2]})
        gb = fast_record(BodyGradient, {"position": dq[3:5], "orientation": dq[5:6], "velocity": g[3:5]})
        return fast_record(CbfEvaluation, {
            "h": psi, "alpha": alpha, "alpha0": self.alpha0, "alpha0_dot": 0.0,
            "d_min": max(alpha - 1.0, 0.0) * self.inradius, "active": True, "grad_a": ga, "grad_b": gb,
            "timings": {}, "alpha0_dot_omega_a": -float(g[2]) / self.dt, "omega_a": wa, "one_sided": ()})


def inradius(v: Array) -> float:
    """ρ [m]: the distance from the area centroid c (eq. 16) of the CCW polygon ``v`` to its nearest edge
    line, so that the disc of radius ρ about c lies in the polygon."""
    w = np.roll(v, -1, axis=0)
    cr = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
    c = ((v + w) * cr[:, None]).sum(axis=0) / (3.0 * cr.sum())
    e = w - v
    signed = (v[:, 0] - c[0]) * e[:, 1] - (v[:, 1] - c[1]) * e[:, 0]  # |e| × distance of c to edge line
    return float(np.min(signed / np.hypot(e[:, 0], e[:, 1])))


def _rate(x: Any) -> float:
    """``heading_rate_a`` as a finite float (typed errors otherwise)."""
    if isinstance(x, (bool, str, bytes, complex)) or getattr(x, "shape", ()) != ():
        raise InvalidParameterError("heading_rate_a must be a real number", heading_rate_a=x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InvalidParameterError("heading_rate_a must be a real number", heading_rate_a=x) from None
    if not math.isfinite(v):
        raise NonFiniteInputError("heading_rate_a must be finite", heading_rate_a=x)
    return v
