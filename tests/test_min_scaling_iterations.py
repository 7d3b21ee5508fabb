"""Newton iteration counts of the α* solver on fixed pairs: a regression bound on the method's efficiency.

Correctness tests cannot see a globalisation that got worse: a broken line search (e.g. the backtracking
condition of ``codegen/csrc/min_scaling.c`` inverted) still ends in a correct α* through the cold restart
and the dual fallback, only much later. These pins catch it (issue 13): every fixed pair must converge in
Newton alone (no dual fallback, no cold restart) within its recorded iteration count plus a small margin.
The pins are the counts measured when the test was written; lower them when the method improves.

Issue 12 (the hard-max cold start of ``codegen/csrc/ms_start.c``) lowered the polygon pins from 164 to 106 in
total. Three rose, each an overlapping pair at small κα*, where the LogSumExp of eq. 23 differs from the max
by up to ln(N)/κ, comparable to α* itself, so the hard-max contact is a less close start than the centre
segment was: pp3 at κ = 10 (α* = 0.197, κα* = 2.0) from 5 to 8, pp5 at κ = 10 (α* = 0.759) from 3 to 4 and at
κ = 50 (α* = 0.700) from 4 to 5. The ellipse pins are unchanged (that cold start is unchanged).
"""

from __future__ import annotations

import numpy as np
import pytest
from shapes import random_convex_polygon, random_pair

from runtime.solver.min_scaling import FLAG_COLD_RESTART, FLAG_DUAL_FALLBACK, MinScaling, MinScalingSolver

MARGIN = 2  # iterations a pair may exceed its pin by (roundoff-level changes of the iterates)

# (kind, seed, κ) → Newton iterations. "pp": tests/shapes.random_pair(default_rng(seed)) at κ = 10 and 50;
# "pe": a random polygon of size 1 against the ellipse c ∈ [−4, 4]², P = [[2, 0.3], [0.3, 1]] at κ = 15.
_PP = {0: (3, 3), 1: (5, 5), 2: (4, 4), 3: (8, 5), 4: (5, 5), 5: (4, 5), 6: (3, 3), 7: (4, 4), 8: (6, 6),
       9: (5, 5), 10: (3, 3), 11: (4, 4)}
_PE = {0: 4, 1: 5, 2: 3, 3: 5, 4: 3, 5: 3, 6: 4, 7: 4, 8: 6, 9: 3}
PINNED: dict[tuple[str, int, float], int] = {
    **{("pp", s, k): n for s, ns in _PP.items() for k, n in zip((10.0, 50.0), ns, strict=True)},
    **{("pe", s, 15.0): n for s, n in _PE.items()},
}


def solve_case(solver: MinScalingSolver, kind: str, seed: int, kappa: float) -> MinScaling:
    rng = np.random.default_rng(seed)
    if kind == "pp":
        a, b = random_pair(rng)
        return solver.polygons(a, b, kappa, gradients=False)
    a = random_convex_polygon(rng, int(rng.integers(3, 9)), 1.0)
    e = np.array([*rng.uniform(-4, 4, 2), 2.0, 0.3, 1.0])
    return solver.polygon_ellipse(a, e, kappa)


@pytest.mark.parametrize("case", list(PINNED), ids=lambda c: f"{c[0]}{c[1]}-k{c[2]:g}")
def test_iterations_within_pin(solver: MinScalingSolver, case: tuple[str, int, float]) -> None:
    r = solve_case(solver, *case)
    assert r.converged, r.status
    assert not r.flags & (FLAG_DUAL_FALLBACK | FLAG_COLD_RESTART), f"needed a fallback (flags {r.flags})"
    assert r.iterations <= PINNED[case] + MARGIN, (r.iterations, PINNED[case])


def test_total_iterations_within_pins(solver: MinScalingSolver) -> None:
    """The sum over all pins, with a 5 % allowance: a method that is slower on average fails here."""
    total = sum(solve_case(solver, *case).iterations for case in PINNED)
    assert total <= 1.05 * sum(PINNED.values()), (total, sum(PINNED.values()))
