"""CBF-QP controller (eq. 41) on hand-made rows: optimality against an independent 2D QP solver, row
switching on a fixed sparsity, the fallback chain and its statuses, typed errors, the step record."""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.barriers.barrier import BodyGradient, BodyRates, CbfEvaluation, lie_derivatives
from runtime.control import (
    STATUS_BRAKE,
    STATUS_INEXACT,
    STATUS_OPTIMAL,
    STATUS_REFERENCE,
    STATUS_RELAXED,
    BodyState,
    CbfQpController,
    ObstacleTerm,
    OsqpResult,
)
from runtime.errors import NonFiniteInputError, QpInfeasibleError
from runtime.native.paths import REPO_ROOT

LO, HI = np.array([-1.0, -2.0]), np.array([1.0, 2.0])
TOL = 2e-5  # OSQP eps 1e-6 on normalised rows, plus the acceptance tolerance


def reference_qp(u_ref, W, G, b, lo, hi):
    """Exact minimiser of ‖u − u_ref‖²_W s.t. G u ≥ b, lo ≤ u ≤ hi in 2D, by enumerating active sets.

    Every constraint as a row a·u ≥ c; for each set of ≤ 2 rows taken as equalities solve the KKT system,
    keep primal-feasible candidates with non-negative multipliers. Independent of OSQP. None if infeasible.
    """
    A = [*G, [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
    c = [*b, lo[0], lo[1], -hi[0], -hi[1]]
    A, c = np.array(A, float), np.array(c, float)
    best, best_cost = None, math.inf
    for r in range(3):
        for act in itertools.combinations(range(len(c)), r):
            Aa = A[list(act)]
            K = np.block([[2 * W, -Aa.T], [Aa, np.zeros((r, r))]]) if r else 2 * W
            rhs = np.concatenate([2 * W @ u_ref, c[list(act)]]) if r else 2 * W @ u_ref
            try:
                sol = np.linalg.solve(K, rhs)
            except np.linalg.LinAlgError:
                continue
            u, lam = sol[:2], sol[2:]
            if np.any(A @ u < c - 1e-9) or np.any(lam < -1e-9):
                continue
            cost = (u - u_ref) @ W @ (u - u_ref)
            if cost < best_cost:
                best, best_cost = u, cost
    return best


def gradient(pos=(0.0, 0.0), orient=(0.0,), vel=(0.0, 0.0)) -> BodyGradient:
    return BodyGradient(np.array(pos, float), np.array(orient, float), np.array(vel, float))


def evaluation(h, active=True, grad_a=None, alpha0_dot=0.0) -> CbfEvaluation:
    z = gradient()
    return CbfEvaluation(h=h, alpha=h + 1.0, alpha0=1.0, alpha0_dot=alpha0_dot, d_min=2.0, active=active,
                         grad_a=grad_a or z, grad_b=z)


row = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-2, 2))


@settings(max_examples=150, deadline=None)
@given(rows=st.lists(row, min_size=1, max_size=3), u_ref=st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
       w2=st.floats(0.1, 20.0))
def test_matches_independent_qp(rows, u_ref, w2) -> None:
    W = np.diag([1.0, w2])
    G = np.array([r[:2] for r in rows])
    b = np.array([r[2] for r in rows])
    if np.any(np.linalg.norm(G, axis=1) < 1e-3):
        return  # no-authority rows are covered by their own test
    ctrl = CbfQpController(LO, HI, weights=[1.0, w2], gamma=1.0, max_constraints=3)
    # row j: L_f h + L_g h u ≥ −γ h with γ = 1, h = 0 → G u ≥ −lf; choose lf = −b
    sol = ctrl.solve(u_ref, np.zeros(len(b)), -b, G, np.ones(len(b), bool), u_brake=[0.0, 0.0])
    ref = reference_qp(np.array(u_ref), W, G, b, LO, HI)
    gap = np.max((b - G @ sol.u) / np.linalg.norm(G, axis=1))  # normalised row violation
    if ref is None:  # infeasible: relaxed, unless only by less than the acceptance tolerance
        assert sol.status == STATUS_RELAXED and sol.violation > 0 or gap <= TOL
        assert np.all((sol.u >= LO) & (sol.u <= HI))
        return
    assert np.all((sol.u >= LO) & (sol.u <= HI))
    if sol.status == STATUS_RELAXED:
        # Only for near-degenerate feasible sets (a single box corner, or a row nearly parallel to a bound,
        # where ADMM stalls): the relaxation then needs a negligible slack.
        assert sol.violation < 1e-4
        return
    assert gap <= TOL
    # A feasible but inexact OSQP iterate is refined to the exact optimum (never ``feasible_inexact`` here).
    assert sol.status in (STATUS_OPTIMAL, STATUS_REFERENCE)
    # Optimality by cost: with a row nearly parallel to a bound, a violation within tolerance can move u a
    # long way at almost no cost, so u itself is compared only where the problem is well conditioned.
    cost = lambda u: float((u - u_ref) @ W @ (u - u_ref))  # noqa: E731
    assert cost(sol.u) <= cost(ref) + 1e-4 * (1.0 + cost(ref))
    if len(rows) == 1 and min(abs(G[0, 0]), abs(G[0, 1])) / np.abs(G[0]).max() > 0.05:
        np.testing.assert_allclose(sol.u, ref, atol=1e-3 * (1.0 + np.abs(ref).max()))


