"""Typed validation of JSON data against the frozen config dataclasses of the scenario schema.

A config class is a ``@dataclass(frozen=True, kw_only=True)`` whose annotations say what each key holds:
``float`` (finite; bounds from :func:`number`), ``str`` (optionally one of :func:`choice`), ``bool``,
``int``, ``Literal[...]`` (a checked enum), ``X | None``, :data:`Vector` (a fixed-length float array,
:func:`vector`), a nested config class (a JSON object) or ``tuple[Config, ...]`` (a JSON list of
objects). :func:`build` walks the data and the class together; every problem raises :class:`ScenarioError`
naming the key path and the offending value, e.g. ``cbf.kappa: must be > 0, got -1``. Unknown keys and
missing required keys are errors. A class may define ``check(self, path)`` for rules between its fields;
it runs after the fields are converted.
"""

from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import MISSING, dataclass
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import numpy as np
from numpy.typing import NDArray

from runtime.errors import InvalidParameterError

#: Annotation of fixed-length float vectors (JSON lists of numbers), read-only arrays at run time.
Vector = NDArray[np.float64]
T = TypeVar("T")
_NO_VALUE: Any = object()


class ScenarioError(InvalidParameterError):
    """A scenario file or config value is invalid.

    Parameters
    ----------
    path : str
        Dotted key path of the offending value, e.g. ``"cbf.kappa"`` or ``"obstacles[1].width"``.
    problem : str
        What is wrong, e.g. ``"must be > 0"``.
    value : Any, optional
        The offending value, shown as ``got …``.
    **context
        Extra values for the message (e.g. ``file``).
    """

    def __init__(self, path: str, problem: str, value: Any = _NO_VALUE, **context: Any) -> None:
        got = "" if value is _NO_VALUE else f", got {value!r}"
        super().__init__(f"{path}: {problem}{got}" if path else f"{problem}{got}", **context)
        self.path, self.problem, self.has_value = path, problem, value is not _NO_VALUE
        self.value = value if self.has_value else None


@dataclass(frozen=True)
class Bounds:
    """Open (gt, lt) and closed (ge, le) bounds of a number or of every element of a vector."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def violation(self, x: float) -> str | None:
        """The broken bound as ``"must be > 0"``, or None."""
        for bound, op, ok in ((self.gt, ">", self.gt is None or x > self.gt),
                              (self.ge, ">=", self.ge is None or x >= self.ge),
                              (self.lt, "<", self.lt is None or x < self.lt),
                              (self.le, "<=", self.le is None or x <= self.le)):
            if not ok:
                return f"must be {op} {bound:g}"
        return None


def number(default: Any = MISSING, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None) -> Any:
    """A dataclass field holding a finite float (or None, if so annotated) within the given bounds."""
    return dataclasses.field(default=default, metadata={"bounds": Bounds(gt, ge, lt, le)})


def choice(options: tuple[str, ...], default: Any = MISSING) -> Any:
    """A dataclass field holding one of the strings ``options`` (a checked enum kept as a tuple elsewhere)."""
    return dataclasses.field(default=default, metadata={"choices": tuple(options)})


def vector(length: int | None, *, gt: float | None = None, ge: float | None = None) -> Any:
    """A required dataclass field holding ``length`` (None: any number of) finite floats, each in bounds."""
    return dataclasses.field(metadata={"bounds": Bounds(gt=gt, ge=ge), "length": length})


def build(cls: type[T], data: Any, path: str = "", **context: Any) -> T:
    """Validate ``data`` (parsed JSON) against config class ``cls`` and return the instance.

    ``context`` (e.g. ``file=...``) is attached to every error. Raises :class:`ScenarioError`.
    """
    return _convert(cls, data, path, {}, context)  # type: ignore[no-any-return]


def _child(path: str, key: str | int) -> str:
    return f"{path}[{key}]" if isinstance(key, int) else (f"{path}.{key}" if path else key)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _convert(tp: Any, value: Any, path: str, meta: Any, ctx: dict[str, Any]) -> Any:
    origin, args = get_origin(tp), get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) != 1:
            raise InvalidParameterError("config classes support only 'X | None' unions", annotation=tp)
        return _convert(inner[0], value, path, meta, ctx)
    if origin is Literal:
        if not isinstance(value, str) or value not in args:
            raise ScenarioError(path, f"must be one of {', '.join(map(repr, args))}", value, **ctx)
        return value
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _build_dataclass(tp, value, path, ctx)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        if not isinstance(value, list) or not value:
            raise ScenarioError(path, "must be a non-empty list", value, **ctx)
        return tuple(_convert(args[0], v, _child(path, i), meta, ctx) for i, v in enumerate(value))
    if origin is np.ndarray:
        return _vector(value, path, meta, ctx)
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(path, "must be true or false", value, **ctx)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(path, "must be a string", value, **ctx)
        options = meta.get("choices")
        if options is not None and value not in options:
            raise ScenarioError(path, f"must be one of {', '.join(map(repr, options))}", value, **ctx)
        return value
    if tp in (float, int):
        if not _is_number(value) or (tp is int and not isinstance(value, int)):
            raise ScenarioError(path, f"must be {'an integer' if tp is int else 'a number'}", value, **ctx)
        x = _bounded(_float(value, path, ctx), path, meta, ctx)
        return value if tp is int else x
    raise InvalidParameterError("unsupported annotation in a config class", annotation=tp, path=path)


def _float(x: int | float, path: str, ctx: dict[str, Any]) -> float:
    try:
        return float(x)
    except OverflowError:  # a JSON integer beyond the float range
        raise ScenarioError(path, "must be finite", x, **ctx) from None


def _bounded(x: float, path: str, meta: Any, ctx: dict[str, Any]) -> float:
    if not math.isfinite(x):
        raise ScenarioError(path, "must be finite", x, **ctx)
    problem = meta.get("bounds", Bounds()).violation(x)
    if problem is not None:
        raise ScenarioError(path, problem, x, **ctx)
    return x


def _vector(value: Any, path: str, meta: Any, ctx: dict[str, Any]) -> Vector:
    n = meta.get("length")
    if not isinstance(value, list) or (n is not None and len(value) != n) or not value:
        raise ScenarioError(path, f"must be a list of {n or 'one or more'} numbers", value, **ctx)
    out = np.empty(len(value))
    for i, v in enumerate(value):
        if not _is_number(v):
            raise ScenarioError(_child(path, i), "must be a number", v, **ctx)
        out[i] = _bounded(_float(v, _child(path, i), ctx), _child(path, i), meta, ctx)
    out.flags.writeable = False  # configs are frozen: a run must not change its scenario
    return out


def _build_dataclass(cls: type[Any], value: Any, path: str, ctx: dict[str, Any]) -> Any:
    if not isinstance(value, dict):
        raise ScenarioError(path, "must be an object", value, **ctx)
    hints = get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in value:
        if key not in known:
            raise ScenarioError(_child(path, key), f"unknown key (known: {', '.join(sorted(known))})", **ctx)
    kwargs: dict[str, Any] = {}
    for name, f in known.items():
        if name in value:
            kwargs[name] = _convert(hints[name], value[name], _child(path, name), f.metadata, ctx)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ScenarioError(_child(path, name), "required key missing", **ctx)
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if callable(check):
        try:
            check(path)
        except ScenarioError as e:
            raise ScenarioError(e.path, e.problem, e.value if e.has_value else _NO_VALUE,
                                **{**e.context, **ctx}) from None
    return obj
