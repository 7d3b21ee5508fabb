"""The per-step shortcuts of the CBF-QP path against the general forms they replace (bench criterion of
issue 8): the reference-feasibility test, the m = 2 unrolled row norms and Lie derivatives, the record's
precomputed slices and the float64 check of ``as_list``. Each must give the same value to the bit, or the
same typed error, as the form it stands in for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.barriers.barrier import BodyGradient, CbfEvaluation, dot, lie_derivatives_flat
from runtime.control import CbfQpController
from runtime.control.chain import as_list
from runtime.control.class_k import linear_gamma
from runtime.control.problem import build_problem, feasible, violation
from runtime.errors import InvalidParameterError


def _rows(rng: np.random.Generator, r: int, m: int, scale: float) -> tuple[list[list[float]], list[float]]:
    g = rng.normal(size=(r, m))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    return g.tolist(), (scale * rng.normal(size=r)).tolist()


@pytest.mark.parametrize("m", [1, 2, 3])
def test_feasible_is_violation_at_most_zero(m: int) -> None:
    rng = np.random.default_rng(m)
    lo, hi = [-1.0] * m, [1.0] * m
    seen = set()
    for _ in range(3000):
        r = int(rng.integers(0, 5))
        gn, bn = _rows(rng, r, m, 0.5)
        u = rng.uniform(-1.3, 1.3, size=m).tolist()
        if r and rng.random() < 0.3:  # u exactly on a row: the difference is 0.0 or one ulp off
            bn[0] = dot(gn[0], u)
        if rng.random() < 0.1:  # u exactly on a bound
            u[0] = hi[0]
        want = violation(u, gn, bn, lo, hi) <= 0.0
        assert feasible(u, gn, bn, lo, hi) is want
        seen.add(want)
    assert seen == {True, False}


def test_feasible_ignores_nan_and_checks_lengths_as_violation_does() -> None:
    lo, hi = [-1.0, -1.0], [1.0, 1.0]
    u = [0.2, 0.1]
    assert feasible(u, [[math.nan, 0.0]], [0.0], lo, hi) is (violation(u, [[math.nan, 0.0]], [0.0], lo, hi)
                                                             <= 0.0) is True
    assert feasible(u, [[1.0, 0.0]], [math.inf], lo, hi) is False
    for bad in ([[1.0, 0.0, 0.0]], [[1.0]]):  # a row of another length than u
        with pytest.raises(InvalidParameterError):
            violation(u, bad, [0.0], lo, hi)
        with pytest.raises(InvalidParameterError):
            feasible(u, bad, [0.0], lo, hi)


def test_build_problem_rows_are_the_dot_product_forms() -> None:
    """The m = 2 unrolled norm and normalisation are bit-identical to the general sums."""
    rng = np.random.default_rng(3)
    gamma = linear_gamma(0.3)
    for _ in range(500):
        k = int(rng.integers(1, 5))
        lg = (rng.normal(size=(k, 2)) * 10.0 ** rng.uniform(-6, 6, size=(k, 1))).tolist()
        h, lf = rng.normal(size=k).tolist(), rng.normal(size=k).tolist()
        active = (rng.random(k) < 0.7).tolist()
        p = build_problem([0.1, -0.2], h, lf, lg, active, gamma, 1e-9, 4, [-1.0, -2.0], [1.0, 2.0])
        want_rows = [j for j in range(k) if active[j]]
        assert p.rows == want_rows and p.k == k
        for i, j in enumerate(p.rows):
            nrm = math.sqrt(dot(lg[j], lg[j]))
            assert p.norms[i] == nrm
            assert p.g[i] == [x / nrm for x in lg[j]]
            assert p.b[i] == (-gamma(h[j]) - lf[j]) / nrm


def _evaluation(rng: np.random.Generator) -> CbfEvaluation:
    ga = BodyGradient(rng.normal(size=2), rng.normal(size=1), rng.normal(size=2))
    gb = BodyGradient(rng.normal(size=2), rng.normal(size=1), rng.normal(size=2))
    return CbfEvaluation(h=0.1, alpha=1.1, alpha0=1.0, alpha0_dot=float(rng.normal()), d_min=1.0,
                         active=True, grad_a=ga, grad_b=gb)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_lie_derivatives_flat_m2_is_the_general_contraction(m: int) -> None:
    rng = np.random.default_rng(10 + m)
    for _ in range(200):
        ev = _evaluation(rng)
        drift_a, drift_b = rng.normal(size=5).tolist(), rng.normal(size=5).tolist()
        input_a = [tuple(c) for c in rng.normal(size=(m, 5)).tolist()]
        lf, lg = lie_derivatives_flat(ev, drift_a, drift_b, input_a)
        a = ev.grad_a
        ga = a.position.tolist() + a.orientation.tolist() + a.velocity.tolist()
        assert lg == [dot(ga, c) for c in input_a]
        assert lf == dot(ga, drift_a) + dot(ev.grad_b.position.tolist() + ev.grad_b.orientation.tolist()
                                            + ev.grad_b.velocity.tolist(), drift_b) - ev.alpha0_dot


def test_as_list_other_byte_order_and_shapes() -> None:
    v = np.array([0.25, -1.5])
    assert as_list("u", v, 2) == as_list("u", v.astype(">f8"), 2) == as_list("u", [0.25, -1.5], 2)
    assert as_list("u", v.reshape(2, 1), 2) == [0.25, -1.5]
    with pytest.raises(InvalidParameterError):
        as_list("u", np.zeros(3), 2)


@pytest.mark.parametrize("k", [0, 1, 3])
def test_record_slices_for_every_obstacle_count(k: int) -> None:
    """The record's fields from the cached slices: values, shapes and a fresh array per step, per k."""
    rng = np.random.default_rng(k)
    ctrl = CbfQpController([-1.0, -2.0], [1.0, 2.0], max_constraints=max(k, 1))
    evs = [CbfEvaluation(h=float(rng.normal()), alpha=float(rng.normal()), alpha0=float(rng.normal()),
                         alpha0_dot=0.0, d_min=float(rng.normal()), active=False,
                         grad_a=_evaluation(rng).grad_a, grad_b=_evaluation(rng).grad_b) for _ in range(k)]
    recs = [ctrl.step_evaluations(u_ref, evs, None, [None] * k, None)  # type: ignore[arg-type]
            for u_ref in ([0.1, 0.2], [0.3, -0.4])]  # inactive rows: the rates are never read
    for rec, u_ref in zip(recs, ([0.1, 0.2], [0.3, -0.4]), strict=True):
        assert rec.status == "reference_feasible" and rec.u.tolist() == u_ref == rec.u_ref.tolist()
        for name in ("h", "alpha", "alpha0", "d_min"):
            assert getattr(rec, name).tolist() == [getattr(e, name) for e in evs], name
        assert rec.lf.tolist() == rec.slack.tolist() == [0.0] * k and rec.lg.tolist() == [[0.0, 0.0]] * k
        assert rec.lg.shape == (k, 2) and rec.active.dtype == bool and rec.active.shape == (k,)
    assert not np.shares_memory(recs[0].u, recs[1].u)
    cuts = ctrl._record_cuts(k)
    flat = np.arange(4.0 + 8 * k)
    parts = [flat[c] for c in cuts[:-1]]
    assert [p.size for p in parts] == [2, 2, *([k] * 6), 2 * k] and cuts[-1] == (k, 2)
    assert np.concatenate(parts).tolist() == flat.tolist()  # contiguous, in order, nothing left out


def test_reference_shortcut_counts_its_steps() -> None:
    """The chain's reference link (``_done`` inlined there) counts every step it takes, as the others do."""
    ctrl = CbfQpController([-1.0, -2.0], [1.0, 2.0], max_constraints=1)
    for u_ref in ([0.1, 0.2], [0.3, -0.4], [0.0, 0.0]):
        rec = ctrl.step_evaluations(u_ref, [], None, [], None)  # type: ignore[arg-type]
        assert rec.status == "reference_feasible"
    assert ctrl.stats["reference_feasible"] == 3 and sum(v for s, v in ctrl.stats.items()
                                                          if s != "reference_feasible") == 0
