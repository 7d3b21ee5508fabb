"""Controller of Simulation 2: joint-space backstepping, CBF-QP on the task wrench with one row per guarded
body–obstacle pair, null-space recombination (issue 15; derivation in ``docs/franka_bodies.md``).

One step at the measured (q, q̇), with the generated terms of ``runtime.robots.franka`` and, for links 1–6,
Pinocchio's frame Jacobians (:mod:`sims.franka.bodies`):

1. Nominal torque, eq. 43: τ = M [−(1 + k1 k2) e − (k1 + k2) ė + q̈_d] + C q̇ + G, e = q − q_d [rad].
2. Task wrench, F = (J†)ᵀ τ with J† = J̄ = M⁻¹ Jᵀ Λ, the dynamically consistent inverse; J is
   LOCAL_WORLD_ALIGNED at the block centre, so F = (force [N], moment [N m]) in W axes at the block centre.
3. Barriers: one 3D DP-CBF h = α* − α0 (eqs. 33–38) per pair (guarded body b, obstacle o), each body an
   oriented box around its URDF collision geometry (:mod:`runtime.robots.bodies`). Pairs whose bounding
   spheres are more than ``arm.prefilter_distance`` apart are not evaluated (the spheres contain the boxes,
   so their gap is a lower bound of the distance). Where a row is imposed is decided per pair by
   :mod:`runtime.barriers.trigger` (eq. 36, optionally latched). With ``barrier.kind`` =
   ``"distance_hocbf"`` or ``"c3bf"`` (issue 11 baselines) each pair gets instead the bounding-sphere
   distance HOCBF ψ = ḣ + γ1 h (:mod:`runtime.barriers.baselines.distance_hocbf3d`) or the collision-cone
   CBF (:mod:`runtime.barriers.baselines.collision_cone3d`), imposed at every step, in the same rows (the
   record's h is ψ or the cone's h, with its gradients) and without the tightening ε. With
   ``"min_scaling_hocbf"`` each pair gets ψ = ḣ + γ1 h of h = α̃ − α0 on the full boxes
   (:mod:`runtime.barriers.baselines.min_scaling_hocbf3d`); ψ depends on the body's ω_b, so its row
   also holds ⟨∂ψ/∂ω_b, ω̇_b⟩ with ω̇_b = J_ω,b q̈ + J̇_ω,b q̇ (affine in F like v̇_b: the record's
   ``omega_gradient_a`` contracted with the angular Jacobian rows and the angular bias).
4. CBF-QP on F (eqs. 40–41, 44), one row per imposed pair: with τ* = Jᵀ F + N τ (eq. 45),
   q̈ = M⁻¹(Jᵀ F + N τ − C q̇ − G), so body b's centroid acceleration v̇_b = J_b q̈ + J̇_b q̇ is affine in F:

       v̇_b = G_b F + a_b,   G_b = J_b J̄ Λ⁻¹ (= J_b M⁻¹ Jᵀ),   a_b = J_b M⁻¹ (N τ − C q̇ − G) + J̇_b q̇,

   and the row reads ∂α*/∂r·v_b + ∂α*/∂ω·ω_b + ∂α*/∂v·(G_b F + a_b) − α̇0 ≥ −γ (h − ε). Near a kink
   (``cbf.kink_angle`` > 0, v_rel within that angle of a face plane) each one-sided gradient of the
   pair adds one more such row with the same h and α̇0 (:mod:`runtime.barriers.kinks`); where the QP
   with them is not feasible (relaxed / brake) it is solved again without them, and that solution is
   used if it holds the pairs' own rows. For bodies rigid
   to E, J_b = [I, −[r]×] J (eq. 46) and G_b = [I, −[r]×] Λ⁻¹, a_b = [I, −[r]×] ẍ_0 + ω × (ω × r): the
   eq. 44 form. The obstacles' states enter through their own gradient (velocity and acceleration of
   :mod:`sims.franka.motion`). The tightening
   ε = ``h_margin`` (deviation) and the fade-out of a correction where no row is imposed (``fade_time``,
   deviation) are as before. Solved by ``runtime.control.CbfQpController`` (all rows in one QP, 6 inputs,
   OSQP fallback chain; last link a braking wrench Λ(−k_b ẋ) + μ + p).
5. Torque, eq. 45: τ* = Jᵀ F* + N τ with N = I − Jᵀ J̄ᵀ; F* = F_ref gives τ* = τ exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array, BodyRates, CbfEvaluation, lie_derivatives
from runtime.barriers.baselines.collision_cone3d import CollisionConeCbf3D
from runtime.barriers.baselines.distance_hocbf3d import DistanceHocbf3D
from runtime.barriers.baselines.min_scaling_hocbf3d import MinScalingHocbf3D
from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
from runtime.barriers.kinks import MAX_PLANES
from runtime.barriers.trigger import LatchedBarrier
from runtime.control import STATUS_BRAKE, STATUS_RELAXED, CbfQpController, QpSolution
from runtime.geometry.polytope import ConvexPolytope
from runtime.robots.franka import FrankaModel, FrankaTerms
from sims.franka.bodies import ArmBodies
from sims.franka.scenario import Scenario, StaticBox

#: Braking gain k_b [1/s] of the last fallback link (ẍ = −k_b ẋ).
BRAKE_GAIN = 20.0
#: A fading correction below this [N, N m] counts as gone.
FADE_FLOOR = 1e-3
_ZERO36 = np.zeros((3, 6))
_GAVE_UP = (STATUS_RELAXED, STATUS_BRAKE)  # QP statuses where the hard rows were not all held


@dataclass(frozen=True)
class Obstacle:
    """An obstacle box: name, shape and its motion in W (:mod:`sims.franka.motion`)."""

    name: str
    shape: ConvexPolytope
    motion: StaticBox

    def at(self, t: float) -> Array:
        """Centre in W at time t [s]."""
        return self.motion.state(t).position


@dataclass(frozen=True)
class PairRow:
    """One pair's values at one step (h = +inf, not imposed, where the pre-filter skipped it)."""

    h: float
    alpha: float
    alpha0: float
    d_min: float
    active: bool
    latched: bool
    lf: float
    lg: Array


