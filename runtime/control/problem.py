"""The CBF rows of one step as the QP sees them (eq. 41): built from (h, L_f h, L_g h, active), inspectable,
then solved by :class:`runtime.control.chain.FallbackChain`.

Row j, when active, is L_g h_j u ≥ −Γ(h_j) − L_f h_j. It is normalised by ‖L_g h_j‖ (the feasible set is
unchanged), so that OSQP's tolerances are in units of the input: ĝ_j·u ≥ b̂_j with ‖ĝ_j‖ = 1. Special rows:

- ‖L_g h_j‖ < ``lg_floor``: no control authority. Dropped if it holds for every u (−Γ(h) − L_f h ≤ 0),
  otherwise no QP can help (``no_authority``; the chain goes straight to the braking link). Seen for an
  exactly head-on approach, where the smoothed centre distance of eq. 42 has a zero gradient.
- |b̂_j| ≥ :data:`BOUND_LIMIT` (e.g. γ = 1e50): far beyond every input in the box (|u| ≤ BOX_LIMIT), and
  beyond what OSQP takes (±1e30 is its infinity). b̂_j ≤ −BOUND_LIMIT holds for every admissible u: dropped.
  b̂_j ≥ BOUND_LIMIT holds for none (``beyond_reach``): the hard QP is skipped, and the relaxed QP gets
  b̂_j = BOUND_LIMIT — its optimum then maximises ĝ_j·u first, as it would for the true bound, to rounding —
  while slack and violation are reported against the true bound.

The hot path works on Python floats: for m = 2 and a handful of rows, NumPy's per-call overhead (several µs
per reduction) would dominate the step time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from runtime.barriers.barrier import dot
from runtime.control.class_k import GammaFn
from runtime.errors import InvalidParameterError, NonFiniteInputError

_new = tuple.__new__

#: |b̂| (input units) from which a row is treated as out of reach of every admissible input (see above).
BOUND_LIMIT = 1e20


class CbfProblem(NamedTuple):
    """One step's CBF-QP: min ‖u − u_ref‖²_W s.t. g[i]·u ≥ b[i] (i over the sent rows), lo ≤ u ≤ hi.

    Attributes
    ----------
    u_ref : list of float
        Reference input (m,).
    k : int
        Number of rows given (active or not); per-row outputs have this length.
    rows : list of int
        Index j of each row sent to the QP (active, with authority, not dropped).
    g, b, norms : lists
        Per sent row: the normalised L_g h_j (unit vector), the normalised bound b̂_j [input units] as sent
        to OSQP, and ‖L_g h_j‖ [1/s per input unit].
    dropped : sequence of int
        Active rows that hold for every admissible input (not sent).
    no_authority : sequence of (int, float)
        Active rows with ‖L_g h‖ < lg_floor that are violated: (j, −Γ(h_j) − L_f h_j [1/s]).
    beyond_reach : sequence of (int, int, float)
        Sent rows whose bound was clamped to BOUND_LIMIT: (position i in ``rows``, j, −Γ(h_j) − L_f h_j
        [1/s]).
    lo, hi : list of float
        The input box.
    h, lg : sequences
        The rows' h and L_g h as given (for reports and error context).
    """

    u_ref: list[float]
    k: int
    rows: list[int]
    g: list[list[float]]
    b: list[float]
    norms: list[float]
    dropped: Sequence[int]
    no_authority: Sequence[tuple[int, float]]
    beyond_reach: Sequence[tuple[int, int, float]]
    lo: list[float]
    hi: list[float]
    h: Sequence[float]
    lg: Sequence[Sequence[float]]


def build_problem(ur: list[float], h: Sequence[float], lf: Sequence[float], lg: Sequence[list[float]],
                  active: Sequence[bool], gamma: GammaFn, lg_floor: float, k_max: int, lo: list[float],
                  hi: list[float]) -> CbfProblem:
    """Normalise the active rows (see the module docstring). Inputs are plain floats of consistent lengths
    (``CbfQpController.build_problem`` checks user input).

    Raises
    ------
    NonFiniteInputError
        u_ref, a row's bound −Γ(h) − L_f h, or L_g h is not finite.
    InvalidParameterError
        More rows to send than ``k_max`` (the QP's ``max_constraints``).
    """
    isfinite, sqrt = math.isfinite, math.sqrt
    for x in ur:
        if not isfinite(x):
            raise NonFiniteInputError("u_ref must be finite", u_ref=ur)
    rows: list[int] = []
    gn: list[list[float]] = []
    bn: list[float] = []
    norms: list[float] = []
    dropped: list[int] | None = None  # allocated only when needed (rare)
    dead: list[tuple[int, float]] | None = None
    far: list[tuple[int, int, float]] | None = None
    for j, on in enumerate(active):
        if not on:
            continue
        g = lg[j]
        rhs = -gamma(h[j]) - lf[j]  # L_g h u ≥ rhs  (eq. 41)
        m2 = len(g) == 2  # m = 2 (the unicycle) unrolled: the sums of dot(), without the calls
        nrm = sqrt(g[0] * g[0] + g[1] * g[1]) if m2 else sqrt(dot(g, g))
        if not isfinite(nrm):  # |L_g h| ~1e155 or more overflows the square: measure without squaring
            nrm = math.hypot(*g)
        if not (isfinite(rhs) and isfinite(nrm)):
            raise NonFiniteInputError("non-finite CBF row (−Γ(h) − L_f h or L_g h)", row=j, h=h[j], lf=lf[j],
                                      lg=g, rhs=rhs)
        if nrm < lg_floor:
            if rhs > 0.0:
                dead = dead or []
                dead.append((j, rhs))
            continue
        bj = rhs / nrm
        if not -BOUND_LIMIT < bj < BOUND_LIMIT:
            if bj < 0.0:  # holds on the whole box (|ĝ·u| ≤ ‖u‖ ≪ BOUND_LIMIT)
                dropped = dropped or []
                dropped.append(j)
                continue
            far = far or []
            far.append((len(rows), j, rhs))
            bj = BOUND_LIMIT
        rows.append(j)
        gn.append([g[0] / nrm, g[1] / nrm] if m2 else [x / nrm for x in g])
        bn.append(bj)
        norms.append(nrm)
    if len(rows) > k_max:
        raise InvalidParameterError(f"{len(rows)} active CBF rows; the QP is built for "
                                    f"max_constraints={k_max}", rows=rows, max_constraints=k_max)
    # tuple.__new__ directly: the NamedTuple's generated __new__ is a Python-level call (~0.15 µs per step)
    return _new(CbfProblem, (ur, len(h), rows, gn, bn, norms, dropped or (), dead or (), far or (), lo, hi, h,
                             lg))


def row_violation(u: list[float], gn: list[list[float]], bn: list[float]) -> float:
    """Largest violation of the normalised rows at u (input units), −inf without rows."""
    worst = -math.inf
    for i, g in enumerate(gn):
        d = bn[i] - dot(g, u)
        if d > worst:
            worst = d
    return worst


def feasible(u: list[float], gn: list[list[float]], bn: list[float], lo: list[float],
             hi: list[float]) -> bool:
    """``violation(u, gn, bn, lo, hi) <= 0.0``, stopping at the first violated bound or row: the chain's
    reference shortcut (link 1) on the per-step path. The same differences are compared with 0; a NaN one
    counts as satisfied, as ``violation`` ignores it."""
    m2 = len(u) == 2
    if m2:  # m = 2 unrolled: the box differences of the loop below
        u0, u1 = u
        if lo[0] - u0 > 0.0 or u0 - hi[0] > 0.0 or lo[1] - u1 > 0.0 or u1 - hi[1] > 0.0:
            return False
    else:
        for i, x in enumerate(u):
            if lo[i] - x > 0.0 or x - hi[i] > 0.0:
                return False
    for i, g in enumerate(gn):
        # dot(g, u) for m = 2 unrolled (the same sum); dot() itself otherwise, with its length check
        d = bn[i] - (g[0] * u0 + g[1] * u1 if m2 and len(g) == 2 else dot(g, u))
        if d > 0.0:
            return False
    return True


def violation(u: list[float], gn: list[list[float]], bn: list[float], lo: list[float],
              hi: list[float]) -> float:
    """Largest violation of the normalised rows and the box at u (input units); ≤ 0 means feasible."""
    worst = -math.inf
    for i, x in enumerate(u):
        d = lo[i] - x
        if d > worst:
            worst = d
        d = x - hi[i]
        if d > worst:
            worst = d
    d = row_violation(u, gn, bn)
    return d if d > worst else worst


def max_violation(p: CbfProblem, u: list[float]) -> float:
    """max over the sent rows of (−Γ(h) − L_f h − L_g h u)⁺ at u [1/s], against the true bounds."""
    worst = 0.0
    gn, bn, norms = p.g, p.b, p.norms
    for i in range(len(bn)):
        d = (bn[i] - dot(gn[i], u)) * norms[i]
        if d > worst:
            worst = d
    for _, j, rhs in p.beyond_reach:
        d = rhs - dot(p.lg[j], u)
        if d > worst:
            worst = d
    return worst


def slack(p: CbfProblem, u: list[float]) -> list[float]:
    """Per row j (length k): the relaxation u needs, (−Γ(h_j) − L_f h_j − L_g h_j u)⁺ [1/s]; 0 elsewhere."""
    out = [0.0] * p.k
    gn, bn, norms = p.g, p.b, p.norms
    for i, j in enumerate(p.rows):
        out[j] = max(0.0, bn[i] - dot(gn[i], u)) * norms[i]
    for _, j, rhs in p.beyond_reach:
        out[j] = max(0.0, rhs - dot(p.lg[j], u))
    return out
