"""Closed loop of Simulation 1: nominal tracker → CBF-QP filter → unicycle, with pymunk as referee.

Per step k (t_k = k·dt, dt = 10 ms):

1. sample the obstacles at t_k (closed form, :mod:`sims.mobile.obstacles`);
2. u_ref from the line tracker (:mod:`sims.mobile.nominal`);
3. with the CBF: evaluate one DP-CBF per obstacle (eqs. 36, 37, 42) and solve the CBF-QP (eq. 41) with the
   braking law as the last fallback; without it: u = u_ref clipped to the input bounds (the barriers are
   still evaluated, for the plots only);
4. integrate the unicycle over [t_k, t_k+1] (RK4, zero-order hold) and move the pymunk bodies there; pymunk
   reports contacts at t_k+1.

The α̇0 term of eq. 40 depends on the robot's heading rate, i.e. on the input u1 being chosen, but
``CbfEvaluation`` carries α̇0 as one number. As with the paper's eq. 38, the previous step's u1 is passed
(``heading_rate_a``); the constraint is then off by (∂α̇0/∂ω_A)·(u1 − u1_prev), which is O(dt) for a
continuous input and matters only where α0 changes, i.e. close to the obstacle. The same argument is the
extended state ω_A of the min-scaling HOCBF baseline (``barrier.kind = "min_scaling_hocbf"``, its ω̇_A =
(u1 − ω_A)/dt over this dt).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.barriers.barrier import Array, CbfEvaluation
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.trigger import LatchedBarrier
from runtime.control import BodyState, CbfQpController, ObstacleTerm
from sims.mobile.gatekeeper import Gatekeeper, ObstacleNow
from sims.mobile.scenario import Scenario
from sims.mobile.unicycle import barrier_rates, body_state, rk4_step
from sims.mobile.world import World

STATUS_NOMINAL = "nominal"  # no CBF: clipped u_ref applied

#: What the controller perceives of obstacle j's velocity [m/s] given the robot's and the obstacle's true
#: velocities (W frame); None = the truth. Used by the barriers and the gatekeeper alike (sims.eval.noise).
Perception = Callable[[int, Array, Array], Array]

BarrierFactory = Callable[[Scenario, int], Any]  # an object with evaluate() and distance() (runtime.barriers)


def default_barrier(sc: Scenario, j: int) -> Any:
    """DP-CBF between the robot and obstacle j (eq. 36 trigger, or latched: ``runtime.barriers.trigger``),
    or the baseline named by ``barrier.kind`` (:mod:`sims.mobile.baselines`)."""
    if sc.barrier.kind != "dp":
        from sims.mobile.baselines import baseline_barrier

        return baseline_barrier(sc, j)
    cbf = DirectionalProjectionCbf2D(sc.robot.shape, sc.obstacles[j].shape, sc.alpha0, sc.cbf.v_floor,
                                     smoothing=sc.cbf.smoothing, alpha0_rate=sc.cbf.alpha0_rate,
                                     gradients=sc.gradients, couple_heading_rate=sc.cbf.couple_heading_rate)
    tr = sc.trigger
    latched = tr.mode == "latched"
    return LatchedBarrier(cbf, sc.alpha0, tr.release_cosine, tr.release_speed) if latched else cbf


@dataclass
class SimResult:
    """Sampled trajectories of one run. k = number of obstacles, n = number of steps.

    Attributes
    ----------
    t : (n + 1,) sample times [s]
    state : (n + 1, 4) robot (x [m], y [m], θ [rad], v [m/s])
    obstacles : (n + 1, k, 3) obstacle (x [m], y [m], heading [rad])
    u, u_ref : (n, 2) applied and nominal inputs (u1 [rad/s], u2 [m/s²])
    h, alpha, alpha0 : (n, k) barrier values at t_k (eqs. 36, 42, 37)
    active : (n, k) trigger of each constraint at t_k
    lf, lg : (n, k), (n, k, 2) the QP's L_f h [1/s] and L_g h [per unit input, 1/s] of eq. 40 for the active
        rows (0 for inactive rows and without the CBF); L_f h + L_g h·u + γh is the condition it predicts
    d_min : (n + 1, k) exact polygon distance [m]
    contact : (n + 1, k) pymunk contact at each sample
    status : (n,) controller status per step
    guard : (n,) gatekeeper status per step (``sims.mobile.gatekeeper``; "off" without it)
    iterations : (n,) OSQP iterations
    violation : (n,) largest violation of an active CBF row at the applied u [1/s] (0 without the CBF)
    barrier_time, qp_time, total_time : (n,) seconds per step (controller only, no plant or pymunk)
    wall_time : whole run [s]
    """

    use_cbf: bool
    t: Array
    state: Array
    obstacles: Array
    u: Array
    u_ref: Array
    h: Array
    alpha: Array
    alpha0: Array
    active: Array
    lf: Array
    lg: Array
    d_min: Array
    contact: Array
    status: list[str]
    guard: list[str]
    iterations: Array
    violation: Array
    barrier_time: Array
    qp_time: Array
    total_time: Array
    contact_episodes: list[int]
    controller_stats: dict[str, int]
    wall_time: float


def make_controller(sc: Scenario, barriers: list[Any], solver: str | None = None) -> Any:
    """The CBF-QP of the scenario's ``qp`` section over ``barriers``; ``solver`` overrides ``qp.solver``
    ("osqp", "exact": :class:`CbfQpController`; "native": the one-call C step)."""
    qp, solver = sc.qp, sc.qp.solver if solver is None else solver
    if solver == "native":
        from runtime.control.native_step import NativeCbfStep2D

        return NativeCbfStep2D(barriers, qp.u_min, qp.u_max, weights=qp.weights, gamma=qp.gamma,
                               slack_linear=qp.slack_linear, slack_quadratic=qp.slack_quadratic)
    return CbfQpController(qp.u_min, qp.u_max, weights=qp.weights, gamma=qp.gamma,
                           max_constraints=len(barriers), slack_linear=qp.slack_linear,
                           slack_quadratic=qp.slack_quadratic, qp_solver=solver)


def _evaluate(ego: BodyState, terms: list[ObstacleTerm]) -> list[CbfEvaluation]:
    """The barriers alone (no-CBF runs log h and d_min too)."""
    return [
        tm.barrier.evaluate(ego.position, ego.orientation, ego.velocity, tm.state.position,
                            tm.state.orientation, tm.state.velocity, **tm.evaluate_kwargs)
        for tm in terms
    ]


def simulate(
    sc: Scenario,
    *,
    use_cbf: bool = True,
    barrier_factory: BarrierFactory = default_barrier,
    progress: Callable[[int, int], None] | None = None,
    perception: Perception | None = None,
    controller: Any = None,
) -> SimResult:
    """Run the scenario; see the module docstring for the step order. ``perception``: the obstacle
    velocities the controller sees (:data:`Perception`; default the true ones). ``controller``: called as
    ``controller(barriers)`` for an object with ``step`` and ``stats`` as ``CbfQpController`` has (default:
    :func:`make_controller` of the scenario's ``qp.solver``)."""
    wall0 = time.perf_counter()
    n, k, dt = sc.steps, len(sc.obstacles), sc.dt
    barriers = [barrier_factory(sc, j) for j in range(k)]
    qp = sc.qp
    ctrl = make_controller(sc, barriers) if controller is None else controller(barriers)
    motions = [o.motion for o in sc.obstacles]
    world = World(sc.robot.shape, [o.shape for o in sc.obstacles])
    gate = None
    if use_cbf and sc.backup.mode == "gatekeeper":
        gate = Gatekeeper(0.5 * np.array((sc.robot.length, sc.robot.width)), dt, qp.u_min, qp.u_max,
                          horizon=sc.backup.horizon, margin=sc.backup.margin,
                          velocity_window=sc.backup.velocity_window,
                          velocity_uncertainty=sc.backup.velocity_uncertainty, backend=sc.backup.solver)
    halves = [0.5 * np.array((o.length, o.width)) for o in sc.obstacles]

    t = np.arange(n + 1) * dt
    state = np.empty((n + 1, 4))
    obs = np.empty((n + 1, k, 3))
    u_log, u_ref_log = np.empty((n, 2)), np.empty((n, 2))
    h, alpha, alpha0 = np.empty((n, k)), np.empty((n, k)), np.empty((n, k))
    active = np.zeros((n, k), dtype=bool)
    lf, lg = np.zeros((n, k)), np.zeros((n, k, 2))
    d_min = np.empty((n + 1, k))
    contact = np.zeros((n + 1, k), dtype=bool)
    status: list[str] = []
    guard: list[str] = []
    iters = np.zeros(n, dtype=int)
    viol = np.zeros(n)
    t_bar, t_qp, t_tot = np.zeros(n), np.zeros(n), np.zeros(n)

    s = sc.robot.state0
    samples = [m.at(0.0) for m in motions]
    contact[0] = world.reset((s[:2], s[2]), [(o.position, o.heading) for o in samples])
    state[0] = s
    obs[0] = [(o.position[0], o.position[1], o.heading) for o in samples]
    u_prev = np.zeros(2)

    for i in range(n):
        u_ref = sc.task.tracker(s)
        ego = body_state(s)
        seen = [o.velocity if perception is None else perception(j, ego.velocity, o.velocity)
                for j, o in enumerate(samples)]
        terms = [
            ObstacleTerm(barriers[j], BodyState(position=samples[j].position, orientation=samples[j].heading,
                                               velocity=seen[j]),
                         samples[j].rates(),
                         {"heading_rate_a": float(u_prev[0]), "heading_rate_b": samples[j].heading_rate})
            for j in range(k)
        ]
        if use_cbf:
            drift, inp = barrier_rates(s)
            rec = ctrl.step(u_ref, ego, drift, inp, terms, u_brake=sc.task.tracker.brake(s))
            u = rec.u
            if gate is not None:
                t_g = time.perf_counter()
                now = [ObstacleNow(o.position, o.heading, v, o.heading_rate, hf)
                       for o, v, hf in zip(samples, seen, halves, strict=True)]
                u, g = gate.filter(s, np.asarray(u, dtype=float), now)
                guard.append(g)
                rec_total = rec.total_time + time.perf_counter() - t_g
            else:
                guard.append("off")
                rec_total = rec.total_time
            status.append(rec.status)
            iters[i] = rec.iterations
            viol[i] = rec.max_violation
            t_bar[i], t_qp[i], t_tot[i] = rec.barrier_time, rec.qp_time, rec_total
            h[i], alpha[i], alpha0[i] = rec.h, rec.alpha, rec.alpha0
            active[i], d_min[i] = rec.active, rec.d_min
            lf[i], lg[i] = rec.lf, rec.lg
        else:
            t0 = time.perf_counter()
            evs = _evaluate(ego, terms)
            t_bar[i] = t_tot[i] = time.perf_counter() - t0
            u = np.clip(u_ref, qp.u_min, qp.u_max)
            status.append(STATUS_NOMINAL)
            guard.append("off")
            h[i], alpha[i], alpha0[i] = [e.h for e in evs], [e.alpha for e in evs], [e.alpha0 for e in evs]
            active[i], d_min[i] = [e.active for e in evs], [e.d_min for e in evs]
        u_log[i], u_ref_log[i] = u, u_ref

        s = rk4_step(s, u, dt)
        samples = [m.at(t[i + 1]) for m in motions]
        contact[i + 1] = world.step(dt, (s[:2], s[2]), [(o.position, o.heading) for o in samples])
        state[i + 1] = s
        obs[i + 1] = [(o.position[0], o.position[1], o.heading) for o in samples]
        u_prev = u
        if progress is not None:
            progress(i + 1, n)

    d_min[n] = [barriers[j].distance(s[:2], s[2], samples[j].position, samples[j].heading).distance
                for j in range(k)]  # fmt: skip
    return SimResult(
        use_cbf=use_cbf, t=t, state=state, obstacles=obs, u=u_log, u_ref=u_ref_log, h=h, alpha=alpha,
        alpha0=alpha0, active=active, lf=lf, lg=lg, d_min=d_min, contact=contact, status=status, guard=guard,
        iterations=iters, violation=viol, barrier_time=t_bar, qp_time=t_qp, total_time=t_tot,
        contact_episodes=list(world.contact_episodes), controller_stats=ctrl.stats if use_cbf else {},
        wall_time=time.perf_counter() - wall0,
    )