@dataclass(frozen=True)
class ControlStep:
    """Output of one step: torques [N m], wrenches [N, N m], per-pair rows, QP solution and timings [s].

    ``rows`` follow :attr:`Controller.pairs`; ``solution`` is None without the CBF; ``fading`` marks steps
    where a previous correction is fading out.
    """

    tau: Array
    tau_nominal: Array
    wrench: Array
    wrench_ref: Array
    terms: FrankaTerms
    rows: list[PairRow]
    solution: QpSolution | None
    fading: bool
    model_time: float
    barrier_time: float
    qp_time: float
    total_time: float


#: What pair p's barrier perceives of its obstacle's velocity [m/s] given the body's and the obstacle's true
#: velocities (W frame); None = the truth (sims.eval.noise.VelocityNoise has this signature).
Perception = Callable[[int, Array, Array], Array]

_SKIPPED = PairRow(math.inf, math.inf, 0.0, math.inf, False, False, 0.0, np.zeros(6))


class Controller:
    """The control law of the module docstring.

    Parameters
    ----------
    sc : Scenario
    model : FrankaModel
        The generated Franka terms.
    use_cbf : bool
        Apply the CBF-QP; otherwise τ* = τ (the barriers are still evaluated, for the logs).
    perception : Perception, optional
        The obstacle velocity each pair's barrier sees (velocity noise of issue 11, :mod:`sims.eval.noise`);
        default the true one. The QP's obstacle drift (its actual rates), the plant and the referee keep
        the truth.
    """

    def __init__(self, sc: Scenario, model: FrankaModel, use_cbf: bool = True,
                 perception: Perception | None = None) -> None:
        self.sc, self.model, self.use_cbf = sc, model, use_cbf
        self.perception = perception
        self.arm = ArmBodies(sc.arm.body_names, sc.block.size)
        self.obstacles = [Obstacle(o.name, ConvexPolytope.box(*o.size), o) for o in sc.obstacle_list]
        self._obs_radius = [float(0.5 * np.linalg.norm(o.size)) for o in sc.obstacle_list]
        tr = sc.trigger
        #: (body index, obstacle index) of every pair, body-major
        self.pair_index = [(i, j) for i in range(len(self.arm.bodies)) for j in range(len(self.obstacles))]
        self.pairs = tuple(f"{self.arm.bodies[i].name}/{self.obstacles[j].name}" for i, j in self.pair_index)
        self.barriers = []
        baseline = sc.barrier.kind != "dp"
        for i, j in self.pair_index:
            cbf: DirectionalProjectionCbf3D | DistanceHocbf3D | CollisionConeCbf3D | MinScalingHocbf3D
            radii = (self.arm.bodies[i].radius, self._obs_radius[j])
            # the baselines are imposed at every step: eq. 36's pass-through never switches them off
            if sc.barrier.kind == "distance_hocbf":
                cbf = DistanceHocbf3D(*radii, sc.barrier.gamma1, margin=sc.barrier.margin)
            elif sc.barrier.kind == "c3bf":
                cbf = CollisionConeCbf3D(*radii, margin=sc.barrier.margin)
            elif sc.barrier.kind == "min_scaling_hocbf":
                cbf = MinScalingHocbf3D(self.arm.bodies[i].shape, self.obstacles[j].shape, sc.barrier.gamma1,
                                        alpha0=sc.barrier.alpha0, kappa=sc.barrier.kappa)
            else:
                cbf = DirectionalProjectionCbf3D(
                    self.arm.bodies[i].shape, self.obstacles[j].shape, sc.cbf.kappa, sc.alpha0,
                    v_floor=sc.cbf.v_floor, alpha0_rate=sc.cbf.alpha0_rate, hull_tol=sc.cbf.hull_tol,
                    padding=sc.cbf.padding, gradients=sc.gradients, kink_angle=sc.cbf.kink_angle)
            self.barriers.append(LatchedBarrier(cbf, sc.alpha0, tr.release_cosine, tr.release_speed,
                                                mode="centroid" if baseline else tr.mode))
        #: the QP's tightening ε of h: ``cbf.h_margin`` for the DP-CBF (the baseline has its own margin)
        self._h_margin = 0.0 if baseline else sc.cbf.h_margin
        qp = sc.qp
        self._bound = qp.wrench_max
        sides = 2**MAX_PLANES if sc.cbf.kink_angle > 0 else 0  # one-sided rows per pair at most
        self.qp = CbfQpController(-self._bound, self._bound, weights=qp.weights, gamma=qp.gamma,
                                  max_constraints=len(self.pairs) * (1 + sides), slack_linear=qp.slack_linear,
                                  slack_quadratic=qp.slack_quadratic)
        k1, k2 = sc.task.k1, sc.task.k2
        self._kp, self._kd = 1.0 + k1 * k2, k1 + k2
        self._fade = math.exp(-sc.dt / qp.fade_time) if qp.fade_time > 0 else 0.0
        self._correction = np.zeros(6)
        self._t = 0.0

    def nominal_torque(self, terms: FrankaTerms, q: Array, dq: Array, q_d: Array, dq_d: Array,
                       ddq_d: Array) -> Array:
        """Backstepping joint torque of eq. 43 [N m]."""
        return terms.mass @ (-self._kp * (q - q_d) - self._kd * (dq - dq_d) + ddq_d) + terms.nle

    def candidates(self, terms: FrankaTerms, q: Array, t: float) -> list[int]:
        """Pairs whose bounding spheres are within ``arm.prefilter_distance`` (module docstring)."""
        c = self.arm.centres(terms, q)
        lim = self.sc.arm.prefilter_distance
        centre = [o.at(t) for o in self.obstacles]
        out = []
        for p, (i, j) in enumerate(self.pair_index):
            gap = float(np.linalg.norm(c[i] - centre[j])) - self.arm.bodies[i].radius \
                - self._obs_radius[j]
            if gap <= lim:
                out.append(p)
            else:
                self.barriers[p].imposed = False  # a skipped pair starts a new activation
        return out

    def step(self, q: Array, dq: Array, q_d: Array, dq_d: Array, ddq_d: Array,
             t: float | None = None) -> ControlStep:
        """One control step at the measured state at time t [s] (module docstring)."""
        t = self._t if t is None else t
        self._t = t + self.sc.dt
        t0 = time.perf_counter()
        terms = self.model.evaluate(q, dq)
        t1 = time.perf_counter()
        tau = self.nominal_torque(terms, q, dq, q_d, dq_d, ddq_d)
        f_ref = terms.jbar.T @ tau
        tb = time.perf_counter()
        cand = self.candidates(terms, q, t)
        bodies = sorted({self.pair_index[p][0] for p in cand})
        kin = dict(zip(bodies, self.arm.kinematics(terms, q, dq, bodies), strict=True))
        evs: dict[int, tuple[CbfEvaluation, bool]] = {}
        obs = {j: self.obstacles[j].motion.state(t) for j in {self.pair_index[p][1] for p in cand}}
        for p in cand:
            i, j = self.pair_index[p]
            k, o = kin[i], obs[j]
            v_o = o.velocity if self.perception is None else self.perception(p, k.vel, o.velocity)
            ev = self.barriers[p].evaluate(k.pos, k.rot, k.vel, o.position, np.eye(3), v_o, omega_a=k.omega)
            evs[p] = (ev, self.barriers[p].latched_only)
        t2 = time.perf_counter()
        rows = [_SKIPPED] * len(self.pairs)
        sol, fading = None, False
        imposed = [p for p in cand if evs[p][0].active]
        if imposed:  # the rows' affine maps, once per step (module docstring, item 4)
            g_common = terms.jbar @ terms.lam_inv  # M⁻¹ Jᵀ (7, 6)
            qdd0 = np.linalg.solve(terms.mass, terms.null @ tau - terms.nle)  # q̈ at F = 0
        extra: list[tuple[float, float, Array]] = []  # (h, L_f h, L_g h) of the one-sided rows
        for p, (ev, latched) in evs.items():
            lf, lg = 0.0, np.zeros(6)
            if ev.active:
                k = kin[self.pair_index[p][0]]
                jv = k.jac[:3]
                drift = BodyRates(k.vel, k.omega, jv @ qdd0 + k.bias)
                inp = BodyRates(_ZERO36, _ZERO36, jv @ g_common)
                o = obs[self.pair_index[p][1]]  # its actual rates: ṙ_o = v_o, ω_o = 0, v̇_o = a_o
                o_rates = BodyRates(o.velocity, np.zeros(3), o.acceleration)
                lf, lg = lie_derivatives(ev, drift, o_rates, inp)
                gw = getattr(ev, "omega_gradient_a", None)  # MinScalingEvaluation only
                if gw is not None:  # h depends on ω_A (min-scaling HOCBF): + ⟨∂h/∂ω_A, J_ω q̈ + J̇_ω q̇⟩
                    jw = k.jac[3:]
                    lf += float(gw @ (jw @ qdd0 + k.bias_angular))
                    lg = lg + gw @ (jw @ g_common)
                for i in range(len(ev.one_sided)):  # kink rows: same h and α̇0, each side's gradient
                    extra.append((ev.h, *lie_derivatives(ev.side(i), drift, o_rates, inp)))
            rows[p] = PairRow(ev.h, ev.alpha, ev.alpha0, ev.d_min, ev.active, latched, lf, lg)
        if self.use_cbf:
            brake = terms.lam @ (-BRAKE_GAIN * terms.twist) + terms.mu + terms.p
            margin = self._h_margin
            qh = [rows[p].h for p in imposed] + [e[0] for e in extra]
            qlf = [rows[p].lf for p in imposed] + [e[1] for e in extra]
            qlg = [rows[p].lg for p in imposed] + [e[2] for e in extra]
            sol = self.qp.solve(f_ref, [h - margin for h in qh], qlf, np.array(qlg).reshape(len(qh), 6),
                                [True] * len(qh), u_brake=brake)
            if extra and sol.status in _GAVE_UP:  # kink rows only where they can be held: retry without
                n = len(imposed)
                alt = self.qp.solve(f_ref, [h - margin for h in qh[:n]], qlf[:n],
                                    np.array(qlg[:n]).reshape(n, 6), [True] * n, u_brake=brake)
                if alt.status not in _GAVE_UP:
                    sol = alt
            f = sol.u
            if imposed:
                self._correction = f - f_ref
            else:
                self._correction *= self._fade
                fading = bool(np.any(np.abs(self._correction) > FADE_FLOOR))
                f = np.clip(f + self._correction, -self._bound, self._bound)
            tau_star = terms.jac.T @ f + terms.null @ tau
        else:
            f, tau_star = f_ref, tau
        t3 = time.perf_counter()
        return ControlStep(tau_star, tau, f, f_ref, terms, rows, sol, fading, t1 - t0, t2 - tb, t3 - t2,
                           t3 - t0)
