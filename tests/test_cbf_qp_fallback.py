"""The CBF-QP fallback chain where a mistake would otherwise go unnoticed (issue 13): the relaxed QP's input
against an independent solve of its documented cost, and the exact refinement of an OSQP iterate that is
feasible but stopped early."""

from __future__ import annotations

import numpy as np
import pytest
from qp_reference import kkt_qp, relaxed_qp

from runtime.control import STATUS_OPTIMAL, STATUS_RELAXED, CbfQpController

LO, HI = np.array([-1.0, -2.0]), np.array([1.0, 2.0])

# Rows G u ≥ b that conflict (no u satisfies them all), with the relaxed optimum strictly inside the box, so
# that only the cost ‖u − u_ref‖²_W + ρ1·Σs + ρ2·Σs² decides where u lies.
RELAXED_CASES = {
    # ρ1 matters: the third row is satisfiable but is traded against the deviation from u_ref
    "three-rows-small-rho": ([[1.0, 0.2], [-1.0, 0.1], [0.0, 1.0]], [0.5, 0.5, 0.3], [[1.0, 0.0], [0.0, 2.0]],
                             [0.8, -0.3], 0.2, 1.0),
    # the controller's default slack weights, opposite rows, a full weight matrix
    "opposite-rows-default-rho": ([[1.0, 0.5], [-1.0, -0.5]], [0.4, 0.6], [[2.0, 0.3], [0.3, 1.0]],
                                  [0.9, -0.5], 1e3, 1e3),
    "mixed-norms": ([[2.0, -1.0], [-1.0, 0.6], [0.3, 1.0]], [1.0, 0.8, -0.2], [[3.0, 0.0], [0.0, 1.0]],
                    [-0.4, 1.1], 1.0, 10.0),
}


def _check_relaxed(G, b, W, u_ref, rho1: float, rho2: float, atol: float) -> None:
    G, b, W, u_ref = (np.asarray(x, dtype=float) for x in (G, b, W, u_ref))
    k = len(b)
    assert kkt_qp(2.0 * W, -2.0 * W @ u_ref, np.vstack([G, np.eye(2), -np.eye(2)]),
                  np.concatenate([b, LO, -HI])) is None, "the rows must conflict"
    u_want, s_want = relaxed_qp(u_ref, W, G, b, LO, HI, rho1, rho2)
    assert np.all(u_want > LO + 1e-3) and np.all(u_want < HI - 1e-3), "optimum strictly inside the box"
    # The test can tell the documented slack weight from half of it.
    u_half, _ = relaxed_qp(u_ref, W, G, b, LO, HI, rho1, rho2 / 2.0)
    assert np.abs(u_half - u_want).max() > 100 * atol
    ctrl = CbfQpController(LO, HI, weights=W, max_constraints=k, slack_linear=rho1, slack_quadratic=rho2)
    sol = ctrl.solve(u_ref, np.zeros(k), -b, G, np.ones(k, dtype=bool))
    assert sol.status == STATUS_RELAXED
    np.testing.assert_allclose(sol.u, u_want, atol=atol)
    # Reported slack is in units of dh/dt: the normalised slack times ‖L_g h‖.
    np.testing.assert_allclose(sol.slack, s_want * np.linalg.norm(G, axis=1), atol=10 * atol)
    # ... and exactly what the applied u needs; the violation is the largest of them.
    np.testing.assert_allclose(sol.slack, np.maximum(0.0, b - G @ sol.u), rtol=0, atol=1e-12)
    assert sol.violation == pytest.approx(np.max(b - G @ sol.u), abs=1e-12)


@pytest.mark.parametrize("case", RELAXED_CASES.values(), ids=RELAXED_CASES.keys())
def test_relaxed_input_is_the_documented_optimum(case) -> None:
    _check_relaxed(*case, atol=1e-6)


def test_relaxed_input_random_conflicts() -> None:
    """Opposite rows that cannot both hold, plus a random third row, with random W and slack weights."""
    rng = np.random.default_rng(13)
    checked = 0
    while checked < 20:
        g = rng.normal(size=2)
        G = np.array([g, -g * rng.uniform(0.5, 2.0), rng.normal(size=2)])
        b = np.array([rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.6), rng.uniform(-1.0, 0.5)])
        L = rng.normal(size=(2, 2))
        W = L @ L.T + 0.2 * np.eye(2)
        u_ref = rng.uniform(-1.5, 1.5, size=2)
        rho1, rho2 = 10 ** rng.uniform(-1, 1), 10 ** rng.uniform(-0.3, 1.7)
        u_want, _ = relaxed_qp(u_ref, W, G, b, LO, HI, rho1, rho2)
        u_half, _ = relaxed_qp(u_ref, W, G, b, LO, HI, rho1, rho2 / 2.0)
        inside = np.all(u_want > LO + 1e-3) and np.all(u_want < HI - 1e-3)
        if not inside or np.abs(u_half - u_want).max() < 1e-3:
            continue  # pinned by the box, or the slack weight hardly moves u: not what this test is for
        _check_relaxed(G, b, W, u_ref, rho1, rho2, atol=1e-5)
        checked += 1


# Problems on which OSQP, stopped after 10 iterations, returns an iterate that satisfies the rows (to the
# acceptance tolerance) but is not the optimum: u_ref outside the box with a slack row, and an active row.
REFINE_CASES = {
    "box-active": ([3.0, 0.2], [1.0], [[0.0, 1.0]], [1.0, 0.2]),
    "row-active": ([0.0, 0.0], [-0.5], [[1.0, 1.0]], [0.25, 0.25]),
}


@pytest.mark.parametrize("case", REFINE_CASES.values(), ids=REFINE_CASES.keys())
def test_feasible_inexact_osqp_result_is_refined_to_the_optimum(case) -> None:
    u_ref, lf, lg, u_opt = case
    ctrl = CbfQpController(LO, HI, max_constraints=1, osqp_settings={"max_iter": 10})
    raw = []
    backend = ctrl._chain.hard  # record what OSQP itself returned, to show the refinement had work to do
    solve = backend.solve

    def spy(*args):
        res = solve(*args)
        raw.append(res)
        return res

    backend.solve = spy
    sol = ctrl.solve(u_ref, [0.0], lf, lg, [True])
    (res,) = raw
    assert res.iterations == 10 and res.status != 1  # OSQP stopped at max_iter, not converged
    x = np.clip(res.x, LO, HI)
    g = np.asarray(lg[0])
    assert (-lf[0] - g @ x) / np.linalg.norm(g) <= ctrl.accept_tol  # the iterate passes the row check
    assert np.abs(x - u_opt).max() > 1e-4  # ... and is not the optimum
    want = kkt_qp(2.0 * np.eye(2), -2.0 * np.asarray(u_ref), np.vstack([g, np.eye(2), -np.eye(2)]),
                  np.concatenate([[-lf[0]], LO, -HI]))
    np.testing.assert_allclose(want, u_opt, atol=1e-12)
    assert sol.status == STATUS_OPTIMAL
    np.testing.assert_allclose(sol.u, u_opt, atol=1e-9)
    assert sol.violation == 0.0 or sol.violation < 1e-12
