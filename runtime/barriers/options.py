"""Barrier options: the one set of defaults, units and checks shared by the 2D and 3D barriers.

Every check raises :class:`runtime.errors.InvalidParameterError` naming the option and the bad value. The
conventions (speed floor, α̇0, gradients, timings) are documented in :mod:`runtime.barriers.base`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

from runtime.errors import InvalidParameterError

#: Default speed floor [m/s] on |v_rel| (both dimensions). Below it the constraint is off (base module).
#: A closing speed of 1 cm/s is negligible over a control step; the velocity gradient handed to the QP is at
#: most 100× its value at 1 m/s. The shipped scenarios set their own floor (0.05 in 2D, 0.01 in 3D).
DEFAULT_V_FLOOR = 1e-2
#: Smallest accepted floor [m/s]: |∂α/∂v| = |∂α/∂φ| / |v_rel| must stay finite in double precision.
MIN_V_FLOOR = 1e-100
#: Default step Δ [s] of the eq. 38 forward difference (both dimensions; 3D GJK distances are exact only to
#: ~1e-10 m, so a shorter step would divide rounding noise).
DEFAULT_FD_STEP = 1e-4

Alpha0Rate = Literal["analytic", "finite_difference"]
Gradients = Literal["when_active", "always"]


def finite_number(name: str, value: Any) -> float:
    """``value`` as a float, which must be a finite real number (not a bool, string or array)."""
    if (
        isinstance(value, bool)
        or getattr(value, "shape", ()) != ()
        or (not isinstance(value, (int, float)) and not hasattr(value, "__float__"))
    ):
        raise InvalidParameterError(f"{name} must be a real number", **{name: value})
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"{name} must be a real number", **{name: value}) from None
    if not math.isfinite(out):
        raise InvalidParameterError(f"{name} must be finite", **{name: value})
    return out


def positive(name: str, value: Any, minimum: float = 0.0) -> float:
    """A finite float > ``minimum`` (> 0 by default)."""
    out = finite_number(name, value)
    if not out > minimum:
        raise InvalidParameterError(f"{name} must be > {minimum:g}", **{name: value})
    return out


def non_negative(name: str, value: Any) -> float:
    out = finite_number(name, value)
    if out < 0.0:
        raise InvalidParameterError(f"{name} must be non-negative", **{name: value})
    return out


def choice(name: str, value: Any, allowed: Iterable[str]) -> str:
    options = tuple(allowed)
    if not isinstance(value, str) or value not in options:
        raise InvalidParameterError(f"{name} must be one of {options}", **{name: value})
    return value


def flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise InvalidParameterError(f"{name} must be True or False", **{name: value})
    return value


def count(name: str, value: Any, low: int, high: int) -> int:
    """An int in [low, high] (bools, floats and out-of-range values rejected)."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InvalidParameterError(f"{name} must be an integer in [{low}, {high}]", **{name: value})
    return int(value)


def check_names(kind: str, given: Iterable[str], accepted: Iterable[str]) -> None:
    """Reject option names the barrier does not have (instead of a TypeError deep inside)."""
    known = tuple(accepted)
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise InvalidParameterError(
            f"unknown {kind} barrier option(s) {unknown}; accepted: {sorted(known)}", unknown=unknown
        )


@dataclass(frozen=True)
class BarrierOptions:
    """The options both barriers share, validated (see :func:`BarrierOptions.checked`).

    Attributes
    ----------
    v_floor : float
        Speed floor [m/s] on |v_rel|, in [MIN_V_FLOOR, ∞).
    alpha0_rate : {"analytic", "finite_difference"}
        α̇0 from witness-point kinematics, or the forward difference of eq. 38 over ``fd_step``.
    fd_step : float
        Δ [s] of eq. 38 (> 0).
    gradients : {"when_active", "always"}
        ``"always"``: ∂α/∂x whenever |v_rel| ≥ v_floor, also where eq. 36 is off (for a latch).
    record_timings : bool
        Fill ``CbfEvaluation.timings`` [s].
    """

    v_floor: float = DEFAULT_V_FLOOR
    alpha0_rate: Alpha0Rate = "analytic"
    fd_step: float = DEFAULT_FD_STEP
    gradients: Gradients = "when_active"
    record_timings: bool = False

    @classmethod
    def checked(
        cls,
        v_floor: Any = DEFAULT_V_FLOOR,
        alpha0_rate: Any = "analytic",
        fd_step: Any = DEFAULT_FD_STEP,
        gradients: Any = "when_active",
        record_timings: Any = False,
    ) -> BarrierOptions:
        """Validated options (InvalidParameterError naming the first bad one)."""
        floor = finite_number("v_floor", v_floor)
        if not floor >= MIN_V_FLOOR:
            raise InvalidParameterError(
                f"v_floor must be at least {MIN_V_FLOOR:g} m/s (the velocity gradient grows like 1/v_floor)",
                v_floor=v_floor,
                minimum=MIN_V_FLOOR,
            )
        rate: Any = choice("alpha0_rate", alpha0_rate, ("analytic", "finite_difference"))
        grads: Any = choice("gradients", gradients, ("when_active", "always"))
        return cls(
            v_floor=floor,
            alpha0_rate=rate,
            fd_step=positive("fd_step", fd_step),
            gradients=grads,
            record_timings=flag("record_timings", record_timings),
        )
