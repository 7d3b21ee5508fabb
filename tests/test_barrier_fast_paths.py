"""The per-call fast paths of the barriers give the slow paths' results and errors (issue 8's bench mends).

* 2D: the state is copied through a ctypes array (strings are rejected by the conversion itself), and each
  call takes a buffer set from a per-object pool instead of holding a lock; a call that finds the pool empty
  (another thread inside ``evaluate``) runs on a buffer set of its own.
* 3D: ``check_omega`` tests float64 (3,) arrays with plain float arithmetic.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from runtime.barriers.barrier import Alpha0Schedule
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.state3d import check_omega
from runtime.errors import InvalidParameterError, NonFiniteInputError
from runtime.geometry.polygon2d import rectangle

BOX = rectangle(3.0, 2.0)
TRI = np.array([[-1.0, -0.8], [1.4, -0.2], [-0.3, 1.1]])
SCHEDULE = Alpha0Schedule(tau=0.3, delta=0.05)
STATE = (np.array([0.3, 0.2]), 0.7, np.array([0.8, 0.6]), np.array([1.5, 5.0]), -0.2, np.array([0.4, -0.3]))
RATES = {"heading_rate_a": 0.4, "heading_rate_b": -0.1}


def _key(ev) -> tuple:
    """Every number of a record, bit for bit (floats compared by ==, arrays by their lists)."""
    fields = ("position", "orientation", "velocity")
    grads = tuple(tuple(getattr(g, f).tolist()) for g in (ev.grad_a, ev.grad_b) for f in fields)
    return (ev.h, ev.alpha, ev.alpha0, ev.alpha0_dot, ev.d_min, ev.active, ev.alpha0_dot_omega_a, ev.omega_a,
            grads)


def _barrier() -> DirectionalProjectionCbf2D:
    return DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE, gradients="always", couple_heading_rate=True)


def test_2d_call_on_an_empty_pool_matches_the_pooled_call() -> None:
    cbf = _barrier()
    ref = _key(cbf.evaluate(*STATE, **RATES))
    held = cbf._pool.pop()  # another caller holds the buffer set
    try:
        assert _key(cbf.evaluate(*STATE, **RATES)) == ref
        assert len(cbf._pool) == 1 and cbf._pool[0] is not held  # the call's own set, returned to the pool
        with pytest.raises(NonFiniteInputError):  # the error path reads the call's own buffers
            cbf.evaluate(STATE[0], math.nan, *STATE[2:], **RATES)
        with pytest.raises(InvalidParameterError, match="pos_a"):
            cbf.evaluate(np.zeros(3), *STATE[1:], **RATES)
    finally:
        cbf._pool.append(held)
    assert _key(cbf.evaluate(*STATE, **RATES)) == ref


def test_2d_shared_object_with_heading_coupling_matches_serial() -> None:
    """The heading-rate sensitivity reads the witness points of its own call (also under contention)."""
    rng = np.random.default_rng(7)
    cbf = _barrier()
    states = [
        ((rng.uniform(-2, 2, 2), rng.uniform(-3, 3), rng.uniform(-1, 1, 2), rng.uniform(-9, 9, 2),
          rng.uniform(-3, 3), rng.uniform(-1, 1, 2)), {"heading_rate_a": rng.uniform(-1, 1)})
        for _ in range(800)
    ]
    serial = [_key(cbf.evaluate(*s, **kw)) for s, kw in states]
    results: dict[int, list] = {}

    def work(t: int) -> None:
        results[t] = [_key(cbf.evaluate(*s, **kw)) for s, kw in states]

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(results[t] == serial for t in range(4))


@pytest.mark.parametrize("i, bad", [(0, ["1", "2"]), (0, "ab"), (2, [b"1", 0.0]), (1, "0.5"), (1, None),
                                    (4, np.ones(1)), (3, np.array(["1", "2"]))])
def test_2d_state_copy_rejects_what_is_not_a_real_number(i, bad) -> None:
    args = list(STATE)
    args[i] = bad
    with pytest.raises(InvalidParameterError):
        _barrier().evaluate(*args, **RATES)


def test_2d_other_real_types_give_the_float64_bits() -> None:
    cbf = _barrier()
    ref = _key(cbf.evaluate(*STATE, heading_rate_a=1.0, heading_rate_b=0.0))
    pa, ha, va, pb, hb, vb = STATE
    same = cbf.evaluate(pa.tolist(), np.float64(ha), tuple(va), pb.astype(np.longdouble), np.array(hb), vb,
                        heading_rate_a=1, heading_rate_b=np.int64(0))
    assert _key(same) == ref


@pytest.mark.parametrize("omega", [np.array([0.0, 0.0, 0.5]), np.array([1e308, -1e308, 1e-300]),
                                   np.array([1, 2, 3]), [0.1, 0.2, 0.3], np.float32([1, 2, 3])])
def test_check_omega_accepts_finite_3_vectors(omega) -> None:
    check_omega("omega_a", omega)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_check_omega_rejects_non_finite_entries(bad, dtype) -> None:
    for k in range(3):
        w = np.zeros(3, dtype=dtype)
        w[k] = bad
        with pytest.raises(NonFiniteInputError, match="omega_b"):
            check_omega("omega_b", w)


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((3, 1)), np.zeros(4), "abc", 1.0])
def test_check_omega_rejects_what_is_not_a_real_3_vector(bad) -> None:
    with pytest.raises(InvalidParameterError, match="omega_a"):
        check_omega("omega_a", bad)
