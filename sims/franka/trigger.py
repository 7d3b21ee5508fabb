"""Where the DP-CBF constraint is imposed: eq. 36, optionally latched (deviation), with an FD gradient.

Eq. 36 imposes h only while the centroids approach, c = ⟨x_rel, v_rel⟩/(|x_rel||v_rel|) ≤ 0
(``trigger = "centroid"``). Measured in Simulation 2 (see ``sims/franka/scenario.json`` notes): for the
elongated block passing alongside the cube the centroids separate while d_min still shrinks, so the
constraint switches off with the nominal law pulling the block back onto the arc (inside the cube); near
c = 0 it toggles every few steps, and every toggle costs h about 0.01 (the QP input jumps back to F_ref).

``trigger = "latched"`` (deviation): the constraint is imposed where eq. 36 holds, or where d_min decreases
(ḋ_min < 0, recovered from α̇0), and once imposed it is kept until the cube is being left behind in both
senses: c > ``release_cosine`` and ḋ_min > ``release_speed`` [m/s].

Gradient. Where only the latch imposes the constraint, the analytic ∂α*/∂x comes from the runtime built
with ``DirectionalProjectionCbf3D(..., gradients="always")`` (tested against central differences in
``tests/test_franka_sim.py``).
"""

from __future__ import annotations

import math

import numpy as np

from runtime.barrier import Alpha0Schedule, Array, CbfEvaluation

#: Central-difference steps: position [m], rotation [rad], velocity (relative to |v_rel|).
STEP_POSITION = 1e-6
STEP_ROTATION = 1e-6
STEP_VELOCITY_REL = 1e-6
TRIGGERS = ("centroid", "latched")
_E = np.eye(3)


def centroid_cosine(pos_a: Array, vel_a: Array, pos_b: Array, vel_b: Array) -> float:
    """⟨x_rel, v_rel⟩ / (|x_rel| |v_rel|) of eq. 36 (x_rel = r_B − r_A, v_rel = v_B − v_A); 1 if undefined."""
    x, v = pos_b - pos_a, vel_b - vel_a
    den = float(np.linalg.norm(x) * np.linalg.norm(v))
    return float(x @ v) / den if den > 0 else 1.0


def distance_rate(ev: CbfEvaluation, schedule: Alpha0Schedule) -> float:
    """ḋ_min [m/s] from α̇0 = −τ e^{−τ d_min} ḋ_min (eq. 37); 0 for a constant α0 or at contact."""
    if schedule.constant is not None or ev.d_min <= 0.0:
        return 0.0
    return -ev.alpha0_dot / (schedule.tau * math.exp(-schedule.tau * ev.d_min))


def extended_trigger(ev: CbfEvaluation, mode: str, was_imposed: bool, cosine: float, d_rate: float,
                     release_cosine: float, release_speed: float) -> bool:
    """Whether the latch imposes the constraint although eq. 36 does not (``ev.active`` False).

    Parameters
    ----------
    ev : CbfEvaluation
        The runtime's evaluation (its ``active`` is eq. 36 with the speed floor).
    mode : {"centroid", "latched"}
    was_imposed : bool
        Imposed at the previous step.
    cosine, d_rate : float
        Centroid cosine of eq. 36 and ḋ_min [m/s] now.
    release_cosine, release_speed : float
        Release thresholds (module docstring).
    """
    if mode != "latched" or ev.active or not math.isfinite(ev.alpha):
        return False
    if d_rate < 0.0:
        return True
    return was_imposed and not (cosine > release_cosine and d_rate > release_speed)
