"""Closed loop of Simulation 2: differential-IK reference → controller (eqs. 43–45) → Pinocchio plant.

Per step k (t_k = k·dt): the controller reads the plant's (q, q̇) and the reference sample k and returns τ*;
the plant advances one step with τ* held (RK4, :mod:`sims.franka.world`); the referee measures the coal
distance between the block and the cube at t_{k+1}, from Pinocchio's forward kinematics. After the run the
body referee (:mod:`sims.franka.referee`) measures every URDF collision body and the block against the cube
at every sample (1 kHz; ≈ 30 µs per sample).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runtime.barriers.barrier import Array
from runtime.robots.franka import FrankaModel
from sims.franka.controller import Controller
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
    distance : (n + 1,) coal signed distance block–cube [m] (the referee)
    bodies : every collision body's and the block's signed distance to the cube at each sample [m]
        (:class:`sims.franka.referee.BodyDistances`)
    h, alpha, alpha0, d_min : (n,) barrier values at t_k (eqs. 36, 32, 37; d_min from the CBF's GJK)
    active : (n,) constraint imposed (trigger of eq. 36, or the latch of :mod:`runtime.barriers.trigger`)
    latched : (n,) imposed by the latch only
    fading : (n,) trigger off, the previous CBF correction still fading out (:mod:`sims.franka.controller`)
    tau, tau_nominal : (n, 7) commanded τ* (eq. 45) and nominal τ (eq. 43) [N m]
    saturated : (n,) the plant saturated τ* at the effort limits
    wrench, wrench_ref : (n, 6) F* and F = J̄ᵀτ [N, N m]
    status : (n,) QP status per step (``nominal`` without the CBF)
    lf, lg : (n,), (n, 6) the QP's L_f h [1/s] and L_g h [1/s per N, N m] of its row (eqs. 40, 44; α̇0
        included; 0 without the CBF); L_f h + L_g h·F* + γh is the condition it predicts for the step
    iterations, violation, slack : (n,) OSQP iterations, largest CBF-row violation [1/s], row slack [1/s]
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
    lf: Array
    lg: Array
    iterations: Array
    violation: Array
    slack: Array
    model_time: Array
    barrier_time: Array
    qp_time: Array
    total_time: Array
    effort_limit: Array
    controller_stats: dict[str, int]
    wall_time: float
    referee_time: float


def simulate(sc: Scenario, *, use_cbf: bool = True, model: FrankaModel | None = None,
             reference: JointReference | None = None,
             progress: Callable[[int, int], None] | None = None) -> SimResult:
    """Run the scenario (module docstring); ``reference`` may be reused across runs of one scenario."""
    wall0 = time.perf_counter()
    model = model or FrankaModel()
    ref = reference or joint_reference(sc, model)
    n, dt = sc.steps, sc.dt
    ctrl = Controller(sc, model, use_cbf=use_cbf)
    plant = PandaPlant(sc.q0)
    referee = Referee(sc.block.size, sc.obstacle.size)
    p_obs, r_obs = sc.obstacle.position, np.eye(3)

    log = {k: np.zeros(n) for k in ("h", "alpha", "alpha0", "d_min", "violation", "slack", "model_time",
                                    "barrier_time", "qp_time", "total_time")}
    active = np.zeros(n, dtype=bool)
    latched, fading, saturated = (np.zeros(n, dtype=bool) for _ in range(3))
    iters = np.zeros(n, dtype=int)
    lf, lg = np.zeros(n), np.zeros((n, 6))
    q, dq = np.empty((n + 1, 7)), np.empty((n + 1, 7))
    pos, rot = np.empty((n + 1, 3)), np.empty((n + 1, 3, 3))
    dist = np.empty(n + 1)
    tau, tau_nom = np.empty((n, 7)), np.empty((n, 7))
    wr, wr_ref = np.empty((n, 6)), np.empty((n, 6))
    status: list[str] = []

    def sample(k: int) -> None:
        q[k], dq[k] = plant.q, plant.dq
        pos[k], rot[k] = plant.ee_pose()
        dist[k] = referee.distance(pos[k], rot[k], p_obs, r_obs)

    sample(0)
    for k in range(n):
        st = ctrl.step(plant.q, plant.dq, *ref.at(k))
        ev = st.evaluation
        log["h"][k], log["alpha"][k], log["alpha0"][k], log["d_min"][k] = ev.h, ev.alpha, ev.alpha0, ev.d_min
        active[k], latched[k], fading[k] = ev.active, st.extended, st.fading
        if st.record is not None:
            status.append(st.record.status)
            iters[k] = st.record.iterations
            log["violation"][k], log["slack"][k] = st.record.max_violation, float(st.record.slack[0])
            lf[k], lg[k] = st.record.lf[0], st.record.lg[0]
        else:
            status.append(STATUS_NOMINAL)
        for key in ("model_time", "barrier_time", "qp_time", "total_time"):
            log[key][k] = getattr(st, key)
        tau[k], tau_nom[k], wr[k], wr_ref[k] = st.tau, st.tau_nominal, st.wrench, st.wrench_ref
        saturated[k] = plant.step(st.tau, dt)
        sample(k + 1)
        if progress is not None:
            progress(k + 1, n)

    t_ref = time.perf_counter()
    bodies = BodyReferee(sc.block.size, sc.obstacle.size).trajectory(q, p_obs, r_obs)
    referee_time = time.perf_counter() - t_ref
    return SimResult(
        use_cbf=use_cbf, t=ref.t, q=q, dq=dq, block_pos=pos, block_rot=rot, x_ref=ref.x, distance=dist,
        bodies=bodies,
        h=log["h"], alpha=log["alpha"], alpha0=log["alpha0"], d_min=log["d_min"], active=active,
        latched=latched, fading=fading, tau=tau, tau_nominal=tau_nom, saturated=saturated, wrench=wr,
        wrench_ref=wr_ref, status=status, lf=lf, lg=lg, iterations=iters,
        violation=log["violation"], slack=log["slack"], model_time=log["model_time"],
        barrier_time=log["barrier_time"], qp_time=log["qp_time"], total_time=log["total_time"],
        effort_limit=plant.effort_limit, controller_stats=ctrl.qp.stats if use_cbf else {},
        wall_time=time.perf_counter() - wall0, referee_time=referee_time,
    )