def test_single_row_closed_form() -> None:
    # One row g·u ≥ c, box inactive: u* = u_ref + W⁻¹g (c − g·u_ref)/(gᵀW⁻¹g).
    W = np.diag([1.0, 4.0])
    g, c, u_ref = np.array([0.6, -0.3]), 0.5, np.array([0.1, 0.2])
    ctrl = CbfQpController([-10, -10], [10, 10], weights=[1.0, 4.0], gamma=2.0, max_constraints=1)
    h = 0.1  # rhs = −γh − lf = c → lf = −c − γh
    sol = ctrl.solve(u_ref, [h], [-c - 2.0 * h], [g], [True])
    winv_g = np.linalg.solve(W, g)
    expect = u_ref + winv_g * (c - g @ u_ref) / (g @ winv_g)
    assert sol.status == STATUS_OPTIMAL
    np.testing.assert_allclose(sol.u, expect, atol=1e-5)


def test_rows_switch_on_and_off_on_fixed_sparsity() -> None:
    ctrl = CbfQpController(LO, HI, weights=[1.0, 3.0], max_constraints=3)
    rng = np.random.default_rng(3)
    G = rng.normal(size=(3, 2))
    for _ in range(60):
        active = rng.random(3) < 0.6
        b = rng.normal(scale=0.5, size=3)
        u_ref = rng.normal(size=2)
        sol = ctrl.solve(u_ref, np.zeros(3), -b, G, active)
        ref = reference_qp(u_ref, np.diag([1.0, 3.0]), G[active], b[active], LO, HI)
        if ref is None:
            assert sol.status == STATUS_RELAXED
        else:
            np.testing.assert_allclose(sol.u, ref, atol=2e-4)
    stats = ctrl.stats
    assert sum(stats[s] for s in (STATUS_OPTIMAL, STATUS_REFERENCE, STATUS_RELAXED, STATUS_INEXACT)) == 60


def test_inactive_rows_do_not_constrain() -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=2)
    # Violated rows, but inactive: u_ref (inside the box) is the optimum.
    sol = ctrl.solve([0.3, -0.4], [-5.0, -5.0], [-10.0, -10.0], [[1.0, 0.0], [0.0, 1.0]], [False, False])
    assert sol.status == STATUS_REFERENCE
    np.testing.assert_array_equal(sol.u, [0.3, -0.4])
    # Outside the box: clipped by the QP, not passed through.
    sol = ctrl.solve([3.0, -4.0], [0.0, 0.0], [0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], [False, False])
    assert sol.status == STATUS_OPTIMAL
    np.testing.assert_allclose(sol.u, [1.0, -2.0], atol=1e-5)


def test_nonlinear_gamma_enters_the_row() -> None:
    gam = lambda h: h**3 + 0.5 * h  # noqa: E731 - extended class-K
    ctrl = CbfQpController(LO, HI, gamma=gam, max_constraints=1)
    h, lf, g = -0.8, 0.1, np.array([1.0, 0.0])
    sol = ctrl.solve([0.0, 0.0], [h], [lf], [g], [True])
    assert sol.status == STATUS_OPTIMAL
    assert sol.u[0] == pytest.approx(-gam(h) - lf, abs=1e-5)  # active: L_f h + L_g h u = −Γ(h)


