"""Exact active-set solution of the hard CBF-QP around an OSQP iterate (off the per-step path).

ADMM stalls when a row is nearly parallel to a bound, reports a degenerate feasible set infeasible, or stops
at max_iter close to the optimum; the fallback chain then asks :func:`refine` for the exact minimiser.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from runtime.barriers.barrier import Array


def refine(ur: list[float], W: Array, gn: list[list[float]], bn: list[float], lo: list[float],
           hi: list[float], guess: list[float] | None, max_candidates: int = 8) -> list[float] | None:
    """Exact minimiser of ‖u − u_ref‖²_W over {gn u ≥ bn, lo ≤ u ≤ hi} by active-set enumeration, or None.

    Constraints a·u ≥ c within 1e-2 of active at ``guess`` (all of them without a guess; at most
    ``max_candidates``, the closest) are tried as equality sets of size 1 … m. A point that is primal
    feasible with non-negative multipliers satisfies the KKT conditions of this convex QP (eq. 41 with the
    box), hence is the optimum; among several such candidates the cheapest is kept.

    Parameters
    ----------
    ur : (m,) list
        u_ref, in input units.
    W : (m, m) array
        SPD weight of the cost.
    gn, bn : lists
        Normalised CBF rows ĝ_j·u ≥ b̂_j (unit ĝ_j, input units).
    lo, hi : (m,) lists
        The box.
    guess : (m,) list or None
        OSQP's iterate, clipped to the box.

    Returns
    -------
    list or None
        u* (clipped to the box against rounding), or None if no candidate set satisfies the KKT conditions.
    """
    m = len(ur)
    eye = np.eye(m)
    A = np.array([*gn, *eye, *(-eye)]).reshape(-1, m)
    c = np.array([*bn, *lo, *(-x for x in hi)])
    if guess is not None:
        res = A @ np.array(guess) - c
        cand = [int(i) for i in np.argsort(np.abs(res)) if abs(res[i]) <= 1e-2][:max_candidates]
    else:
        cand = list(range(len(c)))[:max_candidates]
    W2, u0 = 2.0 * W, np.array(ur)
    best, best_cost = None, math.inf
    for r in range(1, m + 1):
        for act in itertools.combinations(cand, r):
            Aa = A[list(act)]
            K = np.block([[W2, -Aa.T], [Aa, np.zeros((r, r))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([W2 @ u0, c[list(act)]]))
            except np.linalg.LinAlgError:
                continue
            u, lam = sol[:m], sol[m:]
            if np.all(lam >= -1e-9) and np.all(A @ u >= c - 1e-9):
                cost = float((u - u0) @ W @ (u - u0))
                if cost < best_cost:
                    best, best_cost = u, cost
    if best is None:
        return None
    out: list[float] = best.tolist()
    return [min(max(v, a), b) for v, a, b in zip(out, lo, hi, strict=True)]
