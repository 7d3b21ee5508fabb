"""Scenario file of Simulation 1 (``scenario.json`` next to this module) and the objects built from it.

Units in the file: metres, seconds, degrees for the two headings (robot and line), radians per second for
angular velocities; see the ``notes`` entry of the shipped file for the meaning of every field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array
from runtime.geometry.polygon2d import rectangle
from sims.mobile.nominal import LineTracker
from sims.mobile.obstacles import CircularArcMotion
from sims.validate import positive

DEFAULT_SCENARIO = Path(__file__).with_name("scenario.json")


@dataclass(frozen=True)
class Obstacle:
    """A named rectangle (body frame, long side along body x) with its motion."""

    name: str
    shape: Array
    motion: CircularArcMotion
    color: str


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs (see ``scenario.json``)."""

    dt: float
    duration: float
    robot_shape: Array
    robot_state0: Array  # (x, y, θ, v)
    tracker: LineTracker
    obstacles: tuple[Obstacle, ...]
    alpha0: Alpha0Schedule
    gamma: float
    v_floor: float
    smoothing: float
    trigger: str
    release_cosine: float
    release_speed: float
    alpha0_rate: str
    u_min: Array
    u_max: Array
    weights: Array
    slack_linear: float
    slack_quadratic: float
    raw: dict[str, Any]

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.dt))


def _trigger(name: Any) -> str:
    from sims.trigger import TRIGGERS

    if name not in TRIGGERS:
        raise ValueError(f"scenario: cbf.trigger must be one of {TRIGGERS}, got {name!r}")
    return str(name)


def load_scenario(path: Path | str = DEFAULT_SCENARIO, *, duration: float | None = None) -> Scenario:
    """Read and validate a scenario file; ``duration`` [s] overrides the file's value."""
    raw = json.loads(Path(path).read_text())
    r, task, cbf, qp = raw["robot"], raw["task"], raw["cbf"], raw["qp"]
    dt = positive("dt", raw["dt"])
    dur = positive("duration", raw["duration"] if duration is None else duration)
    robot_state0 = np.array([*map(float, r["position"]), math.radians(float(r["heading_deg"])),
                             float(r["speed"])])
    tracker = LineTracker(
        origin=(float(task["origin"][0]), float(task["origin"][1])),
        line_heading=math.radians(float(task["heading_deg"])),
        v_des=positive("task.v_des", task["v_des"]),
        lookahead=positive("task.lookahead", task["lookahead"]),
        k_heading=positive("task.k_heading", task["k_heading"]),
        k_speed=positive("task.k_speed", task["k_speed"]),
        k_brake=positive("task.k_brake", task["k_brake"]),
    )
    obstacles = tuple(
        Obstacle(
            name=str(o["name"]),
            shape=rectangle(positive("obstacle length", o["length"]),
                            positive("obstacle width", o["width"])),
            motion=CircularArcMotion(p0=(float(o["position"][0]), float(o["position"][1])),
                                     v0=(float(o["velocity"][0]), float(o["velocity"][1])),
                                     omega=float(o.get("omega", 0.0))),
            color=str(o.get("color", "tab:blue")),
        )
        for o in raw["obstacles"]
    )
    u_min, u_max = np.array(qp["u_min"], dtype=float), np.array(qp["u_max"], dtype=float)
    if u_min.shape != (2,) or u_max.shape != (2,) or np.any(u_min >= u_max):
        raise ValueError(f"scenario: qp.u_min < qp.u_max must hold for (u1, u2), got {u_min}, {u_max}")
    return Scenario(
        dt=dt,
        duration=dur,
        robot_shape=rectangle(positive("robot length", r["length"]), positive("robot width", r["width"])),
        robot_state0=robot_state0,
        tracker=tracker,
        obstacles=obstacles,
        alpha0=Alpha0Schedule(tau=positive("cbf.tau", cbf["tau"]), delta=float(cbf["delta"])),
        gamma=positive("cbf.gamma", cbf["gamma"]),
        v_floor=positive("cbf.v_floor", cbf["v_floor"]),
        smoothing=positive("cbf.smoothing", cbf["smoothing"]),
        trigger=_trigger(cbf.get("trigger", "centroid")),
        release_cosine=float(cbf.get("release_cosine", 0.3)),
        release_speed=float(cbf.get("release_speed", 0.01)),
        alpha0_rate=str(cbf.get("alpha0_rate", "analytic")),
        u_min=u_min,
        u_max=u_max,
        weights=np.array(qp["weights"], dtype=float),
        slack_linear=positive("qp.slack_linear", qp["slack_linear"]),
        slack_quadratic=positive("qp.slack_quadratic", qp["slack_quadratic"]),
        raw=raw,
    )
