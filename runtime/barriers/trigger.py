"""Where the DP-CBF constraint is imposed: eq. 36, optionally latched (a deviation used by both sims).

Eq. 36 imposes h only while the centroids approach, c = ⟨x_rel, v_rel⟩/(|x_rel||v_rel|) ≤ 0
(``trigger = "centroid"``). Measured in Simulation 1's head-on stress case (``sims/mobile/headon.json``: the
bodies pass side by side 0.2 m apart, the constraint switches off, contact follows) and in Simulation 2
(``sims/franka/scenario.json``): for the elongated block passing alongside the cube the centroids separate
while d_min still shrinks, so the constraint switches off with the nominal law pulling the block back onto
the arc (inside the cube); near c = 0 it toggles every few steps, and every toggle costs h about 0.01.

``trigger = "latched"`` (deviation): the constraint is imposed where eq. 36 holds, or where d_min decreases
(ḋ_min < 0, recovered from α̇0), and once imposed it is kept until the obstacle is being left behind in both
senses: c > ``release_cosine`` and ḋ_min > ``release_speed`` [m/s]. :class:`LatchedBarrier` wraps a 2D or
3D barrier with this rule.

Below the speed floor (v_rel = 0 included) the barrier reports h = +inf without gradients
(:mod:`runtime.barriers.base`): the latch never imposes a non-finite h and releases, so a convoy at rest
relative to the robot yields no row that no input can satisfy.

Gradient. Where only the latch imposes the constraint, the analytic ∂α*/∂x comes from the barrier built
with ``gradients="always"`` (2D and 3D; for the facade pass ``gradients="always"`` through).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from runtime.barriers.barrier import Alpha0Schedule, Array, CbfEvaluation
from runtime.barriers.options import choice, finite_number
from runtime.errors import InvalidParameterError

TRIGGERS = ("centroid", "latched")


def centroid_cosine(pos_a: Array, vel_a: Array, pos_b: Array, vel_b: Array) -> float:
    """⟨x_rel, v_rel⟩ / (|x_rel| |v_rel|) of eq. 36 (x_rel = r_B − r_A, v_rel = v_B − v_A); 1 if undefined."""
    x, v = pos_b - pos_a, vel_b - vel_a
    den = float(np.linalg.norm(x) * np.linalg.norm(v))
    return float(x @ v) / den if den > 0 else 1.0


def distance_rate(ev: CbfEvaluation, schedule: Alpha0Schedule) -> float:
    """ḋ_min [m/s] from α̇0 = −τ e^{−τ d_min} ḋ_min (eq. 37); 0 for a constant α0, at contact, and where
    e^{−τ d_min} underflows to 0 (τ·d_min > ~745: α0 = δ there holds no distance rate)."""
    if schedule.constant is not None or ev.d_min <= 0.0:
        return 0.0
    scale = schedule.tau * math.exp(-schedule.tau * ev.d_min)
    return -ev.alpha0_dot / scale if scale > 0.0 else 0.0


def extended_trigger(
    ev: CbfEvaluation,
    mode: str,
    was_imposed: bool,
    cosine: float,
    d_rate: float,
    release_cosine: float,
    release_speed: float,
) -> bool:
    """Whether the latch imposes the constraint although eq. 36 does not (``ev.active`` False).

    Parameters
    ----------
    ev : CbfEvaluation
        The barrier's evaluation (its ``active`` is eq. 36 with the speed floor).
    mode : {"centroid", "latched"}
    was_imposed : bool
        Imposed at the previous step.
    cosine, d_rate : float
        Centroid cosine of eq. 36 and ḋ_min [m/s] now.
    release_cosine, release_speed : float
        Release thresholds (module docstring).
    """
    if mode != "latched" or ev.active or not math.isfinite(ev.alpha):  # below the floor: never imposed
        return False
    if d_rate < 0.0:
        return True
    return was_imposed and not (cosine > release_cosine and d_rate > release_speed)


class LatchedBarrier:
    """A 2D or 3D DP-CBF whose constraint is latched by :func:`extended_trigger` (deviation from eq. 36).

    ``evaluate`` takes the wrapped barrier's arguments (positions and velocities of A and B at positions
    0, 2, 3, 5, as both barriers order them) and returns its evaluation with ``active`` set where eq. 36 or
    the latch imposes the constraint; ``latched_only`` tells whether the last call was imposed by the latch
    alone. In latched mode the wrapped barrier (or the facade's implementation) must be built with
    ``gradients="always"``. ``mode="centroid"`` passes eq. 36 through. One instance per obstacle: it
    remembers whether the constraint was imposed (not thread-safe: share the wrapped barrier, not the latch).
    """

    def __init__(
        self,
        barrier: Any,
        schedule: Alpha0Schedule,
        release_cosine: float,
        release_speed: float,
        mode: str = "latched",
    ) -> None:
        mode = choice("mode", mode, TRIGGERS)
        impl = getattr(barrier, "impl", barrier)  # the facade forwards to its 2D/3D implementation
        if mode == "latched" and not getattr(impl, "always_gradients", False):
            raise InvalidParameterError(
                "the wrapped barrier must be built with gradients='always'", barrier=type(barrier).__name__
            )
        if not isinstance(schedule, Alpha0Schedule):
            raise InvalidParameterError("schedule must be an Alpha0Schedule", schedule=schedule)
        own = getattr(impl, "alpha0", schedule)
        if schedule != own:  # ḋ_min is recovered from the barrier's α̇0: both must use the same eq. 37
            raise InvalidParameterError("schedule must be the wrapped barrier's alpha0 schedule",
                                        schedule=schedule, barrier_alpha0=own)
        self.barrier, self.schedule, self.mode = barrier, schedule, mode
        self.release_cosine = finite_number("release_cosine", release_cosine)
        self.release_speed = finite_number("release_speed", release_speed)
        self.imposed = False
        self.latched_only = False

    def evaluate(self, *args: Any, **kwargs: Any) -> CbfEvaluation:
        if len(args) < 6:  # the latch reads the positions and velocities by position
            raise InvalidParameterError(
                "LatchedBarrier.evaluate takes the six states (pos_a, orientation_a, vel_a, pos_b, "
                "orientation_b, vel_b) as positional arguments", n_positional=len(args))
        ev: CbfEvaluation = self.barrier.evaluate(*args, **kwargs)
        pos_a, vel_a, pos_b, vel_b = (np.asarray(args[i], dtype=float) for i in (0, 2, 3, 5))
        latched = extended_trigger(
            ev,
            self.mode,
            self.imposed,
            centroid_cosine(pos_a, vel_a, pos_b, vel_b),
            distance_rate(ev, self.schedule),
            self.release_cosine,
            self.release_speed,
        )
        if latched:
            ev = replace(ev, active=True)
        self.latched_only = latched
        self.imposed = bool(ev.active)
        return ev

    def __getattr__(self, name: str) -> Any:
        return getattr(self.barrier, name)  # distance(), shapes, … of the wrapped barrier
