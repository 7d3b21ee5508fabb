"""Velocity noise on what the barrier sees (issue 11 item 3): a wrapper around any barrier's ``evaluate``.

Noise levels (names as in the report):

* ``"0"``: none;
* ``"0.05"``, ``"0.1"``, ``"0.2"``: Gaussian noise on the relative velocity, σ = that fraction of the
  relative speed: v_rel' = v_rel + σ |v_rel| ξ with ξ ~ N(0, I₂) drawn afresh at every step;
* ``"bias0.2"``: a constant bias, the closing speed underestimated by 20 %: v_rel' = (1 − 0.2) v_rel.

The perturbation is applied to the obstacle velocity passed to ``evaluate`` (v_B' = v_A + v_rel'), so the
barrier value, its gradient and the trigger all see it; the obstacle's true state rates (the drift of B in
L_f h, eq. 40), the plant and the referee do not. Documented limitation: the certified backup of
:mod:`sims.mobile.gatekeeper` predicts the obstacles from their true motion, so for the ``*_gk`` methods only
the CBF-QP's part sees the noise. Seeded per (scene seed, obstacle, level): reproducible and independent
across obstacles.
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


class NoisyBarrier:
    """A barrier whose ``evaluate`` sees a perturbed obstacle velocity (module docstring).

    Parameters
    ----------
    barrier : object
        Anything with ``evaluate(pos_a, θ_a, vel_a, pos_b, θ_b, vel_b, **kw)`` (positional states).
    sigma, bias : float
        σ ≥ 0 and β ∈ [0, 1) of the module docstring.
    seed : sequence of int
        Seed of the generator (e.g. (scene seed, obstacle index, level hash)).
    """

    def __init__(self, barrier: Any, sigma: float, bias: float, seed: tuple[int, ...]) -> None:
        if not (sigma >= 0.0 and 0.0 <= bias < 1.0):
            raise InvalidParameterError("need sigma >= 0 and 0 <= bias < 1", sigma=sigma, bias=bias)
        self.barrier, self.sigma, self.bias = barrier, float(sigma), float(bias)
        self._rng = np.random.default_rng(list(seed))

    def evaluate(self, *args: Any, **kwargs: Any) -> Any:
        if len(args) < 6:
            raise InvalidParameterError("NoisyBarrier.evaluate takes the six states positionally",
                                        n_positional=len(args))
        va, vb = np.asarray(args[2], dtype=float), np.asarray(args[5], dtype=float)
        rel = (1.0 - self.bias) * (vb - va)
        if self.sigma > 0.0:
            rel = rel + self.sigma * float(np.hypot(*rel)) * self._rng.standard_normal(2)
        return self.barrier.evaluate(*args[:5], va + rel, *args[6:], **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.barrier, name)  # distance(), … of the wrapped barrier


def noisy_factory(base: Any, noise: str, seed: int) -> Any:
    """A ``barrier_factory`` for :func:`sims.mobile.simulate.simulate`: ``base``'s barriers, wrapped in
    :class:`NoisyBarrier` unless ``noise == "0"``."""
    sigma, bias = level(noise)
    if sigma == 0.0 and bias == 0.0:
        return base
    tag = zlib.crc32(noise.encode())

    def factory(sc: Any, j: int) -> Any:
        return NoisyBarrier(base(sc, j), sigma, bias, (seed, j, tag))

    return factory
