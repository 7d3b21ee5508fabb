"""couple_heading_rate: α̇0 is affine in A's heading rate and the Lie derivatives take it at the command."""

from __future__ import annotations

import numpy as np
import pytest

from runtime.barriers.barrier import Alpha0Schedule, lie_derivatives
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.errors import InvalidParameterError
from runtime.geometry.polygon2d import rectangle
from sims.mobile.unicycle import barrier_rates, body_state

SCHEDULE = Alpha0Schedule(tau=0.8, delta=0.05)
BOX = rectangle(3.0, 2.0)


def _cbf(couple: bool) -> DirectionalProjectionCbf2D:
    return DirectionalProjectionCbf2D(BOX, BOX, SCHEDULE, 0.05, couple_heading_rate=couple,
                                      gradients="always")


def _poses(rng):
    for _ in range(200):
        s = np.array((*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi), rng.uniform(0.2, 1.5)))
        pb = s[:2] + rng.uniform(3.0, 8.0) * np.array((np.cos(s[2] + rng.uniform(-1, 1)),
                                                       np.sin(s[2] + rng.uniform(-1, 1))))
        yield s, pb, float(rng.uniform(-np.pi, np.pi)), rng.uniform(-1, 1, 2), float(rng.uniform(-0.3, 0.3))


def test_rate_sensitivity_is_the_slope_of_alpha0_dot_in_the_heading_rate(rng):
    cbf, checked = _cbf(True), 0
    for s, pb, thb, vb, wb in _poses(rng):
        ego = body_state(s)
        evs = [cbf.evaluate(ego.position, ego.orientation, ego.velocity, pb, thb, vb, heading_rate_a=w,
                            heading_rate_b=wb) for w in (-0.7, 0.0, 0.9)]
        if evs[1].d_min <= 0.0:
            continue
        slope = (evs[2].alpha0_dot - evs[0].alpha0_dot) / 1.6
        assert evs[1].alpha0_dot_omega_a == pytest.approx(slope, rel=1e-9, abs=1e-12)
        assert evs[2].omega_a == 0.9 and evs[2].alpha0_dot_omega_a == evs[1].alpha0_dot_omega_a
        checked += 1
    assert checked > 150


def test_lie_derivatives_use_alpha0_dot_at_the_commanded_heading_rate(rng):
    plain, coupled = _cbf(False), _cbf(True)
    for s, pb, thb, vb, wb in list(_poses(rng))[:60]:
        ego, (drift, inp) = body_state(s), barrier_rates(s)
        zero_b = type(drift)(position=vb, orientation=np.array((wb,)), velocity=np.zeros(2))
        u = np.array((rng.uniform(-1, 1), rng.uniform(-2, 2)))
        ev_c = coupled.evaluate(ego.position, ego.orientation, ego.velocity, pb, thb, vb,
                                heading_rate_a=0.3, heading_rate_b=wb)  # a stale command
        ev_u = plain.evaluate(ego.position, ego.orientation, ego.velocity, pb, thb, vb,
                              heading_rate_a=float(u[0]), heading_rate_b=wb)  # the true one
        lf_c, lg_c = lie_derivatives(ev_c, drift, zero_b, inp)
        lf_u, lg_u = lie_derivatives(ev_u, drift, zero_b, inp)
        assert lf_c + lg_c @ u == pytest.approx(lf_u + lg_u @ u, rel=1e-9, abs=1e-9)


def test_coupling_needs_the_analytic_rate_and_a_bool():
    with pytest.raises(InvalidParameterError, match="analytic"):
        DirectionalProjectionCbf2D(BOX, BOX, SCHEDULE, couple_heading_rate=True,
                                   alpha0_rate="finite_difference")
    with pytest.raises(InvalidParameterError, match="couple_heading_rate"):
        DirectionalProjectionCbf2D(BOX, BOX, SCHEDULE, couple_heading_rate=1)  # type: ignore[arg-type]
    ev = _cbf(False).evaluate(np.zeros(2), 0.0, np.array((1.0, 0.0)), np.array((6.0, 0.5)), 0.0,
                              np.zeros(2), heading_rate_a=0.4)
    assert ev.alpha0_dot_omega_a == 0.0  # off by default: eq. 40 as printed
