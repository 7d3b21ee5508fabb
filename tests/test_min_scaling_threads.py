"""α* from several threads (issue 10 item 1): the C call releases the GIL, so shared buffers must be guarded.

4 threads × 2,000 calls on four fixed pairs, every result compared with the serial one (bit for bit: the
solver is deterministic), once through the module-level :func:`min_scaling` (per-thread solver) and once
through one shared :class:`MinScalingSolver` (per-object lock).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import pytest
from shapes import random_pair

from runtime import min_scaling
from runtime.solver.min_scaling import MinScaling, MinScalingSolver

N_THREADS, N_CALLS = 4, 2000


def _pairs() -> list[tuple[np.ndarray, np.ndarray, float]]:
    rng = np.random.default_rng(2024)
    return [(*random_pair(rng, overlap=k % 2 == 1), 10.0 + 15.0 * k) for k in range(4)]


def _run_threads(call: Callable[[np.ndarray, np.ndarray, float], MinScaling],
                 serial: list[MinScaling]) -> list[str]:
    pairs = _pairs()
    errors: list[str] = []
    start = threading.Barrier(N_THREADS)

    def work(t: int) -> None:
        start.wait()
        for i in range(N_CALLS):
            k = (i + t) % len(pairs)  # threads interleave different pairs on the same buffers
            try:
                r = call(*pairs[k])
            except Exception as exc:  # noqa: BLE001 - every failure is collected and reported
                errors.append(f"thread {t} call {i}: {type(exc).__name__}: {exc}")
                continue
            ref = serial[k]
            if (r.alpha != ref.alpha or r.iterations != ref.iterations or not np.array_equal(r.z, ref.z)
                    or not np.array_equal(r.grad_a, ref.grad_a) or not np.array_equal(r.grad_b, ref.grad_b)):
                errors.append(f"thread {t} call {i}: pair {k} α {r.alpha!r} != {ref.alpha!r}")

    threads = [threading.Thread(target=work, args=(t,)) for t in range(N_THREADS)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return errors


@pytest.mark.parametrize("mode", ["module_function", "shared_solver"])
def test_concurrent_calls_match_serial(solver: MinScalingSolver, mode: str) -> None:
    serial = [solver.polygons(a, b, k) for a, b, k in _pairs()]
    assert all(r.converged for r in serial)
    if mode == "module_function":
        def call(a: np.ndarray, b: np.ndarray, k: float) -> MinScaling:
            return min_scaling(a, b, k)
    else:
        shared = MinScalingSolver(library=solver.lib)

        def call(a: np.ndarray, b: np.ndarray, k: float) -> MinScaling:
            return shared.polygons(a, b, k)
    errors = _run_threads(call, serial)
    assert not errors, f"{len(errors)} of {N_THREADS * N_CALLS} calls wrong, e.g. {errors[:3]}"


def test_module_function_uses_one_solver_per_thread() -> None:
    """Each thread gets its own solver (no lock contention); one thread reuses its own."""
    from runtime.solver import min_scaling as ms

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    seen: list[object] = []  # the solvers themselves: an id() of a freed one can be reused by the next thread

    def work() -> None:
        min_scaling(sq, sq + 3.0)
        first = ms._thread_solver()
        min_scaling(sq, sq + 4.0)
        assert ms._thread_solver() is first
        seen.append(first)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len({id(x) for x in seen}) == 3
