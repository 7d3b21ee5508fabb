"""Velocity noise on what the barrier sees (issue 11 item 3): a wrapper around any barrier's ``evaluate``.

Noise levels (names as in the report):

* ``"0"``: none;
* ``"0.05"``, ``"0.1"``, ``"0.2"``: Gaussian noise on the relative velocity, σ = that fraction of the
  relative speed: v_rel' = v_rel + σ |v_rel| ξ with ξ ~ N(0, I_d) drawn afresh at every step (d = 2 for
  Simulation 1, 3 for Simulation 2);
* ``"bias0.2"``: a constant bias, the closing speed underestimated by 20 %: v_rel' = (1 − 0.2) v_rel.

The perturbation is what the controller *perceives* of each obstacle's velocity
(:data:`sims.mobile.simulate.Perception`: v_B' = v_A + v_rel'), drawn once per step and obstacle (in
Simulation 2 once per step and body–obstacle pair, v_A being that body's velocity:
:data:`sims.franka.controller.Perception`) and used by everything that reads it: the barrier's value,
gradient and trigger, and the certified backup's prediction (:mod:`sims.mobile.gatekeeper`). The
obstacle's true state rates (the drift of B in L_f h, eq. 40), the plant and the referee do not see it.
Seeded per (scene seed, obstacle or pair, level): reproducible and independent across obstacles.

A bias only scales v_rel, and the DP-CBF's h depends on v_rel through its direction alone (the projection
of eqs. 33–35): it changes the barrier's velocity gradient (∝ 1/|v_rel|), hence L_g h, and a trigger's
speed threshold, not h itself.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError

#: name → (σ as a fraction of |v_rel|, bias β: closing speed scaled by 1 − β)
LEVELS: dict[str, tuple[float, float]] = {
    "0": (0.0, 0.0), "0.05": (0.05, 0.0), "0.1": (0.1, 0.0), "0.2": (0.2, 0.0), "bias0.2": (0.0, 0.2),
}


def level(name: str) -> tuple[float, float]:
    """(σ, β) of a level name (module docstring)."""
    if name not in LEVELS:
        raise InvalidParameterError(f"unknown noise level (known: {', '.join(LEVELS)})", noise=name)
    return LEVELS[name]


class VelocityNoise:
    """A perception of the obstacles' velocities with noise (module docstring), one generator per obstacle.

    Parameters
    ----------
    sigma, bias : float
        σ ≥ 0 and β ∈ [0, 1) of the module docstring.
    seed : sequence of int
        Seed of the generators (e.g. (scene seed, level hash)); obstacle j draws from (seed…, j).
    """

    def __init__(self, sigma: float, bias: float, seed: tuple[int, ...]) -> None:
        if not (sigma >= 0.0 and 0.0 <= bias < 1.0):
            raise InvalidParameterError("need sigma >= 0 and 0 <= bias < 1", sigma=sigma, bias=bias)
        self.sigma, self.bias, self.seed = float(sigma), float(bias), tuple(seed)
        self._rngs: dict[int, np.random.Generator] = {}

    def __call__(self, j: int, vel_a: Any, vel_b: Any) -> np.ndarray:
        """The velocity of obstacle j [m/s] as perceived, from A's and B's true velocities (W frame; 2- or
        3-vectors: ``j`` is the pair index in Simulation 2)."""
        va, vb = np.asarray(vel_a, dtype=float), np.asarray(vel_b, dtype=float)
        rel = (1.0 - self.bias) * (vb - va)
        if self.sigma > 0.0:
            rng = self._rngs.get(j)
            if rng is None:
                rng = self._rngs[j] = np.random.default_rng([*self.seed, j])
            speed = float(np.hypot(*rel)) if rel.size == 2 else float(np.linalg.norm(rel))
            rel = rel + self.sigma * speed * rng.standard_normal(rel.size)
        out: np.ndarray = va + rel
        return out


def perception(noise: str, seed: int) -> VelocityNoise | None:
    """The ``perception`` argument of :func:`sims.mobile.simulate.simulate` for a level name: None (the
    true velocities) for ``"0"``."""
    sigma, bias = level(noise)
    if sigma == 0.0 and bias == 0.0:
        return None
    return VelocityNoise(sigma, bias, (seed, zlib.crc32(noise.encode())))