def test_infeasible_row_is_relaxed_with_reported_slack() -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=2)
    # Needs u1 ≥ 3 but u1 ≤ 1; the second row is satisfiable and must still hold.
    sol = ctrl.solve([0.0, 0.0], [0.0, 0.0], [-3.0, -0.5], [[1.0, 0.0], [0.0, 1.0]], [True, True])
    assert sol.status == STATUS_RELAXED
    assert sol.u[0] == pytest.approx(1.0, abs=1e-6)
    assert sol.u[1] >= 0.5 - 1e-4
    assert sol.slack[0] == pytest.approx(2.0, abs=1e-3) and sol.slack[1] == pytest.approx(0.0, abs=1e-4)
    assert sol.violation == pytest.approx(2.0, abs=1e-3)
    assert ctrl.stats["hard_failures"] == 1 and ctrl.stats[STATUS_RELAXED] == 1


def test_row_without_authority() -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    # Holds whatever u is (rhs = −γh − lf ≤ 0): dropped.
    sol = ctrl.solve([0.2, 0.1], [1.0], [0.0], [[0.0, 0.0]], [True])
    assert sol.status == STATUS_REFERENCE
    # Violated and no input can change it: braking law.
    sol = ctrl.solve([0.2, 0.1], [-1.0], [0.0], [[0.0, 0.0]], [True], u_brake=[0.0, -5.0])
    assert sol.status == STATUS_BRAKE
    np.testing.assert_array_equal(sol.u, [0.0, -2.0])  # clipped to the box
    assert sol.violation == pytest.approx(1.0)
    with pytest.raises(QpInfeasibleError) as err:
        ctrl.solve([0.2, 0.1], [-1.0], [0.0], [[0.0, 0.0]], [True])
    assert err.value.context["rows_without_authority"] == [(0, 1.0)]


def test_degenerate_rows_are_solved_exactly() -> None:
    # A row 0.45° off the bound u1 ≤ 1 (ADMM stalls here): optimum (1, 0) with both active.
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    sol = ctrl.solve([0.0, -1.0], [0.0], [-1.0], [[1.0, 0.0078125]], [True])
    assert sol.status == STATUS_OPTIMAL
    np.testing.assert_allclose(sol.u, [1.0, 0.0], atol=1e-9)
    # The only feasible point is a corner of the box.
    sol = ctrl.solve([0.0, 0.0], [0.0], [-2.0], [[1.75, 0.125]], [True])
    assert sol.status == STATUS_OPTIMAL
    np.testing.assert_allclose(sol.u, [1.0, 2.0], atol=1e-6)


def test_brake_when_both_qps_fail(monkeypatch) -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    broken = OsqpResult(status=11, iterations=0, x=None)  # OSQP_UNSOLVED
    monkeypatch.setattr(ctrl._chain.hard, "solve", lambda *a: broken)
    monkeypatch.setattr(ctrl._chain.relaxed, "solve", lambda *a: broken)
    monkeypatch.setattr("runtime.control.chain.refine", lambda *a, **k: None)
    sol = ctrl.solve([0.5, 0.5], [0.0], [-0.9], [[1.0, 0.0]], [True], u_brake=[0.0, -1.0])
    assert sol.status == STATUS_BRAKE
    np.testing.assert_array_equal(sol.u, [0.0, -1.0])
    with pytest.raises(QpInfeasibleError) as err:
        ctrl.solve([0.5, 0.5], [0.0], [-0.9], [[1.0, 0.0]], [True])
    assert err.value.context["u_ref"] == [0.5, 0.5]
    assert ctrl.stats[STATUS_BRAKE] == 1 and ctrl.stats["hard_failures"] == 2


