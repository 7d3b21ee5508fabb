"""Scenario schema of Simulation 2 (``scenario.json`` next to this module, variants via ``extends``).

The shared sections (``cbf``: :class:`sims.config.SpatialCbfConfig`, ``qp``, ``trigger``, ``dt``,
``duration``) are documented in :mod:`sims.config.sections`; this module adds the robot, the block, the
obstacle and the task. Units in the file: metres, seconds, degrees for the joint angles and the arc sweep.

Frames: W = the robot base ``panda_link0`` (z up). The block's centroid and axes are the TCP frame
``panda_hand_tcp`` (block x along TCP x, the block's y side between the fingers along TCP y); the cube is
axis-aligned in W. At the shipped q0 the TCP is at (0.307, 0, 0.487) m with axes diag(1, −1, −1).

Shipped values that depart from the defaults, both measured: ``cbf.delta`` = 0.5 is a margin (with the
default ln(6)/κ the block touches the cube); ``cbf.hull_tol`` = 0.005 drops projected edges shorter than
0.5 % of the hull's bounding-box diagonal, which removes the LogSumExp artefact of near-degenerate hexagons
(velocity almost parallel to a box face) that makes α* locally maximal there and traps the CBF-QP.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array
from sims.config import (
    QpConfig,
    ScenarioBase,
    ScenarioError,
    SpatialCbfConfig,
    Vector,
    choice,
    number,
    vector,
)
from sims.config.validate import Bounds
from sims.franka.motion import ObstacleState, obstacle_state

DEFAULT_SCENARIO = Path(__file__).with_name("scenario.json")
#: Vertices of the largest projection of a box (a hexagon): the N of the default δ = ln(N)/κ (eq. 22).
HEXAGON = 6


@dataclass(frozen=True, kw_only=True)
class Robot:
    """The Panda's initial configuration (section ``robot``); joint velocities start at zero.

    Attributes
    ----------
    q0_deg : (7,) array
        Initial joint angles [deg].
    """

    q0_deg: Vector = vector(7)


@dataclass(frozen=True, kw_only=True)
class Box:
    """An axis-aligned box (sections ``block``, in TCP axes, and ``obstacle``, in W axes).

    Attributes
    ----------
    size : (3,) array
        Full side lengths [m], > 0.
    """

    size: Vector = vector(3, gt=0.0)


def _zero3() -> Vector:
    z = np.zeros(3)
    z.flags.writeable = False
    return z


@dataclass(frozen=True, kw_only=True)
class StaticBox(Box):
    """An obstacle (section ``obstacle``, entries of ``more_obstacles``): a :class:`Box`, axis-aligned in W,
    translating from ``position`` with ``velocity`` turning about W z at ``omega`` (closed form in
    :mod:`sims.franka.motion`; ω = 0: position + t·velocity).

    Attributes
    ----------
    position : (3,) array
        Centre in W at t = 0 [m].
    velocity : (3,) array
        Velocity in W at t = 0 [m/s] (default 0: static).
    omega : float
        Turn rate of the velocity about W z [rad/s] (default 0: constant velocity; ≠ 0: a circular arc of
        radius |velocity_xy| / |omega|; the box itself does not rotate).
    name : str
        Name in the metrics (unique; default ``cube``).
    """

    position: Vector = vector(3)
    velocity: Vector = dataclasses.field(default_factory=_zero3, metadata={"bounds": Bounds(), "length": 3})
    omega: float = number(0.0)
    name: str = "cube"

    def state(self, t: float) -> ObstacleState:
        """Centre, velocity and acceleration in W at time t [s] (:mod:`sims.franka.motion`)."""
        return obstacle_state(self.position, self.velocity, self.omega, t)


#: Guarded body sets of section ``arm``: every body with control authority, or the block alone (the paper).
GUARDS = ("all", "block")


@dataclass(frozen=True, kw_only=True)
class ArmConfig:
    """Which bodies carry barriers (section ``arm``, issue 15; :mod:`sims.franka.bodies`).

    Attributes
    ----------
    guard : {"all", "block"}
        ``"all"``: the block, the hand, both fingers and links 1–7, each an oriented box around its URDF
        collision geometry; ``"block"``: the carried block alone (the paper's Simulation 2).
    prefilter_distance : float
        A body–obstacle pair is evaluated only while their bounding spheres are at most this far apart
        [m] (≥ 0).
    """

    guard: str = choice(GUARDS, default="all")
    prefilter_distance: float = number(0.2, ge=0.0)

    @property
    def body_names(self) -> tuple[str, ...]:
        from sims.franka.bodies import ALL_BODIES, BLOCK

        return ALL_BODIES if self.guard == "all" else (BLOCK,)


#: Barrier kinds of section ``barrier``: the 3D DP-CBF, or a bounding-sphere baseline of issue 11.
BARRIER_KINDS = ("dp", "distance_hocbf", "c3bf", "min_scaling_hocbf")


@dataclass(frozen=True, kw_only=True)
class FrankaBarrierConfig:
    """Which barrier each guarded body–obstacle pair gets (section ``barrier``; issue 11 baselines).

    Attributes
    ----------
    kind : {"dp", "distance_hocbf", "c3bf", "min_scaling_hocbf"}
        ``"dp"``: the 3D directional projection CBF of section ``cbf`` (eqs. 33–38), the default.
        ``"distance_hocbf"``: the distance of bounding spheres (each box's half diagonal) as a second-order
        HOCBF ψ1 = ḣ + γ1 h (:mod:`runtime.barriers.baselines.distance_hocbf3d`). ``"c3bf"``: the
        collision-cone CBF on the same spheres (:mod:`runtime.barriers.baselines.collision_cone3d`). Both
        are imposed at every step on the pairs the pre-filter keeps, ignore ``cbf`` and ``trigger``, and
        the QP's γ is their class-K gain. ``"min_scaling_hocbf"``: baseline (c), h = α̃ − α0 of the
        LogSumExp-padded minimum scaling of the full boxes as the HOCBF ψ = ḣ + γ1 h
        (:mod:`runtime.barriers.baselines.min_scaling_hocbf3d`), imposed in the same way.
    gamma1 : float
        γ1 [1/s] of the HOCBFs, > 0 (not used by ``c3bf``).
    margin : float
        Clearance [m] added to the spheres' radii, ≥ 0 (sphere baselines only).
    kappa : float
        κ of eq. 23 for ``min_scaling_hocbf``, in (0, 1e10] (δ = ln 6/κ for boxes).
    alpha0 : float
        Threshold α0 ≥ 1 on α̃ for ``min_scaling_hocbf``.
    """

    kind: str = choice(BARRIER_KINDS, default="dp")
    gamma1: float = number(5.0, gt=0.0)
    margin: float = number(0.0, ge=0.0)
    kappa: float = number(20.0, gt=0.0, le=1e10)
    alpha0: float = number(1.02, ge=1.0)


#: Modes of section ``backup``.
BACKUP_MODES = ("off", "gatekeeper")


@dataclass(frozen=True, kw_only=True)
class FrankaBackupConfig:
    """The certified brake-and-hold backup of :mod:`sims.franka.gatekeeper` (section ``backup``, a
    departure from the paper).

    Attributes
    ----------
    mode : {"off", "gatekeeper"}
        ``"off"``: the CBF-QP alone (the default); ``"gatekeeper"``: every applied torque keeps a certified
        brake-and-hold plan.
    horizon : float
        How long a plan must stay clear [s], > 0.
    margin : float
        Clearance a plan must keep [m], ≥ 0.
    gain : float
        Braking gain k [1/s] of q̈ = −k q̇, > 0.
    sample_dt, hold_dt : float
        Sample spacing of the certificate while braking and while holding [s], > 0.
    """

    mode: str = choice(BACKUP_MODES, default="off")
    horizon: float = number(4.0, gt=0.0)
    margin: float = number(0.01, ge=0.0)
    gain: float = number(10.0, gt=0.0)
    sample_dt: float = number(0.02, gt=0.0)
    hold_dt: float = number(0.05, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class Task:
    """The reference motion and the nominal controller (section ``task``).

    The arc lies in the horizontal plane through the initial block centre p0, with centre p0 − radius·x_W,
    swept counter-clockwise (seen from above) by ``sweep_deg`` with a quintic time law over ``move_time``,
    then held; for the shipped values it passes 0.029 m from the cube centre.

    Attributes
    ----------
    radius : float
        Arc radius [m], > 0.
    sweep_deg : float
        Swept angle [deg].
    move_time : float
        Duration of the motion [s], > 0.
    clik_gain, posture_gain : float
        Gains [1/s] of the differential IK that gives q_d (``sims.franka.reference``), > 0.
    k1, k2 : float
        Backstepping gains [1/s] of eq. 43, > 0.
    """

    radius: float = number(gt=0.0)
    sweep_deg: float = number()
    move_time: float = number(gt=0.0)
    clik_gain: float = number(gt=0.0)
    posture_gain: float = number(gt=0.0)
    k1: float = number(gt=0.0)
    k2: float = number(gt=0.0)


@dataclass(frozen=True, kw_only=True)
class FrankaQpConfig(QpConfig):
    """The CBF-QP of Simulation 2 (section ``qp``) on the task wrench F = (force [N], moment [N m]) at the
    TCP in W axes (eq. 44): the fields of :class:`sims.config.QpConfig` and

    Attributes
    ----------
    weights : (6,) array
        Diagonal of W in ‖F − F_ref‖²_W, > 0.
    force_max, moment_max : float
        Box |F_i| ≤ force_max [N] (force rows), ≤ moment_max [N m] (moment rows), > 0.
    fade_time : float
        Where the constraint is not imposed, the last CBF correction fades out with this time constant
        [s] (≥ 0; 0: it vanishes in one step).
    """

    weights: Vector = vector(6, gt=0.0)
    force_max: float = number(gt=0.0)
    moment_max: float = number(gt=0.0)
    fade_time: float = number(ge=0.0)

    @property
    def wrench_max(self) -> Array:
        """(6,) bound on |F_i|: force then moment components [N], [N m]."""
        bound: Array = np.r_[np.full(3, self.force_max), np.full(3, self.moment_max)]
        return bound


@dataclass(frozen=True, kw_only=True)
class Scenario(ScenarioBase):
    """Everything one run of Simulation 2 needs (sections of :class:`sims.config.ScenarioBase` and these).

    ``dt`` is the 1 kHz torque-control and integration step (RK4 plant with zero-order hold).

    Attributes
    ----------
    robot : Robot
    block : Box
        The grasped block, centred at the TCP, sides along the TCP axes.
    obstacle : StaticBox
        The cube, axis-aligned in W (static unless it has a velocity).
    more_obstacles : tuple of StaticBox, optional
        Further obstacles, each against every guarded body.
    arm : ArmConfig
        The guarded bodies (default: all).
    barrier : FrankaBarrierConfig
        The DP-CBF (default) or a baseline of issue 11.
    backup : FrankaBackupConfig
        The certified brake-and-hold backup (default off).
    task : Task
    cbf : SpatialCbfConfig
        The 3D DP-CBF (eqs. 33–38), one per guarded body and obstacle.
    qp : FrankaQpConfig
    """

    robot: Robot
    block: Box
    obstacle: StaticBox
    task: Task
    cbf: SpatialCbfConfig
    qp: FrankaQpConfig
    more_obstacles: tuple[StaticBox, ...] | None = None
    arm: ArmConfig = dataclasses.field(default_factory=ArmConfig)
    barrier: FrankaBarrierConfig = dataclasses.field(default_factory=FrankaBarrierConfig)
    backup: FrankaBackupConfig = dataclasses.field(default_factory=FrankaBackupConfig)

    @property
    def obstacle_list(self) -> tuple[StaticBox, ...]:
        """Every obstacle: ``obstacle`` then ``more_obstacles``."""
        return (self.obstacle, *(self.more_obstacles or ()))

    def check(self, path: str) -> None:
        super().check(path)
        names = [o.name for o in self.obstacle_list]
        if len(set(names)) != len(names):
            raise ScenarioError(f"{path}.more_obstacles" if path else "more_obstacles",
                                "obstacle names must be unique", names)

    @property
    def alpha0(self) -> Alpha0Schedule:
        """α0 schedule of eq. 37; δ defaults to ln(6)/κ (box projections are at most hexagons)."""
        return self.cbf.alpha0(HEXAGON)

    @property
    def q0(self) -> Array:
        """(7,) initial joint angles [rad] (a new array each call)."""
        q0: Array = np.radians(self.robot.q0_deg)
        return q0

    @property
    def sweep(self) -> float:
        """Swept angle of the arc [rad]."""
        return math.radians(self.task.sweep_deg)



def load_scenario(path: Path | str = DEFAULT_SCENARIO, *, duration: float | None = None) -> Scenario:
    """Read and validate a scenario file (``extends`` resolved); ``duration`` [s] overrides the file's value.

    Raises :class:`sims.config.ScenarioError` (a ``ValueError``) naming the offending key.
    """
    return Scenario.load(path, duration=duration)
