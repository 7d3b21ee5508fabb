"""The certified backup's kernel in C (``codegen/csrc/backup2d.c``, ``runtime.control.unicycle_backup``)
against its NumPy reference (``sims.mobile.gatekeeper`` / ``sims.mobile.backup``): the same plans, statuses
and committed inputs, step by step, plus its typed errors."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from typing import Any

import numpy as np
import pytest

from runtime.control.unicycle_backup import UnicycleBackupCertifier
from runtime.errors import InvalidParameterError, NonFiniteInputError
from sims.mobile.backup import family
from sims.mobile.gatekeeper import Gatekeeper, ObstacleNow
from sims.mobile.scenario import DEFAULT_SCENARIO, load_scenario
from sims.mobile.simulate import simulate

HALF = np.array([0.25, 0.15])
LO, HI = np.array([-1.0, -2.0]), np.array([1.0, 2.0])


def _pair(**kw: Any) -> tuple[Gatekeeper, Gatekeeper]:
    args = {"half": HALF, "dt": 0.01, "u_min": LO, "u_max": HI, **kw}
    return Gatekeeper(**args), Gatekeeper(**args, backend="native")


def _obstacles(rng: np.random.Generator, k: int, s: np.ndarray) -> list[ObstacleNow]:
    out = []
    for _ in range(k):
        ahead = s[:2] + rng.uniform(1.0, 4.0) * np.array([math.cos(s[2]), math.sin(s[2])])
        p = ahead + rng.normal(scale=0.5, size=2)
        v = rng.normal(scale=0.6, size=2)
        turn = float(rng.choice([0.0, rng.normal(0, 0.4)]))
        out.append(ObstacleNow(p, float(math.atan2(v[1], v[0])), v, turn, rng.uniform(0.1, 1.0, size=2)))
    return out


@pytest.mark.parametrize("kw", [{}, {"velocity_uncertainty": 0.3, "velocity_window": 0.05},
                                {"horizon": 3.0, "stride": 3, "margin": 0.2}],
                         ids=["shipped", "robust", "short"])
def test_native_filter_equals_numpy_filter_on_random_closed_loops(rng: np.random.Generator,
                                                                  kw: dict[str, Any]) -> None:
    """Two gatekeepers filter the same aggressive inputs (full throttle at the obstacles, random turns) on
    a unicycle driven by what they apply (their plans, preferred policy and velocity history carry over):
    the same status, input and plan at every step, and every status is reached."""
    seen: Counter[str] = Counter()
    dt = 0.01
    for _ in range(10):
        ref, nat = _pair(**kw)
        s = np.array([0.0, 0.0, rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 2.0)])
        obs = _obstacles(rng, int(rng.integers(1, 4)), s)
        for _ in range(150):
            u_qp = np.array([rng.uniform(-1.0, 1.0), 2.0 if rng.random() < 0.8 else rng.uniform(-2.0, 2.0)])
            ua, sa = ref.filter(s, u_qp, obs)
            ub, sb = nat.filter(s, u_qp, obs)
            assert sa == sb and np.array_equal(ua, ub)
            assert ref.preferred == nat.preferred
            assert (ref.plan is None) == (nat.plan is None)
            if ref.plan is not None:
                assert np.array_equal(ref.plan, nat.plan)
            seen[sa] += 1
            s = s + dt * np.array([s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), ua[0], ua[1]])
            obs = [dataclasses.replace(o, position=o.position + dt * o.velocity) for o in obs]
        assert ref.counts == nat.counts
    assert min(seen[st] for st in ("qp", "backup", "plan", "uncertified")) > 0, seen


def test_shipped_scene_closed_loop_is_identical() -> None:
    sc = load_scenario(DEFAULT_SCENARIO, duration=15.0)
    assert sc.backup.mode == "gatekeeper"
    runs = {b: simulate(dataclasses.replace(sc, backup=dataclasses.replace(sc.backup, solver=b)))
            for b in ("numpy", "native")}
    assert runs["native"].guard == runs["numpy"].guard
    assert np.array_equal(runs["native"].u, runs["numpy"].u)
    assert np.array_equal(runs["native"].state, runs["numpy"].state)


@pytest.fixture()
def certifier() -> UnicycleBackupCertifier:
    return UnicycleBackupCertifier(HALF, math.hypot(*HALF), 0.01, 100, 2, LO, HI, family(1.0), 0.05, 0.0)


def test_kernel_returns_the_first_certified_plan(certifier: UnicycleBackupCertifier) -> None:
    s, u = np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0])
    order = tuple(range(certifier.n_policies))
    far = np.array([[50.0, 50.0, 0.0, 0.0, 0.0, 0.0]])
    got = certifier.certify(s, u, order, 1, far, np.array([[0.5, 0.5]]))
    assert got is not None and (got.phase, got.policy, got.candidates) == (1, 0, 1)
    assert got.plan.shape == (100, 2) and np.array_equal(got.plan[0], u)
    assert got.plan[:, 1].sum() * 0.01 == pytest.approx(-1.0)  # policy 0 brakes from 1 m/s to rest
    # a wall d ahead of a robot at 2 m/s, the QP accelerating: too close, nothing is certified; then only
    # braking now (phase 3, its first input brakes); farther, the QP's input and then braking (phase 1)
    fast, gas = np.array([0.0, 0.0, 0.0, 2.0]), np.array([0.0, 2.0])
    phases = []
    for d in np.linspace(0.5, 2.5, 201):
        got = certifier.certify(fast, gas, order, 1, np.array([[d, 0.0, 0.0, 0.0, 0.0, 0.0]]),
                                np.array([[0.2, 5.0]]))
        phases.append(0 if got is None else got.phase)
        if got is not None and got.phase == 3:
            assert got.plan[0, 1] < 0.0
    assert phases == sorted(phases, key=lambda ph: (0, 3, 1).index(ph)) and set(phases) == {0, 1, 3}, phases
    inside = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])  # the robot starts inside the obstacle
    assert certifier.certify(s, u, order, 1, inside, np.array([[1.0, 1.0]])) is None


def test_kernel_typed_errors(certifier: UnicycleBackupCertifier) -> None:
    s, u = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(2)
    order = tuple(range(certifier.n_policies))
    one, half = np.array([[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]]), np.array([[0.5, 0.5]])
    with pytest.raises(NonFiniteInputError):
        certifier.certify(np.array([np.nan, 0.0, 0.0, 1.0]), u, order, 1, one, half)
    with pytest.raises(NonFiniteInputError):
        certifier.certify(s, u, order, 1, np.array([[5.0, np.inf, 0.0, 0.0, 0.0, 0.0]]), half)
    with pytest.raises(InvalidParameterError):
        certifier.certify(s, u, order, 1, np.zeros((0, 6)), np.zeros((0, 2)))  # no obstacle
    with pytest.raises(InvalidParameterError):
        certifier.certify(s, u, order, 1, np.zeros((9, 6)), np.ones((9, 2)))  # more than K_MAX
    with pytest.raises(InvalidParameterError):
        certifier.certify(s[:3], u, order, 1, one, half)
    with pytest.raises(InvalidParameterError):
        certifier.certify(s, u, order[:-1], 1, one, half)
    with pytest.raises(InvalidParameterError):
        certifier.certify(s, u, (99, *order[1:]), 1, one, half)  # caught by C
    with pytest.raises(InvalidParameterError):
        certifier.certify(s, u, order, len(order) + 1, one, half)  # n_quick > P, caught by C
    with pytest.raises(InvalidParameterError):
        UnicycleBackupCertifier(HALF, 0.3, 0.01, 0, 2, LO, HI, family(1.0), 0.05, 0.0)
    with pytest.raises(InvalidParameterError):
        UnicycleBackupCertifier(HALF, 0.3, 0.01, 10, 2, LO, HI, np.zeros((3, 2)), 0.05, 0.0)
    with pytest.raises(InvalidParameterError):
        Gatekeeper(HALF, 0.01, LO, HI, backend="fortran")
    assert certifier.certify(s, u, order, 1, one, half) is not None  # still usable
