"""Scenario file of Simulation 2 (``scenario.json`` next to this module) as a validated dataclass.

Units in the file: metres, seconds, degrees for the joint angles and the arc sweep; the ``notes`` entry of
the shipped file explains every field. Frames: W = the robot base ``panda_link0`` (z up).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array
from sims.trigger import TRIGGERS
from sims.validate import nonnegative, positive, vector

DEFAULT_SCENARIO = Path(__file__).with_name("scenario.json")
#: Vertices of the largest projection of a box (a hexagon): δ = ln(6)/κ by default (eq. 22).
HEXAGON = 6


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs (see ``scenario.json`` and its ``notes``).

    Attributes
    ----------
    dt, duration : float
        Control/integration step and run length [s].
    q0 : (7,) array
        Initial joint angles [rad] (velocities start at zero).
    block_size, obstacle_size : (3,) arrays
        Full side lengths [m] of the grasped block (TCP axes) and of the cube (W axes).
    obstacle_position : (3,) array
        Cube centre in W [m] (static).
    radius, sweep, move_time : float
        Arc radius [m], swept angle [rad], duration of the motion [s].
    clik_gain, posture_gain, k1, k2 : float
        Differential-IK gains [1/s] and backstepping gains k1, k2 [1/s] of eq. 43.
    kappa, gamma, h_margin, v_floor : float
        LSE sharpness (eq. 23); Γ(h) = γ h [1/s] (eq. 41); tightening ε of the QP row (the condition is
        imposed on h − ε); speed floor of the trigger [m/s].
    hull_tol : float
        Relative tolerance of the projected 2D hulls (``runtime.geometry.hull``).
    trigger, release_cosine, release_speed : str, float, float
        Where the constraint is imposed (:mod:`sims.trigger`).
    alpha0_rate : str
        α̇0 analytic or by eq. 38.
    alpha0 : Alpha0Schedule
        α0 = exp(−τ d_min) + δ (eq. 37), τ [1/m].
    force_max, moment_max : float
        Box on the task wrench [N], [N m].
    weights : (6,) array
        Diagonal of W in ‖F − F_ref‖²_W.
    fade_time : float
        Time constant [s] of the fade-out of the CBF correction where the constraint is not imposed.
    slack_linear, slack_quadratic : float
        Penalties of the relaxed QP (``runtime.control.cbf_qp``).
    raw : dict
        The file as read.
    """

    dt: float
    duration: float
    q0: Array
    block_size: Array
    obstacle_size: Array
    obstacle_position: Array
    radius: float
    sweep: float
    move_time: float
    clik_gain: float
    posture_gain: float
    k1: float
    k2: float
    kappa: float
    gamma: float
    h_margin: float
    v_floor: float
    hull_tol: float
    trigger: str
    release_cosine: float
    release_speed: float
    alpha0_rate: str
    alpha0: Alpha0Schedule
    force_max: float
    moment_max: float
    weights: Array
    fade_time: float
    slack_linear: float
    slack_quadratic: float
    raw: dict[str, Any]

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def wrench_max(self) -> Array:
        """(6,) bound on |F_i|: force then moment components."""
        return np.r_[np.full(3, self.force_max), np.full(3, self.moment_max)]


def load_scenario(path: Path | str = DEFAULT_SCENARIO, *, duration: float | None = None) -> Scenario:
    """Read and validate a scenario file; ``duration`` [s] overrides the file's value."""
    raw = json.loads(Path(path).read_text())
    task, cbf, qp = raw["task"], raw["cbf"], raw["qp"]
    kappa = positive("cbf.kappa", cbf["kappa"])
    delta = math.log(HEXAGON) / kappa if cbf.get("delta") is None else float(cbf["delta"])
    trigger = str(cbf.get("trigger", "centroid"))
    if trigger not in TRIGGERS:
        raise ValueError(f"scenario: cbf.trigger must be one of {TRIGGERS}, got {trigger!r}")
    rate = str(cbf.get("alpha0_rate", "analytic"))
    if rate not in ("analytic", "finite_difference"):
        raise ValueError(f"scenario: cbf.alpha0_rate must be 'analytic' or 'finite_difference', got {rate!r}")
    return Scenario(
        dt=positive("dt", raw["dt"]),
        duration=positive("duration", raw["duration"] if duration is None else duration),
        q0=np.radians(vector("robot.q0_deg", raw["robot"]["q0_deg"], 7)),
        block_size=vector("block.size", raw["block"]["size"], 3, positive=True),
        obstacle_size=vector("obstacle.size", raw["obstacle"]["size"], 3, positive=True),
        obstacle_position=vector("obstacle.position", raw["obstacle"]["position"], 3),
        radius=positive("task.radius", task["radius"]),
        sweep=math.radians(float(task["sweep_deg"])),
        move_time=positive("task.move_time", task["move_time"]),
        clik_gain=positive("task.clik_gain", task["clik_gain"]),
        posture_gain=positive("task.posture_gain", task["posture_gain"]),
        k1=positive("task.k1", task["k1"]),
        k2=positive("task.k2", task["k2"]),
        kappa=kappa,
        gamma=positive("cbf.gamma", cbf["gamma"]),
        h_margin=nonnegative("cbf.h_margin", cbf.get("h_margin", 0.0)),
        v_floor=positive("cbf.v_floor", cbf["v_floor"]),
        hull_tol=positive("cbf.hull_tol", cbf["hull_tol"]),
        trigger=trigger,
        release_cosine=float(cbf.get("release_cosine", 0.0)),
        release_speed=nonnegative("cbf.release_speed", cbf.get("release_speed", 0.0)),
        alpha0_rate=rate,
        alpha0=Alpha0Schedule(tau=positive("cbf.tau", cbf["tau"]), delta=delta),
        force_max=positive("qp.force_max", qp["force_max"]),
        moment_max=positive("qp.moment_max", qp["moment_max"]),
        weights=vector("qp.weights", qp["weights"], 6, positive=True),
        fade_time=nonnegative("qp.fade_time", qp["fade_time"]),
        slack_linear=positive("qp.slack_linear", qp["slack_linear"]),
        slack_quadratic=positive("qp.slack_quadratic", qp["slack_quadratic"]),
        raw=raw,
    )
