"""Scenario schema of Simulation 1 (``scenario.json`` next to this module, variants via ``extends``).

The shared sections (``cbf``: :class:`sims.config.PlanarCbfConfig`, ``qp``, ``trigger``, ``dt``,
``duration``) are documented in :mod:`sims.config.sections`; this module adds the robot, the task and the
obstacles. Units in the file: metres, seconds, degrees for the two headings (robot and line), radians per
second for angular velocities. Frame: the world frame W (x right, y up).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array
from runtime.geometry.polygon2d import rectangle
from sims.config import PlanarCbfConfig, QpConfig, ScenarioBase, ScenarioError, Vector, choice, number, vector
from sims.mobile.nominal import LineTracker
from sims.mobile.obstacles import CircularArcMotion

DEFAULT_SCENARIO = Path(__file__).with_name("scenario.json")  # shipped settings: paper.json + departures
PAPER_SCENARIO = Path(__file__).with_name("paper.json")  # the paper's method alone (section VI-A)


@dataclass(frozen=True, kw_only=True)
class Robot:
    """The unicycle (section ``robot``): a rectangle with its long side along the heading.

    Attributes
    ----------
    length, width : float
        Side lengths [m], > 0.
    position : (2,) array
        Initial centroid in W [m].
    heading_deg : float
        Initial heading θ0 [deg].
    speed : float
        Initial forward speed v0 [m/s].
    """

    length: float = number(gt=0.0)
    width: float = number(gt=0.0)
    position: Vector = vector(2)
    heading_deg: float = number()
    speed: float = number()

    @cached_property
    def shape(self) -> Array:
        """(4, 2) body-frame vertices [m], long side along body x."""
        return rectangle(self.length, self.width)

    @property
    def state0(self) -> Array:
        """Initial unicycle state (x [m], y [m], θ [rad], v [m/s]) (a new array each call)."""
        return np.array([*self.position, math.radians(self.heading_deg), self.speed])


@dataclass(frozen=True, kw_only=True)
class Task:
    """The line to track (section ``task``) and the gains of the nominal tracker (``sims.mobile.nominal``).

    Attributes
    ----------
    origin : (2,) array
        A point of the line in W [m].
    heading_deg : float
        Direction ψ of the line [deg].
    v_des : float
        Desired forward speed [m/s], > 0.
    lookahead : float
        Look-ahead distance L [m], > 0.
    k_heading, k_speed, k_brake : float
        Heading, speed and braking gains [1/s], > 0.
    """

    origin: Vector = vector(2)
    heading_deg: float = number()
    v_des: float = number(gt=0.0)
    lookahead: float = number(gt=0.0)
    k_heading: float = number(gt=0.0)
    k_speed: float = number(gt=0.0)
    k_brake: float = number(gt=0.0)

    @cached_property
    def tracker(self) -> LineTracker:
        """The nominal look-ahead tracker of this line."""
        return LineTracker(origin=(float(self.origin[0]), float(self.origin[1])),
                           line_heading=math.radians(self.heading_deg), v_des=self.v_des,
                           lookahead=self.lookahead, k_heading=self.k_heading, k_speed=self.k_speed,
                           k_brake=self.k_brake)


@dataclass(frozen=True, kw_only=True)
class Obstacle:
    """One moving rectangle (an entry of ``obstacles``), long side along its velocity.

    Attributes
    ----------
    name : str
        Label in the metrics and plots.
    color : str
        Matplotlib colour of the plots.
    length, width : float
        Side lengths [m], > 0.
    position : (2,) array
        Initial centroid in W [m].
    velocity : (2,) array
        Initial velocity in W [m/s], non-zero (it fixes the heading).
    omega : float
        Angular velocity [rad/s] of the velocity vector and of the body (0: constant velocity).
    """

    name: str
    color: str = "tab:blue"
    length: float = number(gt=0.0)
    width: float = number(gt=0.0)
    position: Vector = vector(2)
    velocity: Vector = vector(2)
    omega: float = number(0.0)

    def check(self, path: str) -> None:
        """The velocity fixes the heading: it must not be zero."""
        if not np.any(self.velocity):
            raise ScenarioError(f"{path}.velocity", "must be non-zero (it fixes the heading)",
                                self.velocity.tolist())

    @cached_property
    def shape(self) -> Array:
        """(4, 2) body-frame vertices [m], long side along body x."""
        return rectangle(self.length, self.width)

    @cached_property
    def motion(self) -> CircularArcMotion:
        """Closed-form motion on a circular arc (``sims.mobile.obstacles``)."""
        return CircularArcMotion(p0=(float(self.position[0]), float(self.position[1])),
                                 v0=(float(self.velocity[0]), float(self.velocity[1])), omega=self.omega)


@dataclass(frozen=True, kw_only=True)
class MobileQpConfig(QpConfig):
    """The CBF-QP of Simulation 1 (section ``qp``): fields of :class:`sims.config.QpConfig` and the box.

    Attributes
    ----------
    u_min, u_max : (2,) arrays
        Bounds on (u1 [rad/s], u2 [m/s²]) = (heading rate, acceleration); u_min < u_max elementwise.
    weights : (2,) array
        Diagonal of W in ‖u − u_ref‖²_W, > 0.
    solver : {"osqp", "exact", "native"}
        ``"osqp"``: :class:`runtime.control.CbfQpController` with OSQP (the default); ``"exact"``: the same
        controller with the exact dense QP (``qp_solver="exact"``); ``"native"``: the whole step in one C
        call (:class:`runtime.control.native_step.NativeCbfStep2D`; DP-CBF barriers with the eq. 36
        trigger only), whose reference is ``"exact"``.
    """

    weights: Vector = vector(2, gt=0.0)
    solver: str = choice(("osqp", "exact", "native"), default="osqp")
    u_min: Vector = vector(2)
    u_max: Vector = vector(2)

    def check(self, path: str) -> None:
        """u_min < u_max for both inputs."""
        if np.any(self.u_min >= self.u_max):
            bound = self.u_max.tolist()
            raise ScenarioError(f"{path}.u_min", f"must be < {path}.u_max = {bound} elementwise",
                                self.u_min.tolist())


@dataclass(frozen=True, kw_only=True)
class BackupConfig:
    """The certified backup of :mod:`sims.mobile.gatekeeper` (section ``backup``, a departure from the paper).

    Attributes
    ----------
    mode : {"off", "gatekeeper"}
        ``"off"``: the CBF-QP alone, as in the paper (the default). ``"gatekeeper"``: every applied input
        keeps a backup plan certified against the obstacles' predicted motion.
    horizon : float
        Length of a certified plan [s], > 0.
    margin : float
        Clearance a plan must keep [m], ≥ 0.
    velocity_window : float
        Perceived obstacle velocities averaged over this long before predicting [s], ≥ 0 (0: the latest).
    velocity_uncertainty : float
        ε ≥ 0: the prediction is trusted only within ε·|v_B|·t at time t ahead (0: exactly).
    solver : {"numpy", "native"}
        ``"numpy"``: the certification in NumPy (the reference, the default); ``"native"``: in one C call
        (:mod:`runtime.control.unicycle_backup`; the same plans, tested step by step).
    """

    mode: str = choice(("off", "gatekeeper"), default="off")
    horizon: float = number(10.0, gt=0.0)
    margin: float = number(0.05, ge=0.0)
    velocity_window: float = number(0.0, ge=0.0)
    velocity_uncertainty: float = number(0.0, ge=0.0)
    solver: str = choice(("numpy", "native"), default="numpy")


BARRIER_KINDS = ("dp", "distance_hocbf", "c3bf", "min_scaling_hocbf")


@dataclass(frozen=True, kw_only=True)
class BarrierConfig:
    """Which barrier the CBF-QP uses (section ``barrier``; issue 11 baselines: ``sims.mobile.baselines``).

    Attributes
    ----------
    kind : {"dp", "distance_hocbf", "c3bf", "min_scaling_hocbf"}
        ``"dp"``: the directional projection CBF of section ``cbf`` (eqs. 36, 42), the default.
        ``"distance_hocbf"``: distance of covering circles as a second-order HOCBF ψ1 = ḣ + γ1 h
        (:mod:`runtime.barriers.baselines.distance_hocbf`). ``"c3bf"``: the collision-cone CBF on bounding
        circles (:mod:`runtime.barriers.baselines.collision_cone`). ``"min_scaling_hocbf"``: h = α̃ − α0 of
        the full rectangles' minimum scaling factor (problem 8, no projection) as a second-order HOCBF with
        the heading rate as an extended state (:mod:`runtime.barriers.baselines.min_scaling_hocbf`; its ω̇
        uses the scenario's ``dt``). The baselines ignore ``cbf`` and ``trigger`` (imposed at every step)
        and the QP's γ is their class-K gain.
    gamma1 : float
        γ1 [1/s] of the HOCBFs, > 0.
    circles : int
        Circles covering each obstacle for ``distance_hocbf`` (≥ 1; the robot keeps its bounding circle).
    margin : float
        Clearance [m] added to the circles' radii, ≥ 0.
    kappa : float
        LogSumExp sharpness κ of eq. 23 for ``min_scaling_hocbf``, in (0, 1e10].
    alpha0 : float
        Constant threshold α0 ≥ 1 on the padded α̃ for ``min_scaling_hocbf``.
    """

    kind: str = choice(BARRIER_KINDS, default="dp")
    gamma1: float = number(1.0, gt=0.0)
    circles: int = 1
    margin: float = number(0.0, ge=0.0)
    kappa: float = number(20.0, gt=0.0, le=1e10)
    alpha0: float = number(1.02, ge=1.0)

    def check(self, path: str) -> None:
        """At least one circle."""
        if self.circles < 1:
            raise ScenarioError(f"{path}.circles", "must be >= 1", self.circles)


@dataclass(frozen=True, kw_only=True)
class Scenario(ScenarioBase):
    """Everything one run of Simulation 1 needs (sections of :class:`sims.config.ScenarioBase` and these).

    Attributes
    ----------
    robot : Robot
    task : Task
    obstacles : tuple of Obstacle
        At least one.
    cbf : PlanarCbfConfig
        The 2D DP-CBF (eq. 42) between the robot and each obstacle.
    qp : MobileQpConfig
    backup : BackupConfig
        Optional; off by default (the paper's CBF-QP alone).
    barrier : BarrierConfig
        Optional; the DP-CBF by default, or a baseline of issue 11.
    """

    robot: Robot
    task: Task
    obstacles: tuple[Obstacle, ...]
    cbf: PlanarCbfConfig
    qp: MobileQpConfig
    backup: BackupConfig = dataclasses.field(default_factory=BackupConfig)
    barrier: BarrierConfig = dataclasses.field(default_factory=BarrierConfig)

    @property
    def alpha0(self) -> Alpha0Schedule:
        """α0 schedule of eq. 37 (δ from ``cbf.delta``, default 0: the 2D segments are exact)."""
        return self.cbf.alpha0


def load_scenario(path: Path | str = DEFAULT_SCENARIO, *, duration: float | None = None) -> Scenario:
    """Read and validate a scenario file (``extends`` resolved); ``duration`` [s] overrides the file's value.

    Raises :class:`sims.config.ScenarioError` (a ``ValueError``) naming the offending key.
    """
    return Scenario.load(path, duration=duration)
