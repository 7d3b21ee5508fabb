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

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array
from sims.config import QpConfig, ScenarioBase, SpatialCbfConfig, Vector, number, vector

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


@dataclass(frozen=True, kw_only=True)
class StaticBox(Box):
    """The static obstacle (section ``obstacle``): a :class:`Box` at a fixed place.

    Attributes
    ----------
    position : (3,) array
        Centre in W [m].
    """

    position: Vector = vector(3)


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
        The cube, axis-aligned in W.
    task : Task
    cbf : SpatialCbfConfig
        The 3D DP-CBF (eqs. 33–38) between block and cube.
    qp : FrankaQpConfig
    """

    robot: Robot
    block: Box
    obstacle: StaticBox
    task: Task
    cbf: SpatialCbfConfig
    qp: FrankaQpConfig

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