def test_invalid_input_raises() -> None:
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    with pytest.raises(NonFiniteInputError):
        ctrl.solve([math.nan, 0.0], [0.0], [0.0], [[1.0, 0.0]], [True])
    with pytest.raises(NonFiniteInputError):
        ctrl.solve([0.0, 0.0], [0.0], [math.inf], [[1.0, 0.0]], [True])
    with pytest.raises(ValueError, match="max_constraints"):
        ctrl.solve([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], [True, True])
    with pytest.raises(ValueError):
        CbfQpController([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError):
        CbfQpController(LO, HI, gamma=lambda h: h * h)  # not class-K
    with pytest.raises(ValueError):
        CbfQpController(LO, HI, weights=[[1.0, 2.0], [2.0, 1.0]])  # indefinite


def test_full_weight_matrix() -> None:
    W = np.array([[2.0, 0.6], [0.6, 1.0]])
    ctrl = CbfQpController([-10, -10], [10, 10], weights=W, max_constraints=1)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-1.0], [[1.0, 1.0]], [True])
    ref = reference_qp(np.zeros(2), W, np.array([[1.0, 1.0]]), np.array([1.0]), [-10, -10], [10, 10])
    np.testing.assert_allclose(sol.u, ref, atol=1e-5)


def test_step_evaluations_builds_rows_with_lie_derivatives() -> None:
    ga = gradient(pos=(0.3, -0.2), orient=(0.5,), vel=(1.2, 0.4))
    ev_on = evaluation(0.05, grad_a=ga, alpha0_dot=0.1)
    ev_off = evaluation(-3.0, active=False)
    drift_a = BodyRates(np.array([0.7, 0.7]), np.zeros(1), np.zeros(2))
    inp_a = BodyRates(np.zeros((2, 2)), np.array([[1.0, 0.0]]), np.array([[-0.5, 0.7], [0.5, 0.7]]))
    drift_b = BodyRates(np.array([0.5, -0.2]), np.zeros(1), np.zeros(2))
    ctrl = CbfQpController(LO, HI, max_constraints=2)
    rec = ctrl.step_evaluations([0.0, 1.5], [ev_on, ev_off], drift_a, [drift_b, drift_b], inp_a,
                                u_brake=[0.0, 0.0], barrier_time=1e-5)
    lf, lg = lie_derivatives(ev_on, drift_a, drift_b, inp_a)
    assert rec.lf[0] == pytest.approx(lf) and rec.lf[1] == 0.0
    np.testing.assert_allclose(rec.lg[0], lg)
    np.testing.assert_array_equal(rec.active, [True, False])
    np.testing.assert_allclose(rec.h, [0.05, -3.0])
    np.testing.assert_allclose(rec.alpha - rec.alpha0, rec.h)
    assert rec.lf[0] + rec.lg[0] @ rec.u >= -1.0 * 0.05 - TOL  # eq. 41 holds for the active row
    assert rec.status in (STATUS_OPTIMAL, STATUS_REFERENCE)
    assert rec.barrier_time == 1e-5 and rec.qp_time > 0 and rec.total_time >= rec.qp_time


def test_step_calls_barriers_with_kwargs() -> None:
    calls = []

    class FakeBarrier:
        def evaluate(self, pa, oa, va, pb, ob, vb, **kw):
            calls.append(kw)
            return evaluation(1.0, grad_a=gradient(vel=(0.0, 1.0)))

    ego = BodyState(np.zeros(2), 0.0, np.zeros(2))
    rates = BodyRates(np.zeros(2), np.zeros(1), np.zeros(2))
    inp = BodyRates(np.zeros((2, 2)), np.array([[1.0, 0.0]]), np.array([[0.0, 1.0], [0.0, 0.0]]))
    terms = [ObstacleTerm(FakeBarrier(), ego, rates, {"heading_rate_a": 0.3})]
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    rec = ctrl.step([0.0, 0.0], ego, rates, inp, terms)
    assert calls == [{"heading_rate_a": 0.3}]
    assert rec.barrier_time > 0 and rec.total_time >= rec.barrier_time + rec.qp_time - 1e-9


def test_repeatable() -> None:
    a, b = (CbfQpController(LO, HI, max_constraints=2) for _ in range(2))
    rng = np.random.default_rng(7)
    for _ in range(30):
        G, lf, u_ref = rng.normal(size=(2, 2)), rng.normal(size=2), rng.normal(size=2)
        sa = a.solve(u_ref, [0.0, 0.0], lf, G, [True, True])
        sb = b.solve(u_ref, [0.0, 0.0], lf, G, [True, True])
        np.testing.assert_array_equal(sa.u, sb.u)
        assert sa.iterations == sb.iterations


