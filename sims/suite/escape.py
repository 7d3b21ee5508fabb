"""Avoidability of a scene, independent of the controller under test.

A scene is *avoidable* if one simple input program within the QP's input box keeps the robot at least
:data:`MARGIN` away from every obstacle over the whole run (a grazing escape is not robust); otherwise it
is *unavoidable* and reported apart (never counted as a success). A program follows the nominal controller
(clipped, as the no-CBF run) until a switch time t_s, then holds a turn rate u1 = c for a turn time T_turn
(0 afterwards) and drives the speed to a target with u2 = clip(K_V (v_target − v)); u1 and u2 are clipped
to [u_min, u_max]. Families (:func:`programs`):

* ``stop``: c = 0, v_target = 0 (brake and stay); tried first;
* ``straight``: c = 0, v_target ≠ 0;
* ``turn`` / ``reverse``: c ≠ 0 for T_turn, with v_target ≥ 0 / < 0.

The dynamics are those of :mod:`sims.mobile.unicycle` (RK4, zero-order hold, dt of the scene). Screening
is vectorised over programs and samples (every 5th sample to rank, then every sample for the best 32) by
the separating-axis test of two rectangles (the four face
normals decide intersection exactly for rectangles; the largest axis gap is a lower bound of the distance).
The witness, the screened program with the largest clearance, is replayed with the scalar integrator and
refereed by shapely (exact polygon distance at every sample) and by the sims' pymunk world. Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from runtime.errors import InvalidParameterError
from sims.mobile.scenario import Scenario
from sims.mobile.unicycle import rk4_step
from sims.mobile.world import World

T_SWITCH = (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 18.0, 21.0)  # [s]
TURN_RATES = (-1.0, -0.5, -0.25, 0.25, 0.5, 1.0)  # [rad/s], clipped to the box
TURN_TIMES = (0.5, 1.0, 2.0, 4.0, math.inf)  # [s]
SPEED_TARGETS = (-1.0, -0.5, 0.0, 0.5, 1.0)  # [m/s]
K_V = 4.0  # speed loop gain of the programs [1/s]
MARGIN = 0.05  # clearance a witness needs [m]
_CHUNK = 256  # samples per block of the vectorised separation test
_STRIDE = 5  # samples between the coarse screening checks
_FINE = 32  # best coarse programs re-screened at every sample


@dataclass(frozen=True)
class Programs:
    """A batch of P input programs (module docstring); every array has shape (P,)."""

    t_switch: np.ndarray
    turn_rate: np.ndarray
    turn_time: np.ndarray
    v_target: np.ndarray
    family: tuple[str, ...]

    def describe(self, i: int) -> dict[str, Any]:
        """Program i as a JSON-ready dict (T_turn = ∞ written as None)."""
        tt = float(self.turn_time[i])
        return {"family": self.family[i], "t_switch": float(self.t_switch[i]),
                "turn_rate": float(self.turn_rate[i]), "turn_time": None if math.isinf(tt) else tt,
                "v_target": float(self.v_target[i])}


@dataclass(frozen=True)
class Avoidability:
    """Outcome of :func:`check_avoidable`.

    Attributes
    ----------
    avoidable : bool
        A program clear by :data:`MARGIN` was found (confirmed by shapely and pymunk).
    witness : dict or None
        That program (:meth:`Programs.describe`) and its exact clearance [m] (``clearance``).
    family : str or None
        Family of the witness (``stop``, ``turn``, ``reverse``).
    tried : int
        Programs screened.
    """

    avoidable: bool
    witness: dict[str, Any] | None
    family: str | None
    tried: int

    def as_dict(self) -> dict[str, Any]:
        return {"avoidable": self.avoidable, "witness": self.witness, "family": self.family,
                "tried": self.tried}


def programs(stage: str) -> Programs:
    """The program grid of one stage: ``"stop"`` or ``"other"`` (turn and reverse families)."""
    rows: list[tuple[float, float, float, float, str]] = []
    for ts in T_SWITCH:
        if stage == "stop":
            rows.append((ts, 0.0, 0.0, 0.0, "stop"))
            continue
        if stage != "other":
            raise InvalidParameterError("stage must be 'stop' or 'other'", stage=stage)
        for v in SPEED_TARGETS:
            fam = "reverse" if v < 0 else "turn"
            if v != 0.0:
                rows.append((ts, 0.0, 0.0, v, "straight"))
            for c in TURN_RATES:
                for tt in TURN_TIMES:
                    rows.append((ts, c, tt, v, fam))
    cols = list(zip(*rows, strict=True))
    a_ts, a_c, a_tt, a_v = (np.array(col, dtype=float) for col in cols[:4])
    return Programs(a_ts, a_c, a_tt, a_v, family=tuple(str(f) for f in cols[4]))


def _rk4_batch(s: np.ndarray, u1: np.ndarray, u2: np.ndarray, dt: float) -> np.ndarray:
    """:func:`sims.mobile.unicycle.rk4_step` on (P, 4) states with (P,) inputs.

    With u held, θ and v are linear in time, so RK4's stages 2 and 3 coincide (both at θ + u1 dt/2,
    v + u2 dt/2): x⁺ = x + dt/6 (v cos θ + 4 v_½ cos θ_½ + v₁ cos θ₁), likewise y; θ⁺, v⁺ exact. Equal to
    the scalar RK4 up to float rounding.
    """
    th, v = s[:, 2], s[:, 3]
    th_h, v_h = th + 0.5 * dt * u1, v + 0.5 * dt * u2
    th_1, v_1 = th + dt * u1, v + dt * u2
    out = np.empty_like(s)
    out[:, 0] = s[:, 0] + (dt / 6.0) * (v * np.cos(th) + 4.0 * v_h * np.cos(th_h) + v_1 * np.cos(th_1))
    out[:, 1] = s[:, 1] + (dt / 6.0) * (v * np.sin(th) + 4.0 * v_h * np.sin(th_h) + v_1 * np.sin(th_1))
    out[:, 2], out[:, 3] = th_1, v_1
    return out


def program_inputs(p: Programs, t: float, v: np.ndarray, u_min: np.ndarray,
                   u_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u1, u2) of every program at time t [s] after its switch, speed v (P,) [m/s], clipped to the box."""
    dt_on = t - p.t_switch
    u1 = np.where(dt_on < p.turn_time, p.turn_rate, 0.0)
    u2 = K_V * (p.v_target - v)
    return np.clip(u1, u_min[0], u_max[0]), np.clip(u2, u_min[1], u_max[1])


