"""Controller of Simulation 2: joint-space backstepping, CBF-QP on the task wrench, null-space recombination.

One step at the measured (q, q̇), with the terms of ``runtime.robots.franka`` (generated code) only:

1. Nominal torque, eq. 43: τ = M [−(1 + k1 k2) e − (k1 + k2) ė + q̈_d] + C q̇ + G, e = q − q_d [rad].
2. Task wrench, F = (J†)ᵀ τ with J† = J̄ = M⁻¹ Jᵀ Λ, the dynamically consistent inverse. The paper writes
   J_b† (body frame); here J is LOCAL_WORLD_ALIGNED at the block centre, so F = (force [N], moment [N m]) in
   W axes at the block centre.
3. Barrier: the 3D DP-CBF h = α* − α0 between block and cube (eqs. 33–38). Where the constraint is imposed
   is decided by :mod:`runtime.barriers.trigger` (eq. 36, optionally latched; deviation, see there).
4. CBF-QP on F (eqs. 40–41, 44): min ‖F − F_ref‖²_W over the box |F_i| ≤ F_max, subject to

       ∂α*/∂r·v + ∂α*/∂ω·ω + ∂α*/∂v·v̇ − α̇0 ≥ −γ (h − ε),    v̇ = [Λ⁻¹(F − μ − p)]_lin (eq. 44),

   which is affine in F. Both the linear and the angular motion of the block enter: ∂α*/∂ω·ω (the
   rotation gradient, world-frame ω = angular rows of J q̇) is part of L_f h; ω̇ does not appear because
   h depends on the pose and the linear velocity only. Nothing of the block's motion is neglected; the
   obstacle is static (v_B = ω_B = 0). The tightening ε = ``h_margin`` (deviation) keeps the sampled-data
   loop (1 ms, zero-order hold) on the safe side of h = 0: without it h settles a few 1e-3 below zero on
   the boundary (measured). Solved by ``runtime.control.CbfQpController`` (one row, 6 inputs, its OSQP
   fallback chain; last link a braking wrench Λ(−k_b ẋ) + μ + p).
5. Trigger dropouts (deviation): where the constraint is not imposed, the last correction ΔF = F* − F_ref
   fades out with time constant ``fade_time`` instead of vanishing in one step (the constraint does not
   restrict F there, so any F is admissible; a one-step switch back to F_ref was measured to knock α* down
   by ~0.01 at every toggle of the trigger).
6. Torque, eq. 45: τ* = Jᵀ F* + N τ with N = I − Jᵀ J̄ᵀ, the torque-level projector (the transpose of the
   paper's I − J†J with J† = J̄). J M⁻¹ N = 0, so the null-space part does not change ẍ and the row of step
   4 holds for the applied τ*; F* = F_ref gives τ* = τ exactly.

Eq. 46 (vertex Jacobian [I, −[ᴮR_E ᴱp]×]) is applied inside the 3D CBF: its rotation gradient is
∂α*/∂ω = Σ_k (∂α*/∂p_k)(−[R q_k]×) over the projected hull vertices (``codegen/projection3d.py``), and the
same map takes the TCP twist to vertex velocities here because E is the block centroid (B = W).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from runtime.barriers.barrier import Array, BodyRates, CbfEvaluation
from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
from runtime.barriers.trigger import LatchedBarrier
from runtime.control import BodyState, CbfQpController, StepRecord
from runtime.geometry.polytope import ConvexPolytope
from runtime.robots.franka import FrankaModel, FrankaTerms
from sims.franka.scenario import Scenario

#: Braking gain k_b [1/s] of the last fallback link (ẍ = −k_b ẋ).
BRAKE_GAIN = 20.0
#: A fading correction below this [N, N m] counts as gone.
FADE_FLOOR = 1e-3
_ZERO3 = np.zeros(3)
_ZERO36 = np.zeros((3, 6))


@dataclass(frozen=True)
class ControlStep:
    """Output of one step: torques [N m], wrenches [N, N m], barrier record and timings [s].

    ``evaluation`` is the barrier evaluation (``active`` = constraint imposed, with the gradient used);
    ``record`` the CBF-QP step (None without the CBF); ``extended`` marks steps imposed by the latch of
    :mod:`runtime.barriers.trigger` only; ``fading`` steps where a previous correction is fading out.
    """

    tau: Array
    tau_nominal: Array
    wrench: Array
    wrench_ref: Array
    terms: FrankaTerms
    evaluation: CbfEvaluation
    record: StepRecord | None
    extended: bool
    fading: bool
    model_time: float
    barrier_time: float
    qp_time: float
    total_time: float


class Controller:
    """The control law of the module docstring.

    Parameters
    ----------
    sc : Scenario
    model : FrankaModel
        The generated Franka terms.
    use_cbf : bool
        Apply the CBF-QP; otherwise τ* = τ (the barrier is still evaluated, for the logs).
    """

    def __init__(self, sc: Scenario, model: FrankaModel, use_cbf: bool = True) -> None:
        self.sc, self.model, self.use_cbf = sc, model, use_cbf
        self.block = ConvexPolytope.box(*sc.block.size)
        self.cube = ConvexPolytope.box(*sc.obstacle.size)
        cbf = DirectionalProjectionCbf3D(
            self.block, self.cube, sc.cbf.kappa, sc.alpha0, v_floor=sc.cbf.v_floor,
            alpha0_rate=sc.cbf.alpha0_rate, hull_tol=sc.cbf.hull_tol, padding=sc.cbf.padding,
            gradients=sc.gradients,  # "always" when latched: the latch imposes h where eq. 36 is off
        )
        tr, qp = sc.trigger, sc.qp
        self.barrier = LatchedBarrier(cbf, sc.alpha0, tr.release_cosine, tr.release_speed, mode=tr.mode)
        self._bound = qp.wrench_max
        self.qp = CbfQpController(-self._bound, self._bound, weights=qp.weights, gamma=qp.gamma,
                                  max_constraints=1, slack_linear=qp.slack_linear,
                                  slack_quadratic=qp.slack_quadratic)
        self.obstacle = BodyState(sc.obstacle.position.copy(), np.eye(3), np.zeros(3))
        self._obstacle_rates = BodyRates(_ZERO3, _ZERO3, _ZERO3)
        k1, k2 = sc.task.k1, sc.task.k2
        self._kp, self._kd = 1.0 + k1 * k2, k1 + k2
        self._fade = math.exp(-sc.dt / qp.fade_time) if qp.fade_time > 0 else 0.0
        self._correction = np.zeros(6)

    def nominal_torque(self, terms: FrankaTerms, q: Array, dq: Array, q_d: Array, dq_d: Array,
                       ddq_d: Array) -> Array:
        """Backstepping joint torque of eq. 43 [N m]."""
        return terms.mass @ (-self._kp * (q - q_d) - self._kd * (dq - dq_d) + ddq_d) + terms.nle

    def evaluate_barrier(self, terms: FrankaTerms) -> tuple[CbfEvaluation, bool]:
        """DP-CBF at the current block state, with the trigger of :mod:`runtime.barriers.trigger` applied.

        Returns the evaluation (``active`` = imposed) and whether only the latch imposed it. The barrier is
        built with ``gradients="always"``, so the analytic gradient is there where only the latch holds.
        """
        obs, v, w = self.obstacle, terms.twist[:3], terms.twist[3:]
        ev = self.barrier.evaluate(terms.pos, terms.rot, v, obs.position, obs.orientation, obs.velocity,
                                   omega_a=w)
        return ev, self.barrier.latched_only

    def step(self, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array) -> ControlStep:
        """One control step at the measured state (module docstring)."""
        t0 = time.perf_counter()
        terms = self.model.evaluate(q, dq)
        t1 = time.perf_counter()
        tau = self.nominal_torque(terms, q, dq, q_d, dq_d, ddq_d)
        f_ref = terms.jbar.T @ tau
        tb = time.perf_counter()
        ev, extended = self.evaluate_barrier(terms)
        t2 = time.perf_counter()
        rec, fading = None, False
        if self.use_cbf:
            drift = BodyRates(terms.twist[:3], terms.twist[3:], terms.acc_drift[:3])
            inp = BodyRates(_ZERO36, _ZERO36, terms.lam_inv[:3, :])
            brake = terms.lam @ (-BRAKE_GAIN * terms.twist) + terms.mu + terms.p
            row = replace(ev, h=ev.h - self.sc.cbf.h_margin)
            rec = self.qp.step_evaluations(f_ref, [row], drift, [self._obstacle_rates], inp, u_brake=brake,
                                           barrier_time=t2 - tb)
            f = rec.u
            if ev.active:
                self._correction = f - f_ref
            else:
                self._correction *= self._fade
                fading = bool(np.any(np.abs(self._correction) > FADE_FLOOR))
                f = np.clip(f + self._correction, -self._bound, self._bound)
            tau_star = terms.jac.T @ f + terms.null @ tau
        else:
            f, tau_star = f_ref, tau
        t3 = time.perf_counter()
        return ControlStep(tau_star, tau, f, f_ref, terms, ev, rec, extended, fading, t1 - t0, t2 - tb,
                           rec.qp_time if rec is not None else 0.0, t3 - t0)
