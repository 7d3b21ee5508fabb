"""Random scenes of Simulation 2 (issue 15 item 4): the shipped scene with the cube moved and resized.

One seed gives one scene, drawn with ``numpy.random.default_rng(seed)`` in a fixed order, so a seed means
the same scene on every machine. Frame W (robot base), metres, seconds.

* ``kind`` uniformly among :data:`KINDS`:

  - ``static``: the cube at rest;
  - ``moving``: constant velocity, speed U(0.03, 0.10) m/s, horizontal, at U(−45°, 45°) from the outward
    radial direction of the arc's centre through the cube, i.e. across the block's path like
    ``moving.json`` (:data:`INWARD` = 0: no inward headings, which carry the cube on towards the arm's
    base after the encounter; with half of them inward the hold witness certifies 35 instead of 39 of the
    58 moving and arc scenes of seeds 0–119);
  - ``arc``: the same speed and heading, turning at ω = ±U(0.2, 0.6) rad/s (:mod:`sims.franka.motion`);
  - ``two``: a static cube and a second static cube ``cube2`` near the end of the arc.
* The cube's edge is U(0.08, 0.16) m; its centre *at the encounter time* :data:`T_ENCOUNTER` (when the
  shipped reference passes the shipped cube) is the shipped centre (0.2, 0.19, 0.48) + U(−0.05, 0.05)³, so
  a moving cube crosses the block's path near where the shipped cube stands; its t = 0 state is that
  motion run backwards (the closed form of :mod:`sims.franka.motion` at −T_ENCOUNTER).
* ``cube2`` (kind ``two``): edge U(0.06, 0.10) m, centre (0.16, 0.31, 0.48) + U(−0.04, 0.04)³ (around the
  ``two_cubes.json`` scene's second cube).

Whether a scene can be avoided at all is decided by :mod:`sims.franka.suite.avoid`, not here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError
from sims.franka.motion import obstacle_state

KINDS = ("static", "moving", "arc", "two")
CUBE_CENTRE = (0.2, 0.19, 0.48)  # the shipped cube's centre [m]
CUBE2_CENTRE = (0.16, 0.31, 0.48)  # two_cubes.json's second cube [m]
ARC_CENTRE_XY = (0.007, 0.0)  # centre of the reference arc in the horizontal plane [m] (scenario.json)
T_ENCOUNTER = 1.5  # [s] the shipped reference passes the shipped cube
OFFSET = 0.05  # [m] half-range of the cube centre per axis
EDGE = (0.08, 0.16)  # [m] range of the cube edge
SPEED = (0.03, 0.10)  # [m/s] range of a moving cube's speed
HEADING = math.pi / 4  # [rad] half-range of the heading about the radial direction
INWARD = 0.0  # probability of a heading towards the arc centre (instead of outward)
OMEGA = (0.2, 0.6)  # [rad/s] range of |ω| of an arc
CUBE2_OFFSET = 0.04  # [m]
CUBE2_EDGE = (0.06, 0.10)  # [m]


@dataclass(frozen=True)
class FrankaScene:
    """One random scene: ``overrides`` are the scenario keys merged into ``scenario.json``."""

    seed: int
    kind: str
    overrides: dict[str, Any]

    @property
    def n_obstacles(self) -> int:
        return 1 + len(self.overrides.get("more_obstacles", []))

    def describe(self) -> dict[str, Any]:
        """JSON-ready: seed, kind, the obstacles (name, edge [m], position [m] and velocity [m/s] at t = 0,
        ω [rad/s])."""
        obs = [self.overrides["obstacle"], *self.overrides.get("more_obstacles", [])]
        return {"seed": self.seed, "kind": self.kind, "obstacles": [
            {"name": o.get("name", "cube"), "edge": o["size"][0], "position": o["position"],
             "velocity": o.get("velocity", [0.0, 0.0, 0.0]), "omega": o.get("omega", 0.0)} for o in obs]}


def _cube(edge: float, position: np.ndarray, velocity: np.ndarray | None = None, omega: float = 0.0,
          name: str | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"size": [edge] * 3, "position": [float(x) for x in position]}
    if velocity is not None:
        out["velocity"] = [float(x) for x in velocity]
        out["omega"] = float(omega)
    if name is not None:
        out["name"] = name
    return out


def generate_scene(seed: int) -> FrankaScene:
    """The scene of ``seed`` (module docstring).

    Raises
    ------
    InvalidParameterError
        ``seed`` is not an integer ≥ 0.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidParameterError("seed must be an integer >= 0", seed=seed)
    rng = np.random.default_rng(int(seed))
    kind = KINDS[int(rng.integers(len(KINDS)))]
    edge = float(rng.uniform(*EDGE))
    centre = np.asarray(CUBE_CENTRE) + rng.uniform(-OFFSET, OFFSET, 3)
    # drawn for every kind, in the same order, so that a seed's cube does not depend on its kind's branch
    speed = float(rng.uniform(*SPEED))
    heading = float(rng.uniform(-HEADING, HEADING)) + (math.pi if rng.random() < INWARD else 0.0)
    omega = float(rng.uniform(*OMEGA)) * (1.0 if rng.random() < 0.5 else -1.0)
    edge2 = float(rng.uniform(*CUBE2_EDGE))
    centre2 = np.asarray(CUBE2_CENTRE) + rng.uniform(-CUBE2_OFFSET, CUBE2_OFFSET, 3)
    if kind in ("static", "two"):
        obstacle = _cube(edge, centre)
    else:
        radial = math.atan2(centre[1] - ARC_CENTRE_XY[1], centre[0] - ARC_CENTRE_XY[0])
        v = speed * np.array([math.cos(radial + heading), math.sin(radial + heading), 0.0])
        w = omega if kind == "arc" else 0.0
        start = obstacle_state(centre, v, w, -T_ENCOUNTER)  # the motion run back to t = 0
        obstacle = _cube(edge, start.position, start.velocity, w)
    overrides: dict[str, Any] = {"obstacle": obstacle}
    if kind == "two":
        overrides["more_obstacles"] = [_cube(edge2, centre2, name="cube2")]
    return FrankaScene(int(seed), kind, overrides)
