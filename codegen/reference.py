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
    allpts = np.vstack([va, vb])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    span = float(np.max(hi - lo))
    # Box on z around both shapes, α ≥ 0: without it IPOPT wanders on far-apart pairs.
    lbx = [lo[0] - 0.5 * span, lo[1] - 0.5 * span, 0.0]
    ubx = [hi[0] + 0.5 * span, hi[1] + 0.5 * span, np.inf]
    a0 = float(np.max(np.array(_merit(na, nb)(z0, p)).ravel())) + 1.0  # feasible start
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
