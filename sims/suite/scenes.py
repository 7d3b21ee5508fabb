"""Seeded random scenes for Simulation 1, in the shipped scenario format (``sims/mobile/scenario.json``).

Every scene keeps the shipped robot, task, CBF, QP, trigger, ``dt`` and ``duration`` and replaces the
obstacles by 1–3 rectangles (length 1–4 m along the velocity, width 1–3 m), speed 0.1–1.0 m/s, moving at
constant velocity or on a circular arc (``omega`` ≠ 0, :class:`sims.mobile.obstacles.CircularArcMotion`).
Each obstacle is aimed at the robot: at a meeting time t_m ∈ [4, 24] s its centroid is where the robot's
centroid is at t_m under the nominal controller alone (plus a lateral offset of at most 0.5 m), so the
nominal run collides with every scene. The encounter type is fixed by φ, the angle from the robot's
heading to the obstacle's velocity at t_m (:func:`encounter_type`):

=============  ===============  =====================================================
type           |φ| [deg]        meaning
=============  ===============  =====================================================
overtaking     [0, 15]          same direction, slower: the robot catches up from behind
converging     (15, 60]         paths merge at an acute angle
crossing       (60, 150]        paths cross from the side
head-on        (150, 180]       opposite directions
=============  ===============  =====================================================

A draw whose obstacle starts closer than :data:`INITIAL_CLEARANCE` to the robot is redrawn. Frames and
units: world frame W, metres, seconds, radians (degrees only for φ in the labels). Deterministic per seed
(``numpy.random.default_rng(seed)``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from runtime.errors import InvalidParameterError
from sims.config import build, read_scenario
from sims.mobile.obstacles import CircularArcMotion
from sims.mobile.scenario import DEFAULT_SCENARIO, Scenario
from sims.mobile.unicycle import rk4_step

KINDS = ("crossing", "head-on", "overtaking", "converging")
#: |φ| ranges [deg] of each encounter type (lower bound exclusive except for overtaking's 0).
PHI_RANGES: dict[str, tuple[float, float]] = {
    "overtaking": (0.0, 15.0), "converging": (15.0, 60.0), "crossing": (60.0, 150.0),
    "head-on": (150.0, 180.0),
}
N_OBSTACLES = (1, 3)
LENGTH, WIDTH, SPEED = (1.0, 4.0), (1.0, 3.0), (0.1, 1.0)  # [m], [m], [m/s]
T_MEET = (4.0, 24.0)  # [s]
MAX_OFFSET = 0.5  # lateral aim offset [m]
ARC_PROBABILITY = 0.5
OMEGA = (0.02, 0.1)  # |ω| of arcs [rad/s], also |ω|·t_m ≤ π/2
INITIAL_CLEARANCE = 1.0  # [m] between the robot and an obstacle at t = 0
_COLORS = ("tab:blue", "tab:green", "tab:orange")
_MAX_DRAWS = 200


@dataclass(frozen=True)
class Encounter:
    """How one obstacle was drawn.

    Attributes
    ----------
    name : str
        Obstacle name in the scenario (``o1_crossing``, ...).
    kind : str
        Encounter type (one of :data:`KINDS`), from φ.
    phi_deg : float
        Angle from the robot's heading to the obstacle's velocity at t_m [deg], in (−180, 180].
    t_meet : float
        Meeting time [s]: the obstacle's centroid is at the nominal robot's centroid (+ offset) then.
    offset : float
        Lateral aim offset [m], left of the robot's heading positive.
    speed, omega : float
        Speed [m/s] and turn rate [rad/s] (0: constant velocity).
    length, width : float
        Side lengths [m].
    """

    name: str
    kind: str
    phi_deg: float
    t_meet: float
    offset: float
    speed: float
    omega: float
    length: float
    width: float

    @property
    def motion(self) -> str:
        """``"arc"`` or ``"constant"``."""
        return "arc" if self.omega != 0.0 else "constant"


@dataclass(frozen=True)
class Scene:
    """One generated scene: the scenario data (JSON-ready, no ``extends``) and its labels."""

    seed: int
    data: dict[str, Any]
    encounters: tuple[Encounter, ...] = field(default_factory=tuple)

    def scenario(self, overrides: dict[str, Any] | None = None) -> Scenario:
        """The validated :class:`Scenario`, with ``overrides`` merged into the data (e.g. a trigger)."""
        from sims.config import merge

        data = merge(self.data, overrides) if overrides else self.data
        return build(Scenario, copy.deepcopy(data), file=f"<suite seed {self.seed}>")

    @property
    def first_kind(self) -> str:
        """Type of the obstacle that meets the robot first."""
        return min(self.encounters, key=lambda e: e.t_meet).kind


def encounter_type(phi_deg: float) -> str:
    """Encounter type of a relative heading φ [deg] (module table); any real φ, wrapped to (−180, 180]."""
    if not math.isfinite(phi_deg):
        raise InvalidParameterError("phi_deg must be finite", phi_deg=phi_deg)
    a = abs((phi_deg + 180.0) % 360.0 - 180.0)
    for kind in ("overtaking", "converging", "crossing"):
        if a <= PHI_RANGES[kind][1]:
            return kind
    return "head-on"


@lru_cache(maxsize=4)
def base_data(path: str = str(DEFAULT_SCENARIO)) -> dict[str, Any]:
    """The shipped scenario's data (``extends`` resolved); callers copy it before changing it."""
    return read_scenario(path)


