"""The OSQP backend of the CBF-QP: its fast path through osqp's private solver object against the public
wrapper on the pinned osqp, the fallback where that object is missing, and checked updates (issue 8 item 4,
issue 10 item 3)."""

from __future__ import annotations

import numpy as np
import osqp
import pytest

from runtime.control import STATUS_BRAKE, CbfQpController
from runtime.control import osqp_backend as ob
from runtime.errors import InvalidParameterError

LO, HI = np.array([-1.0, -2.0]), np.array([1.0, 2.0])


def _problems(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        k = int(rng.integers(1, 4))
        yield (rng.uniform(-3, 3, 2), np.zeros(k), -rng.uniform(-2, 2, k), rng.uniform(-3, 3, (k, 2)),
               rng.random(k) < 0.8)


def test_pinned_osqp_has_the_private_solver() -> None:
    """The fast path is what runs on the pinned osqp (a new osqp without it would fall back silently)."""
    ctrl = CbfQpController(LO, HI, max_constraints=2)
    assert ctrl._chain.hard.fast_path and ctrl._chain.relaxed.fast_path
    assert isinstance(ctrl._chain.hard._low, osqp.ext_builtin.OSQPSolver)


def test_fast_and_public_paths_give_identical_results() -> None:
    fast = CbfQpController(LO, HI, weights=[1.0, 3.0], max_constraints=3, osqp_fast_path=True)
    public = CbfQpController(LO, HI, weights=[1.0, 3.0], max_constraints=3, osqp_fast_path=False)
    assert fast._chain.hard.fast_path and not public._chain.hard.fast_path
    for args in _problems(300, 5):
        a = fast.solve(*args, u_brake=[0.0, 0.0])
        b = public.solve(*args, u_brake=[0.0, 0.0])
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.slack, b.slack)
        assert (a.status, a.iterations, a.violation) == (b.status, b.iterations, b.violation)
    assert fast.stats == public.stats
    assert fast.stats["relaxed"] > 0 and fast.stats["optimal"] > 0  # both QPs were compared


class _NoSolver:
    _solver = None


class _Partial:
    class _solver:  # noqa: N801 - stands for osqp's object, without update_data_mat
        update_data_vec = solve = info = solution = None


def test_private_solver_detection() -> None:
    assert ob.private_solver(_NoSolver()) is None  # type: ignore[arg-type]
    assert ob.private_solver(_Partial()) is None  # type: ignore[arg-type]
    assert ob.private_solver(object()) is None  # type: ignore[arg-type]


def test_missing_private_api_falls_back_or_raises(monkeypatch) -> None:
    monkeypatch.setattr(ob, "private_solver", lambda prob: None)
    ctrl = CbfQpController(LO, HI, max_constraints=1)  # fast_path=None: the public wrapper
    assert not ctrl._chain.hard.fast_path
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.5], [[1.0, 1.0]], [True])
    np.testing.assert_allclose(sol.u, [0.25, 0.25], atol=1e-6)
    with pytest.raises(InvalidParameterError, match="fast_path"):
        CbfQpController(LO, HI, max_constraints=1, osqp_fast_path=True)


class _Refusing:
    """osqp's solver object whose updates fail (return code 1), as for data OSQP does not take."""

    def __init__(self, low, fail: str) -> None:
        self.low, self.fail, self.solves = low, fail, 0

    def update_data_vec(self, q, l, u):  # noqa: E741
        return 1 if self.fail == "vec" else self.low.update_data_vec(q, l, u)

    def update_data_mat(self, p_x, p_i, a_x, a_i):
        return 1 if self.fail == "mat" else self.low.update_data_mat(p_x, p_i, a_x, a_i)

    def solve(self):
        self.solves += 1
        return self.low.solve()

    @property
    def info(self):
        return self.low.info

    @property
    def solution(self):
        return self.low.solution


@pytest.mark.parametrize("fail", ["vec", "mat"])
def test_refused_update_is_never_solved_stale(fail, monkeypatch) -> None:
    """A refused update must not leave the previous problem to be solved and returned as the new one."""
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    first = ctrl.solve([0.0, 0.0], [0.0], [-0.5], [[1.0, 1.0]], [True])  # OSQP now holds this row
    np.testing.assert_allclose(first.u, [0.25, 0.25], atol=1e-6)
    chain = ctrl._chain
    spies = [_Refusing(chain.hard._low, fail), _Refusing(chain.relaxed._low, fail)]
    chain.hard._low, chain.relaxed._low = spies
    # The new row u_y ≥ 0.9: OSQP never solves (the update was refused); the exact active-set solution from
    # scratch is the answer, not the previous problem's (0.25, 0.25).
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.9], [[0.0, 1.0]], [True], u_brake=[0.0, -1.0])
    assert sol.status == "optimal"
    np.testing.assert_allclose(sol.u, [0.0, 0.9], atol=1e-12)
    # Without that, the relaxed QP's update is refused too: the braking input, never a stale iterate.
    monkeypatch.setattr("runtime.control.chain.refine", lambda *a, **k: None)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.9], [[0.0, 1.0]], [True], u_brake=[0.0, -1.0])
    assert sol.status == STATUS_BRAKE and sol.u.tolist() == [0.0, -1.0]
    assert sol.violation == pytest.approx(1.9)
    assert [s.solves for s in spies] == [0, 0]
    monkeypatch.undo()
    # After the failure the rows are sent again in full: the next solve (updates accepted) is exact.
    chain.hard._low, chain.relaxed._low = (s.low for s in spies)
    sol = ctrl.solve([0.0, 0.0], [0.0], [-0.5], [[1.0, 1.0]], [True])
    np.testing.assert_allclose(sol.u, [0.25, 0.25], atol=1e-6)


def test_backend_rejects_data_osqp_cannot_take() -> None:
    """Non-finite q or A, or a bound beyond ±OSQP_INFTY: REJECTED without calling OSQP (no C error)."""
    ctrl = CbfQpController(LO, HI, max_constraints=1)
    be = ctrl._chain.hard
    ok = be.solve([0.0, 0.0], [0.5], [1.0, 1.0, 0.0, 1.0])
    assert ok.status == ob.CONVERGED
    a_ok = [1.0, 1.0, 0.0, 1.0]
    for q, l_rows, a in [([np.nan, 0.0], [0.5], a_ok), ([0.0, 0.0], [2e30], a_ok),
                         ([0.0, 0.0], [np.nan], a_ok), ([0.0, 0.0], [0.5], [np.inf, 1.0, 0.0, 1.0]),
                         ([1e308, 1e308], [0.5], a_ok),
                         ([0.0, 0.0], [0.5, 0.1], a_ok), ([0.0, 0.0], [0.5], a_ok[:3])]:
        assert be.solve(q, l_rows, a) == ob.OsqpResult(ob.REJECTED, 0, None)
    again = be.solve([0.0, 0.0], [0.5], [1.0, 1.0, 0.0, 1.0])  # the next good data solves as before
    assert again.status == ob.CONVERGED
    np.testing.assert_allclose(again.x, ok.x, atol=1e-5)


def test_osqp_infinity_matches_the_pinned_osqp() -> None:
    assert ob.OSQP_INFTY == osqp.constant("OSQP_INFTY") == 1e30