def rollout(sc: Scenario, nominal: np.ndarray, p: Programs) -> np.ndarray:
    """(n + 1, P, 3) robot poses (x, y, θ) of every program; before t_s the nominal states are copied."""
    n, dt = sc.steps, sc.dt
    k_switch = np.round(p.t_switch / dt).astype(int)
    s = np.repeat(nominal[:1], k_switch.size, axis=0)
    out = np.empty((n + 1, k_switch.size, 3))
    out[0] = s[:, :3]
    for i in range(n):
        u1, u2 = program_inputs(p, i * dt, s[:, 3], sc.qp.u_min, sc.qp.u_max)
        s = _rk4_batch(s, u1, u2, dt)
        before = i + 1 <= k_switch
        s[before] = nominal[i + 1]
        out[i + 1] = s[:, :3]
    return out


def obstacle_poses(sc: Scenario) -> np.ndarray:
    """(n + 1, k, 3) obstacle poses (x, y, heading) at the samples, from the closed-form motions."""
    t = np.arange(sc.steps + 1) * sc.dt
    out = np.empty((t.size, len(sc.obstacles), 3))
    for j, o in enumerate(sc.obstacles):
        m = o.motion
        for i, ti in enumerate(t):
            smp = m.at(float(ti))
            out[i, j] = (smp.position[0], smp.position[1], smp.heading)
    return out


def separation(robot: np.ndarray, obst: np.ndarray, size_a: tuple[float, float],
               size_b: tuple[float, float]) -> np.ndarray:
    """Largest separating-axis gap [m] between rectangles (poses (..., 3) broadcast against each other).

    > 0 iff the rectangles are disjoint; when positive it is a lower bound of their distance.
    """
    d = obst[..., :2] - robot[..., :2]
    ca, sa = np.cos(robot[..., 2]), np.sin(robot[..., 2])
    cb, sb = np.cos(obst[..., 2]), np.sin(obst[..., 2])
    (la, wa), (lb, wb) = (0.5 * size_a[0], 0.5 * size_a[1]), (0.5 * size_b[0], 0.5 * size_b[1])
    cab = np.abs(ca * cb + sa * sb)  # |cos(θa − θb)|
    sab = np.abs(sa * cb - ca * sb)  # |sin(θa − θb)|
    g = [np.abs(d[..., 0] * ca + d[..., 1] * sa) - la - lb * cab - wb * sab,   # robot long axis
         np.abs(-d[..., 0] * sa + d[..., 1] * ca) - wa - lb * sab - wb * cab,  # robot short axis
         np.abs(d[..., 0] * cb + d[..., 1] * sb) - lb - la * cab - wa * sab,   # obstacle long axis
         np.abs(-d[..., 0] * sb + d[..., 1] * cb) - wb - la * sab - wa * cab]  # obstacle short axis
    out: np.ndarray = np.maximum(np.maximum(g[0], g[1]), np.maximum(g[2], g[3]))
    return out


