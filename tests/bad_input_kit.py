"""What the bad-input cases are made of: the :class:`Case` record, fixed shapes, and :class:`Fixtures` (the
objects the cases call into, built once and lazily). The cases are in tests/bad_inputs_*.py, assembled and
rendered as docs/errors.md by tests/bad_inputs.py."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

import runtime as rt
from runtime import errors as E
from runtime.barriers.barrier import BodyRates

SQ = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # unit square, CCW [m]
TRI = np.array([[3.0, 0.0], [4.0, 0.0], [3.0, 1.0]])  # a triangle 2 m to the right of SQ [m]
DART = [[0, 0], [2, 0], [1, 0.2], [1, 2]]  # non-convex (reflex vertex at (1, 0.2))
COLLINEAR = [[0, 0], [1, 0], [2, 0]]
DUPLICATE = [[0, 0], [1, 0], [1, 0], [0, 1]]
RAGGED = [[0, 0], [1], [0, 1]]
STRINGS = [["0", "0"], ["1", "0"], ["0", "1"]]
COMPLEX = [[0j, 0], [1, 0], [0, 1 + 1j]]
NAN_TRI = [[0, 0], [1, 0], [0, math.nan]]
_ANG9 = np.arange(9) * 2 * np.pi / 9
NONAGON = np.column_stack([np.cos(_ANG9), np.sin(_ANG9)])  # 9 vertices > n_max = 8
CUBE = [[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)]
SQUARE_3D = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]  # coplanar: no volume
OCTAGONAL_PRISM = [[math.cos(a), math.sin(a), z] for a in np.arange(8) * np.pi / 4 for z in (-0.5, 0.5)]
I3 = np.eye(3)
Z3 = [0.0, 0.0, 0.0]
OK2 = ([0.0, 0.0], 0.0, [1.0, 0.0], [5.0, 0.0], 0.0, [0.0, 0.0])  # a valid 2D state (A approaches B)
OK3 = (Z3, I3, [1.0, 0.0, 0.0], [5.0, 0.0, 0.0], I3, Z3)  # a valid 3D state


class Fixtures:
    """The objects the cases call into, built on first use (one library load per process)."""

    @cached_property
    def solver(self) -> Any:
        return rt.MinScalingSolver()

    @cached_property
    def schedule(self) -> Any:
        return rt.Alpha0Schedule(tau=1.0)

    @cached_property
    def cbf2d(self) -> Any:
        return rt.DirectionalProjectionCbf2D(SQ - 0.5, SQ - 0.5, self.schedule)

    @cached_property
    def box(self) -> Any:
        return rt.ConvexPolytope.box(1.0, 1.0, 1.0)

    @cached_property
    def cbf3d(self) -> Any:
        return rt.DirectionalProjectionCbf3D(self.box, self.box, 20.0, self.schedule)

    @cached_property
    def latch(self) -> Any:
        cbf = rt.DirectionalProjectionCbf(SQ - 0.5, SQ - 0.5, gradients="always")
        return rt.LatchedBarrier(cbf, self.schedule, 0.5, 0.0)

    @cached_property
    def ctl(self) -> Any:
        return rt.CbfQpController([-2.0, -2.0], [2.0, 2.0])

    def ego(self) -> Any:
        return rt.BodyState(np.zeros(2), 0.0, np.zeros(2))

    def drift(self) -> Any:
        return BodyRates(np.zeros(2), np.zeros(1), np.zeros(2))

    def inputs(self, m: int = 2) -> Any:
        return BodyRates(np.zeros((2, m)), np.zeros((1, m)), np.eye(2, m))

    def obstacle(self) -> Any:
        state = rt.BodyState(np.array([5.0, 0.0]), 0.0, np.array([-1.0, 0.0]))
        return rt.ObstacleTerm(self.cbf2d, state, self.drift())


@dataclass(frozen=True)
class Case:
    """One bad input: the entry point, what is wrong, the call, the error it must raise, and ``match``, a
    substring the message must contain (the argument's name, or what is wrong with it)."""

    entry: str
    bad: str
    call: Callable[[Fixtures], object]
    error: type[E.DpcbfError]
    match: str

    @property
    def id(self) -> str:
        return f"{self.entry}: {self.bad}"


class Cases(list[Case]):
    """A case list with a compact ``add``."""

    def add(self, entry: str, bad: str, error: type[E.DpcbfError], match: str,
            call: Callable[[Fixtures], object]) -> None:
        self.append(Case(entry, bad, call, error, match))