def test_controller_imports_without_casadi() -> None:
    script = textwrap.dedent("""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name == "casadi" or name.startswith("casadi."):
                    raise ImportError("casadi blocked")
        sys.meta_path.insert(0, Block())
        from runtime.control import CbfQpController
        c = CbfQpController([-1, -1], [1, 1], max_constraints=1)
        s = c.solve([0.5, 0.5], [0.0], [-0.9], [[1.0, 0.0]], [True])
        assert s.status == "optimal" and "casadi" not in sys.modules
        print("OK")
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
    assert proc.returncode == 0 and "OK" in proc.stdout, proc.stdout + proc.stderr


class _SpySolver:
    """Records which data the controller sends to OSQP's solver object, then forwards the calls."""

    def __init__(self, low) -> None:
        self.low, self.calls = low, []

    def update_data_vec(self, q, l, u):
        self.calls.append(("vec", l is not None, u is not None))
        return self.low.update_data_vec(q, l, u)

    def update_data_mat(self, p_x, p_i, a_x, a_i):
        self.calls.append(("mat",))
        return self.low.update_data_mat(p_x, p_i, a_x, a_i)

    def solve(self):
        return self.low.solve()

    @property
    def info(self):
        return self.low.info

    @property
    def solution(self):
        return self.low.solution


def test_osqp_receives_only_changed_data() -> None:
    """q every solve; the CBF rows of l and the values of A only when they change; u never (constant)."""
    W = np.diag([1.0, 3.0])
    ctrl = CbfQpController(LO, HI, weights=[1.0, 3.0], max_constraints=2)
    spy = _SpySolver(ctrl._chain.hard._low)
    ctrl._chain.hard._low = spy
    G = [[1.0, 0.5], [0.2, -1.0]]

    def run(u_ref, b, active):
        sol = ctrl.solve(u_ref, [0.0, 0.0], -np.asarray(b), G, active)
        on = np.asarray(active)
        ref = reference_qp(np.asarray(u_ref), W, np.asarray(G)[on], np.asarray(b)[on], LO, HI)
        np.testing.assert_allclose(sol.u, ref, atol=2e-5)
        calls, spy.calls = spy.calls, []
        return calls

    off = [False, False]
    assert run([3.0, 0.0], [0.0, 0.0], off) == [("vec", False, False)]  # rows as set up: only q
    assert run([3.2, 0.1], [0.0, 0.0], off) == [("vec", False, False)]
    assert run([0.0, 0.0], [0.5, 0.0], [True, False]) == [("vec", True, False), ("mat",)]
    assert run([0.1, 0.0], [0.5, 0.0], [True, False]) == [("vec", False, False)]  # same row: A, l kept
    assert run([0.1, 0.0], [0.6, 0.0], [True, False]) == [("vec", True, False)]  # new bound only
    assert run([0.0, 0.0], [0.5, 0.4], [True, True]) == [("vec", True, False), ("mat",)]
    assert run([3.0, 0.0], [0.0, 0.0], off) == [("vec", True, False), ("mat",)]  # rows cleared again


def test_step_records_do_not_share_buffers() -> None:
    ga = gradient(pos=(0.3, -0.2), orient=(0.5,), vel=(1.2, 0.4))
    drift = BodyRates(np.array([0.7, 0.7]), np.zeros(1), np.zeros(2))
    inp = BodyRates(np.zeros((2, 2)), np.array([[1.0, 0.0]]), np.array([[-0.5, 0.7], [0.5, 0.7]]))
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    first = ctrl.step_evaluations([0.0, 1.5], [evaluation(0.05, grad_a=ga)], drift, [drift], inp)
    kept = {f.name: np.copy(getattr(first, f.name)) for f in dataclasses.fields(first)
            if isinstance(getattr(first, f.name), np.ndarray)}
    second = ctrl.step_evaluations([0.4, -1.0], [evaluation(-0.2, grad_a=ga)], drift, [drift], inp)
    for name, value in kept.items():
        np.testing.assert_array_equal(getattr(first, name), value, err_msg=name)
    assert not np.shares_memory(first.u, second.u) and second.h[0] == -0.2
    # Every field is set, with its documented shape (the record is built without __init__).
    assert {f.name for f in dataclasses.fields(first)} <= set(vars(first))
    assert first.lg.shape == (1, 2) and first.active.dtype == bool and first.u_ref.tolist() == [0.0, 1.5]
    assert dataclasses.replace(first, status="x").status == "x"


def _listed(r: BodyRates) -> BodyRates:
    return BodyRates(*(np.asarray(x).tolist() for x in vars(r).values()))


def _random_rates(rng, d: int, o: int, m: int) -> tuple[BodyRates, BodyRates]:
    drift = BodyRates(rng.normal(size=d), rng.normal(size=o), rng.normal(size=d))
    inp = BodyRates(rng.normal(size=(d, m)), rng.normal(size=(o, m)), rng.normal(size=(d, m)))
    return drift, inp


@pytest.mark.parametrize("d,o,m", [(2, 1, 2), (3, 3, 7), (3, 3, 1)], ids=["2d-unicycle", "3d-arm", "m=1"])
def test_lie_derivatives_plain_floats_match_numpy(d, o, m) -> None:
    """lie_derivatives (plain floats) against the NumPy contraction of eq. 40, and its fallbacks."""
    rng = np.random.default_rng(8)
    for _ in range(50):
        ga = BodyGradient(rng.normal(size=d), rng.normal(size=o), rng.normal(size=d))
        gb = BodyGradient(rng.normal(size=d), rng.normal(size=o), rng.normal(size=d))
        ev = CbfEvaluation(h=0.1, alpha=1.1, alpha0=1.0, alpha0_dot=rng.normal(), d_min=1.0, active=True,
                           grad_a=ga, grad_b=gb)
        drift_a, input_a = _random_rates(rng, d, o, m)
        drift_b, _ = _random_rates(rng, d, o, m)
        lf, lg = lie_derivatives(ev, drift_a, drift_b, input_a)
        grads = (*vars(ga).values(), *vars(gb).values())
        drifts = (*vars(drift_a).values(), *vars(drift_b).values())
        want_lf = sum(g @ r for g, r in zip(grads, drifts, strict=True)) - ev.alpha0_dot
        want_lg = sum(g @ r for g, r in zip(vars(ga).values(), vars(input_a).values(), strict=True))
        assert isinstance(lf, float) and lg.shape == (m,)
        assert lf == pytest.approx(want_lf, rel=1e-13, abs=1e-13)
        np.testing.assert_allclose(lg, want_lg, rtol=1e-13, atol=1e-13)
        # Rates given as (nested) lists instead of arrays give the same result.
        lf2, lg2 = lie_derivatives(ev, _listed(drift_a), drift_b, _listed(input_a))
        assert lf2 == pytest.approx(lf, rel=1e-13, abs=1e-13)
        np.testing.assert_allclose(lg2, lg, rtol=1e-13, atol=1e-13)
    short = BodyRates(np.zeros(d + 1), np.zeros(o), np.zeros(d))  # does not contract with the gradient
    with pytest.raises(ValueError):
        lie_derivatives(ev, short, drift_b, input_a)


def test_lie_derivatives_accept_list_gradients() -> None:
    """Gradients given as lists (not arrays) take the NumPy path, as before the plain-float path existed."""
    ev = CbfEvaluation(h=0.1, alpha=1.1, alpha0=1.0, alpha0_dot=0.2, d_min=1.0, active=True,
                       grad_a=BodyGradient([0.3, -0.2], [0.5], [1.2, 0.4]), grad_b=gradient(pos=(0.1, 0.0)))
    drift = BodyRates(np.array([0.7, 0.7]), np.zeros(1), np.zeros(2))
    inp = BodyRates(np.zeros((2, 2)), np.array([[1.0, 0.0]]), np.array([[-0.5, 0.7], [0.5, 0.7]]))
    lf, lg = lie_derivatives(ev, drift, drift, inp)
    assert lf == pytest.approx(0.3 * 0.7 - 0.2 * 0.7 + 0.1 * 0.7 - 0.2)
    np.testing.assert_allclose(lg, [0.5 - 1.2 * 0.5 + 0.4 * 0.5, 1.2 * 0.7 + 0.4 * 0.7])