def clearance(sc: Scenario, poses: np.ndarray, obst: np.ndarray, stride: int = 1) -> np.ndarray:
    """(P,) min over samples (every ``stride``-th) and obstacles of :func:`separation` (< 0: collides)."""
    size_a = (sc.robot.length, sc.robot.width)
    poses, obst = poses[::stride], obst[::stride]
    best = np.full(poses.shape[1], np.inf)
    for j, o in enumerate(sc.obstacles):
        for i0 in range(0, poses.shape[0], _CHUNK):
            gap = separation(poses[i0:i0 + _CHUNK], obst[i0:i0 + _CHUNK, j][:, None, :], size_a,
                             (o.length, o.width))
            best = np.minimum(best, gap.min(axis=0))
    return best


def replay(sc: Scenario, nominal: np.ndarray, p: Programs, i: int) -> np.ndarray:
    """(n + 1, 3) poses of program i by the scalar integrator :func:`sims.mobile.unicycle.rk4_step`."""
    one = Programs(p.t_switch[i:i + 1], p.turn_rate[i:i + 1], p.turn_time[i:i + 1], p.v_target[i:i + 1],
                   family=(p.family[i],))
    k_switch = int(round(float(p.t_switch[i]) / sc.dt))
    s = nominal[0].copy()
    out = np.empty((sc.steps + 1, 3))
    out[0] = s[:3]
    for k in range(sc.steps):
        if k + 1 <= k_switch:
            s = nominal[k + 1].copy()
        else:
            u1, u2 = program_inputs(one, k * sc.dt, s[3:4], sc.qp.u_min, sc.qp.u_max)
            s = rk4_step(s, np.array((u1[0], u2[0])), sc.dt)
        out[k + 1] = s[:3]
    return out


def rectangles(poses: np.ndarray, length: float, width: float) -> np.ndarray:
    """shapely polygons (n,) of rectangles at poses (n, 3) (centroid [m], heading of the long side [rad])."""
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    bx = 0.5 * np.array((length, -length, -length, length))
    by = 0.5 * np.array((width, width, -width, -width))
    xy = np.stack((poses[:, :1] + c * bx - s * by, poses[:, 1:2] + s * bx + c * by), axis=2)
    return np.asarray(shapely.polygons(xy), dtype=object)


def referee(sc: Scenario, robot: np.ndarray, obst: np.ndarray) -> tuple[float, bool]:
    """(exact min distance [m] by shapely, pymunk contact) of a robot path (n + 1, 3) among the obstacles."""
    rb = sc.robot
    a = rectangles(robot, rb.length, rb.width)
    d_min = min(float(shapely.distance(a, rectangles(obst[:, j], o.length, o.width)).min())
                for j, o in enumerate(sc.obstacles))
    world = World(rb.shape, [o.shape for o in sc.obstacles])
    world.reset((robot[0, :2], float(robot[0, 2])), [(obst[0, j, :2], float(obst[0, j, 2]))
                                                      for j in range(len(sc.obstacles))])
    for i in range(1, robot.shape[0]):
        world.step(sc.dt, (robot[i, :2], float(robot[i, 2])),
                   [(obst[i, j, :2], float(obst[i, j, 2])) for j in range(len(sc.obstacles))])
    return d_min, world.collided


def check_avoidable(sc: Scenario, nominal: np.ndarray, candidates: int = 3) -> Avoidability:
    """Search the program stages in order; the first stage with a confirmed collision-free program wins.

    Parameters
    ----------
    sc : Scenario
        The scene (its obstacles, input box, dt and duration).
    nominal : (n + 1, 4) array
        Robot states under the clipped nominal controller (:func:`sims.suite.scenes.nominal_trajectory`).
    candidates : int
        Screened programs (largest clearance first) replayed and refereed per stage before giving up.
    """
    if nominal.shape != (sc.steps + 1, 4):
        raise InvalidParameterError("nominal must have shape (steps + 1, 4)", shape=nominal.shape)
    obst = obstacle_poses(sc)
    tried = 0
    for stage in ("stop", "other"):
        p = programs(stage)
        tried += p.t_switch.size
        poses = rollout(sc, nominal, p)
        coarse = clearance(sc, poses, obst, stride=_STRIDE)  # ranking only: every sample is checked below
        order = [int(i) for i in np.argsort(-coarse)[:_FINE] if coarse[i] > 0.0]
        fine = clearance(sc, poses[:, order], obst) if order else np.empty(0)
        for i in [order[m] for m in np.argsort(-fine)[:candidates] if fine[m] > 0.0]:
            d, hit = referee(sc, replay(sc, nominal, p, int(i)), obst)
            if d >= MARGIN and not hit:
                w = {**p.describe(int(i)), "clearance": d}
                return Avoidability(True, w, p.family[int(i)], tried)
    return Avoidability(False, None, None, tried)
