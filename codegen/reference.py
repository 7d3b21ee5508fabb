"""Reference solvers for problem (8): CasADi ``nlpsol('ipopt')`` on the same scaling functions.

Used by tests and benchmarks to check the generated Newton solver; never by the runtime. Seen here: IPOPT
needs ``bound_relax_factor = 0`` (its default shifts α by ~1e-8), a tight tolerance, and box bounds on z
with α ≥ 0 (without them it hits its iteration limit on far-apart pairs).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as cs
import numpy as np

from codegen.polygon import polygon_scaling


@dataclass(frozen=True)
class ReferenceSolution:
    alpha: float
    z: np.ndarray
    lam: float
    success: bool
    iterations: int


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


@lru_cache(maxsize=128)
def _ipopt_solver(na: int, nb: int, hessian: str = "exact") -> cs.Function:
    x = cs.SX.sym("x", 3)  # (z_x, z_y, alpha)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 1)
    va = cs.reshape(p[: 2 * na], 2, na)
    vb = cs.reshape(p[2 * na: 2 * na + 2 * nb], 2, nb)
    kappa = p[-1]
    fa = polygon_scaling(x[:2], va, cs.DM.ones(na), kappa)
    fb = polygon_scaling(x[:2], vb, cs.DM.ones(nb), kappa)
    nlp = {"x": x, "p": p, "f": x[2], "g": cs.vertcat(fa - x[2], fb - x[2])}
    opts = {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.tol": 1e-11, "ipopt.bound_relax_factor": 0.0, "ipopt.max_iter": 1000,
        "ipopt.hessian_approximation": hessian,
    }
    return cs.nlpsol(f"ipopt_min_scaling_{na}_{nb}_{hessian.replace('-', '_')}", "ipopt", nlp, opts)


@lru_cache(maxsize=64)
def _merit(na: int, nb: int) -> cs.Function:
    z = cs.SX.sym("z", 2)
    p = cs.SX.sym("p", 2 * na + 2 * nb + 1)
    va = cs.reshape(p[: 2 * na], 2, na)
    vb = cs.reshape(p[2 * na: 2 * na + 2 * nb], 2, nb)
    fa = polygon_scaling(z, va, cs.DM.ones(na), p[-1])
    fb = polygon_scaling(z, vb, cs.DM.ones(nb), p[-1])
    return cs.Function("merit", [z, p], [cs.vertcat(fa, fb)])


def ipopt_min_scaling(va: np.ndarray, vb: np.ndarray, kappa: float) -> ReferenceSolution:
    """Solve min α s.t. F_A(z) ≤ α, F_B(z) ≤ α (eq. 8) with IPOPT; polygons in either orientation.

    Exact Hessian first; if IPOPT reports failure (≈5 % of random pairs here, mostly its iteration limit),
    one retry with the limited-memory Hessian. ``success`` tells whether either attempt succeeded.
    """
    va, vb = _ccw(va), _ccw(vb)
    na, nb = len(va), len(vb)
    p = np.concatenate([va.ravel(), vb.ravel(), [kappa]])
    z0 = 0.5 * (va.mean(axis=0) + vb.mean(axis=0))
    a0 = float(np.max(np.array(_merit(na, nb)(z0, p)).ravel()))  # an upper bound on α*
    # Box on z, α ≥ 0 (without it IPOPT wanders on far-apart pairs). It cannot cut off the optimum:
    # F_A(z) ≤ α implies max_i s_i ≤ α, i.e. z in the polygon scaled by α about c_A, so
    # |z − c_A|∞ ≤ α*·R_A ≤ a0·R_A with R_A the largest vertex distance from the centroid.
    ca = _centroid(va)
    r_a = float(np.max(np.linalg.norm(va - ca, axis=1)))
    half = 1.05 * a0 * r_a + 1e-9
    lbx = [ca[0] - half, ca[1] - half, 0.0]
    ubx = [ca[0] + half, ca[1] + half, np.inf]
    a0 += 1.0  # strictly feasible start
    for hessian in ("exact", "limited-memory"):
        solver = _ipopt_solver(na, nb, hessian)
        sol = solver(x0=[z0[0], z0[1], a0], p=p, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
        stats = solver.stats()
        if stats["return_status"] == "Solve_Succeeded":
            break
    x = np.array(sol["x"]).ravel()
    lam_g = np.array(sol["lam_g"]).ravel()
    return ReferenceSolution(
        alpha=float(x[2]), z=x[:2], lam=float(lam_g[0]),
        success=stats["return_status"] == "Solve_Succeeded", iterations=int(stats["iter_count"]),
    )
