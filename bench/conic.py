"""Problem (8) with LSE-padded polygons (eq. 32) as an exponential-cone program, for Clarabel and SCS.

For polygon P with CCW vertices, centroid c (eq. 16) and half-planes F (z − c) ≤ b about it (eq. 14),
s_i(z) = a_i · (z − c) with a_i = F_i / b_i, and the padded scaling function is
F_P(z) = (1/κ) ln Σ_i exp(κ s_i(z)) (eq. 23). Then F_P(z) ≤ α ⟺ Σ_i exp(κ (s_i(z) − α)) ≤ 1, i.e.

    min α   s.t.   t_i ≥ exp(κ (s_i(z) − α))   [(κ (s_i − α), 1, t_i) ∈ K_exp],   Σ_{i ∈ P} t_i ≤ 1

for both polygons, in the variables x = (z_x, z_y, α, t_A, t_B). K_exp = cl{(x, y, w) : y > 0, y e^{x/y} ≤ w}
(the convention of both solvers). Both solvers take min qᵀx s.t. Ax + s = b, s ∈ K; rows are ordered
nonnegative cone first, then the exponential cones (the order SCS requires). z is expressed in a frame
centred between the centroids (α is translation invariant), as the generated solver does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ConicProblem:
    """Data of the exponential-cone program (see the module docstring)."""

    q: Array
    a: sparse.csc_matrix
    b: Array
    n_nonneg: int
    n_exp: int
    origin: Array


@dataclass(frozen=True)
class ConicResult:
    alpha: float
    z: Array
    status: str
    success: bool
    iterations: int
    solver_time_s: float  # as reported by the solver (setup + solve for SCS, solve for Clarabel)


def halfplane_rows(v: Array) -> tuple[Array, Array]:
    """(a_i rows (n, 2), centroid c) of a polygon (either winding): s_i(z) = a_i · (z − c)."""
    v = np.asarray(v, dtype=float)
    x, y = v[:, 0] - v[0, 0], v[:, 1] - v[0, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        v, x, y = v[::-1], x[::-1], y[::-1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    c = np.array([np.sum((x + xn) * cr), np.sum((y + yn) * cr)]) / (3 * cr.sum()) + v[0]
    xt, yt = v[:, 0] - c[0], v[:, 1] - c[1]
    xtn, ytn = np.roll(xt, -1), np.roll(yt, -1)
    f = np.column_stack([ytn - yt, xt - xtn])  # F_i of eq. 14
    b = xt * ytn - xtn * yt  # b_i > 0 (Lemma 3)
    return f / b[:, None], c


def exp_cone_problem(va: Array, vb: Array, kappa: float) -> ConicProblem:
    """Assemble q, A, b of the program for polygons A and B at sharpness κ."""
    (aa, ca), (ab, cb) = halfplane_rows(va), halfplane_rows(vb)
    o = 0.5 * (ca + cb)
    na, nb = aa.shape[0], ab.shape[0]
    n_var = 3 + na + nb
    rows, cols, vals = [], [], []
    b = np.zeros(2 + 3 * (na + nb))
    b[0:2] = 1.0  # Σ t ≤ 1 per polygon: s = 1 − Σ t ≥ 0
    for k in range(na + nb):
        rows.append(0 if k < na else 1)
        cols.append(3 + k)
        vals.append(1.0)
    for k, (ai, ci) in enumerate([(r, ca) for r in aa] + [(r, cb) for r in ab]):
        r0 = 2 + 3 * k
        # s1 = κ (a_i·z − a_i·(c − o) − α) = b1 − A1 x
        rows += [r0, r0, r0]
        cols += [0, 1, 2]
        vals += [-kappa * ai[0], -kappa * ai[1], kappa]
        b[r0] = -kappa * float(ai @ (ci - o))
        b[r0 + 1] = 1.0  # s2 = 1
        rows.append(r0 + 2)  # s3 = t_i
        cols.append(3 + k)
        vals.append(-1.0)
    a = sparse.csc_matrix((vals, (rows, cols)), shape=(b.size, n_var))
    q = np.zeros(n_var)
    q[2] = 1.0
    return ConicProblem(q, a, b, 2, na + nb, o)


def solve_clarabel(va: Array, vb: Array, kappa: float, tol: float = 1e-10) -> ConicResult:
    """Build and solve with Clarabel (interior point); tolerances tightened from the 1e-8 defaults."""
    import clarabel

    p = exp_cone_problem(va, vb, kappa)
    n = p.q.size
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = tol
    settings.tol_ktratio = 1e-8
    cones = [clarabel.NonnegativeConeT(p.n_nonneg)] + [clarabel.ExponentialConeT()] * p.n_exp
    solver = clarabel.DefaultSolver(sparse.csc_matrix((n, n)), p.q, p.a, p.b, cones, settings)
    sol = solver.solve()
    x = np.asarray(sol.x)
    status = str(sol.status)
    return ConicResult(float(x[2]), x[:2] + p.origin, status, status == "Solved", int(sol.iterations),
                       float(sol.solve_time))


def solve_scs(va: Array, vb: Array, kappa: float, eps: float = 1e-9, max_iters: int = 100_000) -> ConicResult:
    """Build and solve with SCS (first-order, ADMM); eps tightened from the 1e-4 defaults."""
    import scs

    p = exp_cone_problem(va, vb, kappa)
    data = {"A": p.a, "b": p.b, "c": p.q}
    cone = {"l": p.n_nonneg, "ep": p.n_exp}
    solver = scs.SCS(data, cone, verbose=False, eps_abs=eps, eps_rel=eps, max_iters=max_iters)
    sol = solver.solve()
    info = sol["info"]
    x = np.asarray(sol["x"])
    return ConicResult(float(x[2]), x[:2] + p.origin, str(info["status"]), info["status"] == "solved",
                       int(info["iter"]), 1e-3 * (float(info["setup_time"]) + float(info["solve_time"])))


def timed(fn, *args: object) -> tuple[ConicResult, float]:
    """(result, wall time [s]) of one call, problem assembly included."""
    t0 = time.perf_counter()
    r = fn(*args)
    return r, time.perf_counter() - t0
