"""Independent exact QP solves for the CBF-QP tests (no OSQP, no code of runtime.control).

``kkt_qp`` enumerates active sets of a small convex QP; a point that is primal feasible with non-negative
multipliers satisfies its KKT conditions, hence is the optimum. ``relaxed_qp`` states the relaxed problem of
the fallback chain's third link from its documentation and solves it with ``kkt_qp``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def kkt_qp(P: Array, q: Array, A: Array, c: Array) -> Array | None:
    """Exact minimiser of ½xᵀPx + qᵀx s.t. A x ≥ c (P ≻ 0) by active-set enumeration; None if infeasible."""
    n = P.shape[0]
    best, best_cost = None, math.inf
    for r in range(n + 1):
        for act in itertools.combinations(range(len(c)), r):
            Aa = A[list(act)]
            K = np.block([[P, -Aa.T], [Aa, np.zeros((r, r))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([-q, c[list(act)]]))
            except np.linalg.LinAlgError:
                continue
            x, lam = sol[:n], sol[n:]
            if np.all(lam >= -1e-9) and np.all(A @ x >= c - 1e-9):
                cost = 0.5 * x @ P @ x + q @ x
                if cost < best_cost:
                    best, best_cost = x, cost
    return best


def relaxed_qp(u_ref: Array, W: Array, G: Array, b: Array, lo: Array, hi: Array, rho1: float,
               rho2: float) -> tuple[Array, Array]:
    """(u, s) minimising ‖u − u_ref‖²_W + ρ1·Σs + ρ2·Σs² s.t. ĝ_j·u + s_j ≥ b̂_j, s ≥ 0, lo ≤ u ≤ hi.

    ĝ_j, b̂_j are the rows G u ≥ b normalised by ‖G_j‖ (the documented relaxation: L_f h + L_g h u +
    ‖L_g h‖ s ≥ −Γ(h)), so s is in input units.
    """
    m, k = len(u_ref), len(b)
    nrm = np.linalg.norm(G, axis=1)
    Gn, bn = G / nrm[:, None], b / nrm
    P = np.zeros((m + k, m + k))
    P[:m, :m] = 2.0 * W
    P[m:, m:] = 2.0 * rho2 * np.eye(k)
    q = np.concatenate([-2.0 * W @ u_ref, np.full(k, rho1)])
    eye_m, zero_mk = np.eye(m), np.zeros((m, k))
    A = np.vstack([np.hstack([Gn, np.eye(k)]), np.hstack([eye_m, zero_mk]), np.hstack([-eye_m, zero_mk]),
                   np.hstack([np.zeros((k, m)), np.eye(k)])])
    c = np.concatenate([bn, lo, -np.asarray(hi), np.zeros(k)])
    x = kkt_qp(P, q, A, c)
    assert x is not None, "the relaxed QP is always feasible (hard box, free slack)"
    return x[:m], x[m:]
