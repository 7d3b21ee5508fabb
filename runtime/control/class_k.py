"""Extended class-K functions Γ for the CBF condition L_f h + L_g h u ≥ −Γ(h) (paper eqs. 3, 41)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

from runtime.errors import InvalidParameterError

#: Γ: h (dimensionless) ↦ a rate [1/s].
GammaFn = Callable[[float], float]

# Where a callable Γ is sampled to check it is extended class-K: 0, ±1 and a spread of magnitudes.
_PROBES = sorted({0.0, *(s * 10.0**e for s in (-1.0, 1.0) for e in range(-3, 3)), -0.5, 0.5})


def linear_gamma(gamma: float) -> GammaFn:
    """Γ(h) = γ·h with γ > 0 [1/s] (the simplification after eq. 3).

    Raises
    ------
    InvalidParameterError
        ``gamma`` is not a positive finite number.
    """
    if isinstance(gamma, bool) or not isinstance(gamma, numbers.Real):
        raise InvalidParameterError("gamma must be a positive finite number", gamma=gamma)
    g = float(gamma)
    if not (g > 0.0 and math.isfinite(g)):
        raise InvalidParameterError("gamma must be a positive finite number", gamma=gamma)
    return lambda h: g * h


def check_gamma(gamma: GammaFn) -> GammaFn:
    """Return ``gamma`` if it looks extended class-K: Γ(0) = 0, finite and strictly increasing on probes
    across [−100, 100] (which includes Γ(1) > 0 > Γ(−1)).

    A sampled check, not a proof: it catches the usual mistakes (h², a negative gain, a sign flip, NaN).

    Raises
    ------
    InvalidParameterError
        ``gamma`` is not callable, raises, returns a non-number or non-finite value, or is not increasing
        through 0.
    """
    if not callable(gamma):
        raise InvalidParameterError("gamma must be a positive number or a callable Γ(h)", gamma=gamma)
    values: list[float] = []
    for h in _PROBES:
        try:
            v = float(gamma(h))
        except Exception as exc:  # any failure of a user callable is an invalid parameter
            raise InvalidParameterError(f"gamma raised {type(exc).__name__}: {exc}", gamma=gamma,
                                        h=h) from exc
        if not math.isfinite(v):
            raise InvalidParameterError("gamma must return finite values", gamma=gamma, h=h, value=v)
        values.append(v)
    g0 = values[_PROBES.index(0.0)]
    if abs(g0) > 1e-12:
        raise InvalidParameterError("gamma must be extended class-K: Γ(0) = 0", gamma=gamma, gamma_0=g0)
    for i in range(1, len(values)):
        if not values[i] > values[i - 1]:
            raise InvalidParameterError("gamma must be extended class-K: strictly increasing", gamma=gamma,
                                        h=(_PROBES[i - 1], _PROBES[i]), value=(values[i - 1], values[i]))
    return gamma


def as_gamma(gamma: float | GammaFn) -> GammaFn:
    """Γ from a linear gain γ [1/s] (:func:`linear_gamma`) or a callable (:func:`check_gamma`)."""
    if isinstance(gamma, numbers.Real) and not isinstance(gamma, bool):
        return linear_gamma(float(gamma))
    return check_gamma(gamma)  # type: ignore[arg-type]  # anything else is checked as a callable
