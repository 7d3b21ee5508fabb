"""Reference solvers for problem (8), independent of the generated Newton solver; used by tests and
benchmarks, never by the runtime.

- :func:`ipopt_min_scaling`: CasADi ``nlpsol('ipopt')`` on min α s.t. F_A(z) ≤ α, F_B(z) ≤ α with the same
  symbolic scaling functions (eq. 23).
- :func:`dual_lower_bound`: g(λ) = min_z λF_A(z) + (1 − λ)F_B(z) ≤ α* for any λ ∈ [0, 1] (weak duality),
  an unconstrained strictly convex problem that IPOPT solves reliably. With the upper bound max(F_A, F_B)
  at any z it certifies an α* value where the constrained IPOPT solve fails.

What IPOPT needs here (measured on 10,000 random pairs): ``bound_relax_factor = 0`` (its default shifts α by
~1e-8), a tight tolerance, the problem translated to the pair's midpoint (coordinates of 1e2 m with 0.1 m
shapes cost it digits), a box on z that cannot cut off the optimum (see below), α ≥ 0, and a start on the
segment between the centroids where F_A = F_B. Even so it stops at its iteration limit on ~1 % of pairs,
stuck at an infeasible point with α far below α*; a second attempt with a small initial barrier parameter and
a third with a limited-memory Hessian recover part of those.

Above κ ≈ 100 that formulation degrades (measured at κ 100–3000 on 300 pairs: all three attempts stop at
the iteration limit on 15 %, and successes take a median 82 iterations on 60): the Lagrangian's Hessian
λ∇²F_A + (1 − λ)∇²F_B is ~κ at the corners and ~κ e^{−κ·gap} along the edges, so the Newton step in z is
huge where the iterate lies off a corner. Traced on a κ = 1177 pair: at iteration 2 a step of length 303
takes α from 10.1 to 0.1, the linearized constraints accept it, the true F − α is then ~200, and 300
iterations at μ = 0.1 never restore feasibility.

:func:`ipopt_min_scaling_epigraph` moves κ out of the exponent: F(z) ≤ α ⇔ ln Σ_i exp(κ(s_i(z) − α)) ≤ 0
with s_i = a_i·(z − c) affine (eq. 23), so with one variable t_i per edge the constraints are
κ(s_i − α) ≤ t_i (linear) and ln Σ_i e^{t_i} ≤ 0, whose Hessian (softmax) is bounded by 1 for every κ.
The box t_i ∈ [−T, 0] (t_i ≤ 0 follows from ln Σ e^{t} ≤ 0) keeps the far edges, whose t_i the constraints
otherwise leave free, from running off (without it IPOPT solved 0 of 60 pairs); it can only raise the optimum,
by at most ln(1 + N e^{−T})/κ ≤ 8 e^{−40}/κ < 1e-17 (N ≤ 8, κ ≥ 1). Measured at κ 100–3000: it stops
short on 14 of 10,000 pairs (``tests/test_min_scaling.py::test_matches_ipopt_at_high_kappa``) and takes
21 iterations median, 38 max (100 pairs), its λ matching the generated solver's to 1.1e-10.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as cs
import numpy as np

from codegen.polygon import polygon_scaling, prepare_polygon

_BASE_OPTS = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-11,
    "ipopt.bound_relax_factor": 0.0, "ipopt.max_iter": 300,
}
_ATTEMPTS = (
    {"ipopt.hessian_approximation": "exact"},
    {"ipopt.hessian_approximation": "exact", "ipopt.mu_init": 1e-4, "ipopt.bound_push": 1e-9,
     "ipopt.bound_frac": 1e-9},
    {"ipopt.hessian_approximation": "limited-memory"},
)


@dataclass(frozen=True)
class ReferenceSolution:
    alpha: float
    z: np.ndarray
    lam: float
    success: bool
    iterations: int
    attempts: int


def _ccw(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    x, y = v[:, 0], v[:, 1]
    area2 = np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return v if area2 > 0 else v[::-1].copy()


def _centroid(v: np.ndarray) -> np.ndarray:
    """Area centroid (eq. 16) of a CCW polygon."""
    x, y = v[:, 0] - v[0, 0], v[:, 1] - v[0, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    return np.array([((x + x1) * cr).sum(), ((y + y1) * cr).sum()]) / (3 * cr.sum()) + v[0]


def _shapes(p: cs.SX, na: int, nb: int) -> tuple[cs.SX, cs.SX, cs.SX]:
    va = cs.reshape(p[: 2 * na], 2, na)
    vb = cs.reshape(p[2 * na: 2 * na + 2 * nb], 2, nb)
    return va, vb, p[-1]


@lru_cache(maxsize=256)
def _ipopt_solver(na: int, nb: int, attempt: int) -> cs.Function:
    x = cs.SX.sym("x", 3)  # (z_x, z_y, alpha)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 1)
    va, vb, kappa = _shapes(p, na, nb)
    fa = polygon_scaling(x[:2], va, cs.DM.ones(na), kappa)
    fb = polygon_scaling(x[:2], vb, cs.DM.ones(nb), kappa)
    nlp = {"x": x, "p": p, "f": x[2], "g": cs.vertcat(fa - x[2], fb - x[2])}
    opts = {**_BASE_OPTS, **_ATTEMPTS[attempt]}
    return cs.nlpsol(f"ipopt_min_scaling_{na}_{nb}_{attempt}", "ipopt", nlp, opts)


_T_FLOOR = 40.0  # lower bound T on the epigraph variables t_i (module docstring)


def _lse(t: cs.SX) -> cs.SX:
    m = cs.mmax(t)
    return m + cs.log(cs.sum1(cs.exp(t - m)))


@lru_cache(maxsize=256)
def _epigraph_solver(na: int, nb: int) -> cs.Function:
    x = cs.SX.sym("x", 3 + na + nb)  # (z_x, z_y, alpha, t_A, t_B)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 1)
    va, vb, kappa = _shapes(p, na, nb)
    z, alpha, ts = x[:2], x[2], (x[3: 3 + na], x[3 + na:])
    lin = [kappa * (_edge_values(z, v, n) - alpha) - t for v, t, n in ((va, ts[0], na), (vb, ts[1], nb))]
    nlp = {"x": x, "p": p, "f": alpha, "g": cs.vertcat(*lin, _lse(ts[0]), _lse(ts[1]))}
    return cs.nlpsol(f"ipopt_min_scaling_epigraph_{na}_{nb}", "ipopt", nlp, _BASE_OPTS)


def _edge_values(z: cs.SX, v: cs.SX, n: int) -> cs.SX:
    """s_i = a_i·(z − c) of eq. 23, the affine exponents of the LogSumExp."""
    a, c = prepare_polygon(v, cs.DM.ones(n))
    return cs.mtimes(a, z - c)


@lru_cache(maxsize=64)
def _edges(n: int) -> cs.Function:
    z, v = cs.SX.sym("z", 2), cs.SX.sym("v", 2, n)
    return cs.Function("edges", [z, v], [_edge_values(z, v, n)])


@lru_cache(maxsize=64)
def _merit(na: int, nb: int) -> cs.Function:
    z = cs.SX.sym("z", 2)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 1)
    va, vb, kappa = _shapes(p, na, nb)
    fa = polygon_scaling(z, va, cs.DM.ones(na), kappa)
    fb = polygon_scaling(z, vb, cs.DM.ones(nb), kappa)
    return cs.Function("merit", [z, p], [cs.vertcat(fa, fb)])


@lru_cache(maxsize=64)
def _dual_solver(na: int, nb: int) -> cs.Function:
    z = cs.SX.sym("z", 2)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 2)  # shapes, κ, λ
    va, vb, kappa = _shapes(p[:-1], na, nb)
    lam = p[-1]
    f = lam * polygon_scaling(z, va, cs.DM.ones(na), kappa) + (1 - lam) * polygon_scaling(
        z, vb, cs.DM.ones(nb), kappa)
    return cs.nlpsol(f"ipopt_dual_{na}_{nb}", "ipopt", {"x": z, "p": p, "f": f},
                     {**_BASE_OPTS, "ipopt.tol": 1e-12})


def _local(va: np.ndarray, vb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    va, vb = _ccw(va), _ccw(vb)
    o = 0.5 * (_centroid(va) + _centroid(vb))
    return va - o, vb - o, o


def _start(va: np.ndarray, vb: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Start z0 (F_A = F_B on the centroid segment), a0 = F(z0) ≥ α*, and the box (lbx, ubx) on (z, α)."""
    merit = _merit(len(va), len(vb))
    ca, cb = _centroid(va), _centroid(vb)
    s_lo, s_hi = 0.0, 1.0  # F_A − F_B increases along the segment from c_A to c_B: bisect
    for _ in range(50):
        s = 0.5 * (s_lo + s_hi)
        fa, fb = np.array(merit(ca + s * (cb - ca), p)).ravel()
        s_lo, s_hi = (s, s_hi) if fa < fb else (s_lo, s)
    z0 = ca + 0.5 * (s_lo + s_hi) * (cb - ca)
    a0 = float(np.max(np.array(merit(z0, p)).ravel()))  # an upper bound on α*
    # F_A(z) ≤ α implies max_i s_i ≤ α, i.e. z in the polygon scaled by α about c_A, so
    # |z − c_A|∞ ≤ α*·R_A ≤ a0·R_A: this box cannot cut off the optimum.
    half = 1.05 * a0 * float(np.max(np.linalg.norm(va - ca, axis=1))) + 1e-9
    lbx = [ca[0] - half, ca[1] - half, 0.0]
    ubx = [ca[0] + half, ca[1] + half, np.inf]
    return z0, a0, np.array(lbx), np.array(ubx)


