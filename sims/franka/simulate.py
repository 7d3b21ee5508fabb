"""Closed loop of Simulation 2: differential-IK reference → controller (eqs. 43–45) → Pinocchio plant.

Per step k (t_k = k·dt): the controller reads the plant's (q, q̇) and the reference sample k and returns τ*;
the plant advances one step with τ* held (RK4, :mod:`sims.franka.world`); the referee measures the coal
distance between the block and the first obstacle at t_{k+1}, from Pinocchio's forward kinematics. After the
run the body referee (:mod:`sims.franka.referee`) measures every URDF collision body and the block against
every obstacle at every sample (1 kHz; ≈ 30 µs per sample and obstacle).

Barrier logs are per pair (guarded body, obstacle), in the order of ``pairs`` (``Controller.pairs``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array
from runtime.robots.franka import FrankaModel
from sims.franka.controller import Controller, Perception
from sims.franka.referee import BodyDistances, BodyReferee
from sims.franka.reference import JointReference, joint_reference
from sims.franka.scenario import Scenario
from sims.franka.world import PandaPlant, Referee

STATUS_NOMINAL = "nominal"  # without the CBF: τ* = τ of eq. 43


@dataclass
class SimResult:
    """Sampled trajectories of one run (n steps, n + 1 samples).

    Attributes
    ----------
    t : (n + 1,) [s]
    q, dq : (n + 1, 7) joint angles [rad] and rates [rad/s]
    block_pos : (n + 1, 3), block_rot : (n + 1, 3, 3) block pose in W from Pinocchio [m]
    x_ref : (n + 1, 3) arc reference x_d [m]
    distance : (n + 1,) coal signed distance block–first obstacle [m] (the referee)
    bodies : every collision body's and the block's signed distance to the nearest obstacle at each sample
        [m] (:class:`sims.franka.referee.BodyDistances`)
    obstacle_pos : (n + 1, n_obstacles, 3) obstacle centres in W [m]
    pairs : names ``body/obstacle`` of the barrier pairs
    h, alpha, alpha0, d_min : (n, P) barrier values at t_k (eqs. 36, 32, 37; d_min from the CBF's GJK);
        h = α* = d_min = +inf where the sphere pre-filter skipped the pair
    active : (n, P) constraint imposed (trigger of eq. 36, or the latch of :mod:`runtime.barriers.trigger`)
    latched : (n, P) imposed by the latch only
    fading : (n,) trigger off, the previous CBF correction still fading out (:mod:`sims.franka.controller`)
    tau, tau_nominal : (n, 7) commanded τ* (eq. 45) and nominal τ (eq. 43) [N m]
    saturated : (n,) the plant saturated τ* at the effort limits
    wrench, wrench_ref : (n, 6) F* and F = J̄ᵀτ [N, N m]
    status : (n,) QP status per step (``nominal`` without the CBF)
    guard : (n,) backup status per step (:mod:`sims.franka.gatekeeper`; ``off`` without it)
    lf, lg : (n, P), (n, P, 6) L_f h [1/s] and L_g h [1/s per N, N m] of each imposed row (eqs. 40, 44;
        α̇0 included; 0 where not imposed); L_f h + L_g h·F* + γh is the condition the QP predicts
    iterations, violation : (n,) OSQP iterations, largest CBF-row violation [1/s]
    model_time, barrier_time, qp_time, total_time : (n,) controller time per step [s]
    wall_time : whole run [s], body referee included
    referee_time : the body referee's share of it [s]
    """

    use_cbf: bool
    t: Array
    q: Array
    dq: Array
    block_pos: Array
    block_rot: Array
    x_ref: Array
    distance: Array
    bodies: BodyDistances
    obstacle_pos: Array
    pairs: tuple[str, ...]
    h: Array
    alpha: Array
    alpha0: Array
    d_min: Array
    active: Array
    latched: Array
    fading: Array
    tau: Array
    tau_nominal: Array
    saturated: Array
    wrench: Array
    wrench_ref: Array
    status: list[str]
    guard: list[str]
    lf: Array
    lg: Array
    iterations: Array
    violation: Array
    model_time: Array
    barrier_time: Array
    qp_time: Array
    total_time: Array
    effort_limit: Array
    controller_stats: dict[str, int]
    wall_time: float
    referee_time: float

    @property
    def overridden(self) -> Array:
        """(n,) the backup applied its braking torque instead of the QP's τ* (``guard`` not qp / off)."""
        return np.array([g not in ("qp", "off") for g in self.guard], dtype=bool)


def simulate(sc: Scenario, *, use_cbf: bool = True, model: FrankaModel | None = None,
             reference: JointReference | None = None,
             progress: Callable[[int, int], None] | None = None,
             perception: Perception | None = None) -> SimResult:
    """Run the scenario (module docstring); ``reference`` may be reused across runs of one scenario.
    ``perception``: the obstacle velocities the barriers see (:data:`sims.franka.controller.Perception`;
    default the true ones)."""
    wall0 = time.perf_counter()
    model = model or FrankaModel()
    ref = reference or joint_reference(sc, model)
    n, dt = sc.steps, sc.dt
    ctrl = Controller(sc, model, use_cbf=use_cbf, perception=perception)
    npair = len(ctrl.pairs)
    plant = PandaPlant(sc.q0)
    obstacles = sc.obstacle_list
    referee = Referee(sc.block.size, obstacles[0].size)
    r_obs = np.eye(3)
    t_all = ref.t
    obs_pos = np.array([[o.state(float(tk)).position for o in obstacles] for tk in t_all])

    pair_log = {k: np.zeros((n, npair)) for k in ("h", "alpha", "alpha0", "d_min", "lf")}
    active, latched = np.zeros((n, npair), dtype=bool), np.zeros((n, npair), dtype=bool)
    lg = np.zeros((n, npair, 6))
    log = {k: np.zeros(n) for k in ("violation", "model_time", "barrier_time", "qp_time", "total_time")}
    fading, saturated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    iters = np.zeros(n, dtype=int)
    q, dq = np.empty((n + 1, 7)), np.empty((n + 1, 7))
    pos, rot = np.empty((n + 1, 3)), np.empty((n + 1, 3, 3))
    dist = np.empty(n + 1)
    tau, tau_nom = np.empty((n, 7)), np.empty((n, 7))
    wr, wr_ref = np.empty((n, 6)), np.empty((n, 6))
    status: list[str] = []
    guard: list[str] = []
    gate = None
    if use_cbf and sc.backup.mode == "gatekeeper":
        from sims.franka.gatekeeper import ArmGatekeeper

        b = sc.backup
        gate = ArmGatekeeper(ctrl.arm, np.array([o.size for o in obstacles]), plant.effort_limit, dt,
                             horizon=b.horizon, margin=b.margin, gain=b.gain, sample_dt=b.sample_dt,
                             hold_dt=b.hold_dt)

    def sample(k: int) -> None:
        q[k], dq[k] = plant.q, plant.dq
        pos[k], rot[k] = plant.ee_pose()
        dist[k] = referee.distance(pos[k], rot[k], obs_pos[k, 0], r_obs)

    sample(0)
    for k in range(n):
        st = ctrl.step(plant.q, plant.dq, *ref.at(k), t=float(t_all[k]))
        for p, row in enumerate(st.rows):
            for key in ("h", "alpha", "alpha0", "d_min", "lf"):
                pair_log[key][k, p] = getattr(row, key)
            active[k, p], latched[k, p] = row.active, row.latched
            lg[k, p] = row.lg
        fading[k] = st.fading
        if st.solution is not None:
            status.append(st.solution.status)
            iters[k] = st.solution.iterations
            log["violation"][k] = st.solution.violation
        else:
            status.append(STATUS_NOMINAL)
        for key in ("model_time", "barrier_time", "qp_time", "total_time"):
            log[key][k] = getattr(st, key)
        applied = st.tau
        if gate is not None:
            t_g = time.perf_counter()
            now = [o.state(float(t_all[k])) for o in obstacles]
            applied, g = gate.filter(plant.q, plant.dq, st.terms, st.tau, now)
            guard.append(g)
            log["total_time"][k] += time.perf_counter() - t_g
        else:
            guard.append("off")
        tau[k], tau_nom[k], wr[k], wr_ref[k] = applied, st.tau_nominal, st.wrench, st.wrench_ref
        saturated[k] = plant.step(applied, dt)
        sample(k + 1)
        if progress is not None:
            progress(k + 1, n)

    t_ref = time.perf_counter()
    bodies = None
    for j, o in enumerate(obstacles):
        bj = BodyReferee(sc.block.size, o.size).trajectory(q, obs_pos[:, j], r_obs)
        bodies = bj if bodies is None else BodyDistances(bj.bodies, np.minimum(bodies.distance, bj.distance))
    assert bodies is not None
    referee_time = time.perf_counter() - t_ref
    return SimResult(
        use_cbf=use_cbf, t=t_all, q=q, dq=dq, block_pos=pos, block_rot=rot, x_ref=ref.x, distance=dist,
        bodies=bodies, obstacle_pos=obs_pos, pairs=ctrl.pairs,
        h=pair_log["h"], alpha=pair_log["alpha"], alpha0=pair_log["alpha0"], d_min=pair_log["d_min"],
        active=active, latched=latched, fading=fading, tau=tau, tau_nominal=tau_nom, saturated=saturated,
        wrench=wr, wrench_ref=wr_ref, status=status, guard=guard, lf=pair_log["lf"], lg=lg, iterations=iters,
        violation=log["violation"], model_time=log["model_time"],
        barrier_time=log["barrier_time"], qp_time=log["qp_time"], total_time=log["total_time"],
        effort_limit=plant.effort_limit, controller_stats=ctrl.qp.stats if use_cbf else {},
        wall_time=time.perf_counter() - wall0, referee_time=referee_time,
    )