@lru_cache(maxsize=4)
def nominal_trajectory(path: str = str(DEFAULT_SCENARIO)) -> np.ndarray:
    """(n + 1, 4) robot states (x [m], y [m], θ [rad], v [m/s]) under the clipped nominal input alone, as
    ``simulate(use_cbf=False)`` integrates them (obstacles do not affect it)."""
    sc = build(Scenario, copy.deepcopy(base_data(path)), file=path)
    s = sc.robot.state0
    out = np.empty((sc.steps + 1, 4))
    out[0] = s
    for i in range(sc.steps):
        s = rk4_step(s, np.clip(sc.task.tracker(s), sc.qp.u_min, sc.qp.u_max), sc.dt)
        out[i + 1] = s
    out.setflags(write=False)
    return out


def rectangle_polygon(center: Any, heading: float, length: float, width: float) -> Polygon:
    """shapely polygon of a rectangle with centroid ``center`` [m] and long side along ``heading`` [rad]."""
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = 0.5 * length, 0.5 * width
    pts = [(center[0] + c * x - s * y, center[1] + s * x + c * y)
           for x, y in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]
    return Polygon(pts)


def _draw_obstacle(rng: np.random.Generator, j: int, traj: np.ndarray, dt: float,
                   robot0: Polygon) -> tuple[dict[str, Any], Encounter]:
    """Draw obstacle j until it starts at least INITIAL_CLEARANCE from the robot."""
    for _ in range(_MAX_DRAWS):
        kind = str(rng.choice(KINDS))
        t_meet = float(rng.uniform(*T_MEET))
        length, width = float(rng.uniform(*LENGTH)), float(rng.uniform(*WIDTH))
        speed = float(rng.uniform(*SPEED))
        lo, hi = PHI_RANGES[kind]
        phi = float(rng.uniform(lo, hi)) * float(rng.choice((-1.0, 1.0)))
        offset = float(rng.uniform(-MAX_OFFSET, MAX_OFFSET))
        omega = 0.0
        if rng.random() < ARC_PROBABILITY:
            w_hi = min(OMEGA[1], 0.5 * math.pi / t_meet)
            omega = float(rng.uniform(OMEGA[0], w_hi)) * float(rng.choice((-1.0, 1.0)))
        x, y, th, _ = traj[int(round(t_meet / dt))]
        aim = np.array((x - offset * math.sin(th), y + offset * math.cos(th)))
        th_m = th + math.radians(phi)
        # v(t_m) = speed·(cos θm, sin θm) = R(ω t_m) v0, p(t_m) = p0 + displacement(v0, ω, t_m)
        a = th_m - omega * t_meet
        v0 = (speed * math.cos(a), speed * math.sin(a))
        disp = CircularArcMotion((0.0, 0.0), v0, omega).at(t_meet).position
        p0 = aim - disp
        if robot0.distance(rectangle_polygon(p0, a, length, width)) < INITIAL_CLEARANCE:
            continue
        name = f"o{j + 1}_{kind}"
        enc = Encounter(name=name, kind=encounter_type(phi), phi_deg=phi, t_meet=t_meet, offset=offset,
                        speed=speed, omega=omega, length=length, width=width)
        obs = {"name": name, "color": _COLORS[j % len(_COLORS)], "length": length, "width": width,
               "position": [float(p0[0]), float(p0[1])], "velocity": [v0[0], v0[1]], "omega": omega}
        return obs, enc
    raise InvalidParameterError("no obstacle draw met the initial clearance", obstacle=j,
                                draws=_MAX_DRAWS)


def generate_scene(seed: int, base: Path | str = DEFAULT_SCENARIO) -> Scene:
    """The scene of ``seed`` (≥ 0) on top of the scenario file ``base`` (module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidParameterError("seed must be a non-negative integer", seed=seed)
    path = str(Path(base).resolve())
    data = copy.deepcopy(base_data(path))
    traj = nominal_trajectory(path)
    dt = float(data["dt"])
    rb = data["robot"]
    robot0 = rectangle_polygon(rb["position"], math.radians(rb["heading_deg"]), rb["length"], rb["width"])
    rng = np.random.default_rng(int(seed))
    k = int(rng.integers(N_OBSTACLES[0], N_OBSTACLES[1] + 1))
    drawn = [_draw_obstacle(rng, j, traj, dt, robot0) for j in range(k)]
    encs = tuple(e for _, e in drawn)
    data["obstacles"] = [o for o, _ in drawn]
    labels = ", ".join(f"{e.name} ({e.motion}, {e.speed:.2f} m/s, t_m = {e.t_meet:.1f} s)" for e in encs)
    data["description"] = f"Random scene {seed} of sims.suite (issue 14): {labels}."
    return Scene(seed=int(seed), data=data, encounters=encs)