def ipopt_min_scaling(va: np.ndarray, vb: np.ndarray, kappa: float) -> ReferenceSolution:
    """Solve problem (8) with IPOPT; polygons in either orientation, results in the input frame."""
    va, vb, o = _local(va, vb)
    na, nb = len(va), len(vb)
    p = np.concatenate([va.ravel(), vb.ravel(), [kappa]])
    z0, a0, lbx, ubx = _start(va, vb, p)
    x0 = [z0[0], z0[1], a0 * (1 + 1e-6) + 1e-9]
    for attempt in range(len(_ATTEMPTS)):
        solver = _ipopt_solver(na, nb, attempt)
        sol = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
        stats = solver.stats()
        if stats["return_status"] == "Solve_Succeeded":
            break
    x = np.array(sol["x"]).ravel()
    return ReferenceSolution(
        alpha=float(x[2]), z=x[:2] + o, lam=float(np.array(sol["lam_g"]).ravel()[0]),
        success=stats["return_status"] == "Solve_Succeeded", iterations=int(stats["iter_count"]),
        attempts=attempt + 1,
    )


def ipopt_min_scaling_epigraph(va: np.ndarray, vb: np.ndarray, kappa: float) -> ReferenceSolution:
    """Problem (8) in the epigraph form of the module docstring, for large κ; results in the input frame.

    Same start and box on (z, α) as :func:`ipopt_min_scaling`, t_i started at max(−T, κ(s_i(z0) − α0)) (a
    feasible point); λ is recovered as κ Σ_{i∈A} μ_i, μ_i the multipliers of A's linear rows (∂L/∂α = 0).
    """
    va, vb, o = _local(va, vb)
    na, nb = len(va), len(vb)
    p = np.concatenate([va.ravel(), vb.ravel(), [kappa]])
    z0, a0, lbx, ubx = _start(va, vb, p)
    alpha0 = a0 * (1 + 1e-6) + 1e-9
    t0 = [np.maximum(-0.999 * _T_FLOOR, kappa * (np.array(_edges(len(v))(z0, v.T)).ravel() - alpha0))
          for v in (va, vb)]
    solver = _epigraph_solver(na, nb)
    sol = solver(x0=np.concatenate([z0, [alpha0], *t0]), p=p,
                 lbx=np.concatenate([lbx, np.full(na + nb, -_T_FLOOR)]),
                 ubx=np.concatenate([ubx, np.zeros(na + nb)]), lbg=-np.inf, ubg=0.0)
    stats = solver.stats()
    x = np.array(sol["x"]).ravel()
    return ReferenceSolution(
        alpha=float(x[2]), z=x[:2] + o, lam=float(kappa * np.sum(np.array(sol["lam_g"]).ravel()[:na])),
        success=stats["return_status"] == "Solve_Succeeded", iterations=int(stats["iter_count"]), attempts=1,
    )


def dual_lower_bound(va: np.ndarray, vb: np.ndarray, kappa: float, lam: float, z0: np.ndarray) -> float:
    """g(λ) = min_z λF_A + (1 − λ)F_B ≤ α* (weak duality), by IPOPT from z0 (input frame)."""
    va, vb, o = _local(va, vb)
    na, nb = len(va), len(vb)
    solver = _dual_solver(na, nb)
    sol = solver(x0=np.asarray(z0, float) - o, p=np.concatenate([va.ravel(), vb.ravel(), [kappa, lam]]))
    if not solver.stats()["success"]:
        return -np.inf  # no certificate: a failed bound must not pass a test
    return float(sol["f"])


def upper_bound(va: np.ndarray, vb: np.ndarray, kappa: float, z: np.ndarray) -> float:
    """max(F_A(z), F_B(z)) ≥ α* for any z (input frame)."""
    va, vb, o = _local(va, vb)
    p = np.concatenate([va.ravel(), vb.ravel(), [kappa]])
    return float(np.max(np.array(_merit(len(va), len(vb))(np.asarray(z, float) - o, p)).ravel()))
