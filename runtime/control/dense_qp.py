"""Exact dense solver of the CBF-QP (eq. 41 with the input box) and of its slack relaxation, by enumeration of
active sets with KKT verification: the reference of ``codegen/csrc/dense_qp.c``, operation for operation.

With m inputs and r normalised rows ĝ_i·u ≥ b̂_i (unit ĝ_i, input units):

    hard:     min ‖u − u_ref‖²_W                                  s.t. rows, lo ≤ u ≤ hi
    relaxed:  min ‖u − u_ref‖²_W + Σ_i ρ1 s_i + ρ2 s_i²           s.t. ĝ_i·u + s_i ≥ b̂_i, s_i ≥ 0, box

(the two QPs of :mod:`runtime.control.chain`). At the optimum of the relaxed QP s_i = max(0, b̂_i − ĝ_i·u),
so each row is *free* (ĝ·u ≥ b̂), *kink* (ĝ·u = b̂, multiplier in [0, ρ1]; hard QP: [0, ∞)) or *penalised*
(ĝ·u < b̂: ρ1 t + ρ2 t² of t = b̂ − ĝ·u enters the cost). Candidates: equality sets E of size 0 … m over the
atoms (kink rows 0 … r−1, lower bounds r … r+m−1, upper bounds r+m … r+2m−1) in lexicographic order, and
for each E the penalised-row masks 0 … 2^r − 1 (relaxed QP only) without rows of E. The first candidate
whose KKT point is primal feasible with admissible multipliers (to :data:`TOL`) is the unique optimum
(W ≻ 0: strictly convex). The cost grows as C(r + 2m, ≤ m)·2^r: fine for the few rows of a control step
(:data:`M_MAX`, :data:`R_MAX`).
"""

from __future__ import annotations

import itertools
import math

#: Largest input and row counts (as compiled in ``dense_qp.h``).
M_MAX, R_MAX = 4, 6
#: Feasibility and multiplier tolerance [input units].
TOL = 1e-9
#: A pivot at most PIVOT times the largest |K_ij| marks the KKT matrix singular (candidate skipped).
PIVOT = 1e-12


def _gauss(k: list[list[float]], n: int) -> list[float] | None:
    """Solve the augmented n × (n + 1) system ``k`` (overwritten) with partial pivoting (first largest)."""
    scale = 0.0
    for i in range(n):
        for j in range(n):
            if abs(k[i][j]) > scale:
                scale = abs(k[i][j])
    if not (scale > 0.0) or not math.isfinite(scale):
        return None
    for c in range(n):
        piv = c
        for i in range(c + 1, n):
            if abs(k[i][c]) > abs(k[piv][c]):
                piv = i
        if not abs(k[piv][c]) > PIVOT * scale:
            return None
        if piv != c:
            k[c], k[piv] = k[piv], k[c]
        for i in range(c + 1, n):
            f = k[i][c] / k[c][c]
            if f == 0.0:
                continue
            ki, kc = k[i], k[c]
            for j in range(c, n + 1):
                ki[j] -= f * kc[j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = k[i][n]
        for j in range(i + 1, n):
            s -= k[i][j] * x[j]
        x[i] = s / k[i][i]
    for v in x:
        if not math.isfinite(v):
            return None
    return x


class DenseQp:
    """One problem of the module docstring; :meth:`solve` returns u* or None.

    Parameters
    ----------
    w : (m, m) nested list
        SPD weight W.
    u_ref : (m,) list
    g, b : lists
        The r normalised rows ĝ_i (unit vectors) and bounds b̂_i [input units].
    lo, hi : (m,) lists
        The input box.
    rho1, rho2 : float
        Slack weights (relaxed QP only).
    relaxed : bool
        Solve the relaxed QP instead of the hard one.
    """

    def __init__(self, w: list[list[float]], u_ref: list[float], g: list[list[float]], b: list[float],
                 lo: list[float], hi: list[float], rho1: float = 0.0, rho2: float = 0.0,
                 relaxed: bool = False) -> None:
        self.m, self.r = len(u_ref), len(b)
        self.w, self.u_ref, self.g, self.b, self.lo, self.hi = w, u_ref, g, b, lo, hi
        self.rho1, self.rho2, self.relaxed = rho1, rho2, relaxed
        self.solves = 0

    def _atom(self, a: int) -> tuple[list[float], float]:
        m, r = self.m, self.r
        row = [0.0] * m
        if a < r:
            return [self.g[a][j] for j in range(m)], self.b[a]
        if a < r + m:
            row[a - r] = 1.0
            return row, self.lo[a - r]
        row[a - r - m] = -1.0
        return row, -self.hi[a - r - m]

    def _candidate(self, e: tuple[int, ...], mask: int) -> list[float] | None:
        m, r, s = self.m, self.r, len(e)
        n = m + s
        w, ur = self.w, self.u_ref
        k = [[0.0] * (n + 1) for _ in range(n)]
        for i in range(m):  # H = 2W + 2ρ2 Σ_P ĝĝᵀ, −f = 2W u_ref + Σ_P (ρ1 + 2ρ2 b̂) ĝ
            acc = 0.0
            for j in range(m):
                k[i][j] = 2.0 * w[i][j]
                acc += 2.0 * w[i][j] * ur[j]
            k[i][n] = acc
        for q in range(r):
            if not (mask >> q) & 1:
                continue
            g = self.g[q]
            lin = self.rho1 + 2.0 * self.rho2 * self.b[q]
            for i in range(m):
                for j in range(m):
                    k[i][j] += 2.0 * self.rho2 * g[i] * g[j]
                k[i][n] += lin * g[i]
        for t in range(s):  # [H, −Aᵀ; A, 0] [u; μ] = [−f; c]
            arow, c = self._atom(e[t])
            for i in range(m):
                k[i][m + t] = -arow[i]
                k[m + t][i] = arow[i]
            k[m + t][n] = c
        x = _gauss(k, n)
        if x is None:
            return None
        for t in range(s):
            mu = x[m + t]
            if mu < -TOL:
                return None
            if self.relaxed and e[t] < r and mu > self.rho1 + TOL * max(1.0, self.rho1):
                return None
        lo, hi = self.lo, self.hi
        for j in range(m):
            if x[j] < lo[j] - TOL or x[j] > hi[j] + TOL:
                return None
        for q in range(r):
            if q in e:
                continue
            t_q = self.b[q]
            for j in range(m):
                t_q -= self.g[q][j] * x[j]
            if (t_q < -TOL) if (mask >> q) & 1 else (t_q > TOL):
                return None
        return [min(max(x[j], lo[j]), hi[j]) for j in range(m)]

    def solve(self) -> list[float] | None:
        """The exact minimiser (clipped to the box), or None (hard QP: infeasible)."""
        m, r = self.m, self.r
        self.solves = 0
        if not (1 <= m <= M_MAX and 0 <= r <= R_MAX):
            return None
        na = r + 2 * m
        top = 1 << r if self.relaxed else 1
        for s in range(min(m, na) + 1):
            for e in itertools.combinations(range(na), s):  # lexicographic, as dense_qp.c
                if any(r <= a < r + m and a + m in e for a in e):
                    continue  # both bounds of one input
                in_e = 0
                for a in e:
                    if a < r:
                        in_e |= 1 << a
                for mask in range(top):
                    if mask & in_e:
                        continue
                    self.solves += 1
                    u = self._candidate(e, mask)
                    if u is not None:
                        return u
        return None
