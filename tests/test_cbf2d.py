"""Runtime 2D DP-CBF (eqs. 36–38, 42): h, trigger, speed floor, gradients, α̇0, dh/dt, generated-code path."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

from codegen.config import CodegenConfig
from codegen.projection2d import segment_alpha
from runtime.barriers.barrier import Alpha0Schedule, BodyRates, lie_derivatives
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.reference2d import ReferenceCbf2D
from runtime.errors import InvalidParameterError, NonFiniteInputError, TooManyVerticesError
from runtime.geometry.polygon2d import rectangle, world_vertices

N_MAX = 8
REPO = str(Path(__file__).resolve().parent.parent)
SCHEDULE = Alpha0Schedule(tau=0.8, delta=0.05)
BOX = rectangle(3.0, 2.0)  # the paper's 3 m × 2 m robot and obstacles (section VI-A)
TRI = np.array([[-1.0, -0.8], [1.4, -0.2], [-0.3, 1.1]])


class CasadiSeg2d:
    """The symbolic seg2d behind the generated function's calling convention (flat column-major inputs)."""

    def __init__(self) -> None:
        self.f = segment_alpha(CodegenConfig(n_max=N_MAX))

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        ins = [np.reshape(np.asarray(a, float), self.f.size_in(i), order="F") for i, a in enumerate(args)]
        return tuple(np.asarray(o, float).ravel(order="F") for o in self.f(*ins))


SEG = CasadiSeg2d()


def make(shape_a=BOX, shape_b=BOX, **kw) -> ReferenceCbf2D:
    return ReferenceCbf2D(
        shape_a, shape_b, kw.pop("alpha0", SCHEDULE), function=SEG, n_max=N_MAX, **kw
    )


def random_state(rng: np.random.Generator) -> dict:
    pi = np.pi
    a = {"pos_a": rng.uniform(-2, 2, 2), "heading_a": rng.uniform(-pi, pi), "vel_a": rng.uniform(-1, 1, 2)}
    b = {"pos_b": rng.uniform(-9, 9, 2), "heading_b": rng.uniform(-pi, pi), "vel_b": rng.uniform(-1, 1, 2)}
    return a | b


def approaching_state(rng: np.random.Generator) -> dict:
    """A random state with ⟨x_rel, v_rel⟩ < 0 and |v_rel| well above the floor (constraint active)."""
    while True:
        s = random_state(rng)
        xr, vr = s["pos_b"] - s["pos_a"], s["vel_b"] - s["vel_a"]
        if xr @ vr < -0.1 and np.linalg.norm(vr) > 0.3:
            return s


def reference_alpha(s: dict, shape_a: np.ndarray, shape_b: np.ndarray, eps: float) -> float:
    vr = s["vel_b"] - s["vel_a"]
    n = np.array([-vr[1], vr[0]]) / np.linalg.norm(vr)
    pa = world_vertices(shape_a, s["pos_a"], s["heading_a"]) @ n
    pb = world_vertices(shape_b, s["pos_b"], s["heading_b"]) @ n
    dc = abs((pb.max() + pb.min()) / 2 - (pa.max() + pa.min()) / 2)
    return 2 * (math.sqrt(dc**2 + eps**2) - eps) / (np.ptp(pa) + np.ptp(pb))


def test_h_alpha_alpha0_and_distance() -> None:
    rng = np.random.default_rng(21)
    cbf = make(BOX, TRI)
    for _ in range(100):
        s = random_state(rng)
        if np.linalg.norm(s["vel_b"] - s["vel_a"]) < cbf.v_floor:
            continue
        ev = cbf.evaluate(**s)
        d_ref = shapely.Polygon(world_vertices(BOX, s["pos_a"], s["heading_a"])).distance(
            shapely.Polygon(world_vertices(TRI, s["pos_b"], s["heading_b"]))
        )
        assert ev.d_min == pytest.approx(d_ref, abs=1e-10)
        assert ev.alpha0 == pytest.approx(
            math.exp(-SCHEDULE.tau * d_ref) + SCHEDULE.delta, abs=1e-10
        )  # eq. 37
        assert ev.alpha == pytest.approx(reference_alpha(s, BOX, TRI, cbf.smoothing), rel=1e-12, abs=1e-14)
        assert ev.h == ev.alpha - ev.alpha0  # eq. 36


def _fd(cbf: ReferenceCbf2D, s: dict, key: str, i: int | None, step: float = 1e-6) -> float:
    up, dn = {k: np.array(v, float) for k, v in s.items()}, {k: np.array(v, float) for k, v in s.items()}
    if i is None:
        up[key], dn[key] = up[key] + step, dn[key] - step
    else:
        up[key][i] += step
        dn[key][i] -= step
    return (cbf.evaluate(**up).alpha - cbf.evaluate(**dn).alpha) / (2 * step)


def test_gradients_match_finite_differences_when_active() -> None:
    rng = np.random.default_rng(22)
    cbf = make(BOX, TRI)
    checked = 0
    while checked < 30:
        s = approaching_state(rng)
        ev = cbf.evaluate(**s)
        assert ev.active
        for body, g in (("a", ev.grad_a), ("b", ev.grad_b)):
            keys = ((f"pos_{body}", 0), (f"pos_{body}", 1), (f"heading_{body}", None), (f"vel_{body}", 0),
                    (f"vel_{body}", 1))  # fmt: skip
            fd = [_fd(cbf, s, key, i) for key, i in keys]
            got = np.concatenate((g.position, g.orientation, g.velocity))
            if not np.allclose(got, fd, rtol=1e-5, atol=1e-6):
                # Only a min/max vertex switch within ±step may explain a mismatch: confirm, then skip.
                fwd = (cbf.evaluate(**dict(s, heading_a=s["heading_a"] + 1e-6)).alpha - ev.alpha) / 1e-6
                bwd = (ev.alpha - cbf.evaluate(**dict(s, heading_a=s["heading_a"] - 1e-6)).alpha) / 1e-6
                assert abs(fwd - bwd) > 1e-4, (got, fd)
                break
        else:
            checked += 1


def test_trigger_follows_sign_of_xrel_dot_vrel() -> None:
    cbf = make()
    base = {"pos_a": np.zeros(2), "heading_a": 0.0, "pos_b": np.array([8.0, 1.0]), "heading_b": 0.3}
    toward = cbf.evaluate(**base, vel_a=np.array([0.5, 0.0]), vel_b=np.array([-0.5, 0.0]))
    away = cbf.evaluate(**base, vel_a=np.array([-0.5, 0.0]), vel_b=np.array([0.5, 0.0]))
    # ⟨x_rel, v_rel⟩ = 0 exactly (v_rel ⟂ x_rel): "≤ 0" counts as active (eq. 36).
    perp = cbf.evaluate(**base, vel_a=np.zeros(2), vel_b=np.array([-1.0, 8.0]) / 8)
    assert toward.active and perp.active and not away.active
    assert np.any(toward.grad_a.velocity != 0)
    for g in (away.grad_a, away.grad_b):
        assert not np.any(g.position) and not np.any(g.orientation) and not np.any(g.velocity)
    assert math.isfinite(away.alpha) and away.h == away.alpha - away.alpha0


@pytest.mark.parametrize("build", ["reference", "c"])
def test_speed_floor_convention(build) -> None:
    """Below the floor (v_rel = 0 included): α = h = +inf, no gradients, inactive; d_min, α0, α̇0 reported."""
    cbf = make(v_floor=0.05) if build == "reference" else _library_cbf(v_floor=0.05)
    shape_b = BOX if build == "reference" else TRI
    base = {"pos_a": np.zeros(2), "heading_a": 0.2, "pos_b": np.array([7.0, 2.0]), "heading_b": -0.4}
    direction = np.array([-0.9, -0.1]) / np.linalg.norm([-0.9, -0.1])
    above = cbf.evaluate(**base, vel_a=np.zeros(2), vel_b=0.0501 * direction)
    assert above.active and math.isfinite(above.alpha)
    assert above.alpha == pytest.approx(reference_alpha({**base, "vel_a": np.zeros(2), "vel_b": direction},
                                                        BOX, shape_b, cbf.smoothing), rel=1e-9)
    d_ref = shapely.Polygon(world_vertices(BOX, base["pos_a"], base["heading_a"])).distance(
        shapely.Polygon(world_vertices(shape_b, base["pos_b"], base["heading_b"])))
    for va, vb in ((np.zeros(2), 0.0499 * direction), (np.array([1e-200, 0.0]), 1e-200 * direction),
                   (np.ones(2), np.ones(2))):
        ev = cbf.evaluate(**base, vel_a=va, vel_b=vb)
        assert not ev.active and ev.alpha == math.inf and ev.h == math.inf
        assert ev.d_min == pytest.approx(d_ref, abs=1e-10)
        assert ev.alpha0 == pytest.approx(SCHEDULE.value(d_ref))
        for g in (ev.grad_a, ev.grad_b):
            assert not np.any(g.position) and not np.any(g.orientation) and not np.any(g.velocity)
    same = cbf.evaluate(np.zeros(2), 0.0, np.zeros(2), np.zeros(2), 0.5, np.zeros(2))
    assert same.alpha == math.inf and same.d_min == 0.0 and math.isfinite(same.alpha0_dot)


def test_velocity_gradient_scales_like_inverse_speed_and_is_bounded_by_floor() -> None:
    """|∂α/∂v| = |∂α/∂φ|/|v_rel|: the floor bounds what reaches the QP by |∂α/∂φ|/v_floor."""
    cbf = make(TRI, BOX, v_floor=0.05)
    s = {"pos_a": np.zeros(2), "heading_a": 0.3, "pos_b": np.array([6.0, 3.0]), "heading_b": 1.0}
    phi0 = math.atan2(-0.45, -1.0)
    h = 1e-6
    dalpha_dphi = (
        cbf.evaluate(**s, vel_a=np.zeros(2), vel_b=np.array([math.cos(phi0 + h), math.sin(phi0 + h)])).alpha
        - cbf.evaluate(**s, vel_a=np.zeros(2), vel_b=np.array([math.cos(phi0 - h), math.sin(phi0 - h)])).alpha
    ) / (2 * h)
    assert abs(dalpha_dphi) > 1e-2
    for speed in (2.0, 0.5, 0.0500001):
        ev = cbf.evaluate(**s, vel_a=np.zeros(2), vel_b=speed * np.array([math.cos(phi0), math.sin(phi0)]))
        assert ev.active
        gv = np.linalg.norm(ev.grad_a.velocity)
        assert gv * speed == pytest.approx(abs(dalpha_dphi), rel=1e-5)
        assert gv <= abs(dalpha_dphi) / cbf.v_floor * (1 + 1e-5)


def test_alpha0_rate_analytic_agrees_with_eq38() -> None:
    rng = np.random.default_rng(23)
    analytic = make(BOX, TRI)
    fd = make(BOX, TRI, alpha0_rate="finite_difference", fd_step=1e-7)
    checked = 0
    while checked < 50:
        s = random_state(rng)
        rates = {"heading_rate_a": rng.normal(), "heading_rate_b": rng.normal()}
        ea, ef = analytic.evaluate(**s, **rates), fd.evaluate(**s, **rates)
        if ea.d_min < 0.05:
            continue
        assert ef.alpha0_dot == pytest.approx(ea.alpha0_dot, rel=1e-4, abs=1e-8)
        checked += 1
    with pytest.raises(ValueError):
        make(alpha0_rate="backward")


def test_constant_alpha0_has_zero_rate() -> None:
    ev = make(alpha0=Alpha0Schedule(constant=1.2)).evaluate(
        np.zeros(2), 0.0, np.array([1.0, 0.0]), np.array([6.0, 0.5]), 0.0, np.zeros(2), heading_rate_a=0.3
    )
    assert ev.alpha0 == 1.2 and ev.alpha0_dot == 0.0 and ev.h == ev.alpha - 1.2


def test_dh_dt_matches_finite_difference_for_a_unicycle() -> None:
    """End-to-end conventions: lie_derivatives (L_f h + L_g h u) vs the slope of h along unicycle motion."""
    rng = np.random.default_rng(24)
    cbf = make(BOX, TRI)
    checked = 0
    while checked < 20:
        x, y, th, v = (
            rng.uniform(-2, 2),
            rng.uniform(-2, 2),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(0.3, 1.5),
        )
        pb, thb, vb, wb = (
            rng.uniform(-9, 9, 2),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(-0.5, 0.5, 2),
            rng.normal(),
        )
        u = rng.normal(size=2)  # (turn rate, forward acceleration), section VI-A

        def h_at(t: float, x=x, y=y, th=th, v=v, pb=pb, thb=thb, vb=vb, wb=wb, u=u):
            th_t, v_t = th + u[0] * t, v + u[1] * t
            # Exact unicycle position for constant (u1, u2) to second order: enough for a 1e-6 step.
            c, s_ = math.cos(th), math.sin(th)
            pos = np.array([x + v * c * t + 0.5 * (u[1] * c - v * u[0] * s_) * t * t,
                            y + v * s_ * t + 0.5 * (u[1] * s_ + v * u[0] * c) * t * t])  # fmt: skip
            vel = v_t * np.array([math.cos(th_t), math.sin(th_t)])
            ev = cbf.evaluate(
                pos, th_t, vel, pb + vb * t, thb + wb * t, vb, heading_rate_a=u[0], heading_rate_b=wb
            )
            return ev

        ev = h_at(0.0)
        if not ev.active or ev.d_min < 0.05:
            continue
        c, s_ = math.cos(th), math.sin(th)
        drift_a = BodyRates(position=v * np.array([c, s_]), orientation=np.zeros(1), velocity=np.zeros(2))
        drift_b = BodyRates(position=vb, orientation=np.array([wb]), velocity=np.zeros(2))
        input_a = BodyRates(
            position=np.zeros((2, 2)), orientation=np.array([[1.0, 0.0]]),
            velocity=np.array([[-v * s_, c], [v * c, s_]]),
        )  # fmt: skip
        lf, lg = lie_derivatives(ev, drift_a, drift_b, input_a)
        step = 1e-6
        hp, hm = h_at(step), h_at(-step)
        if not (hp.active and hm.active):
            continue
        fwd, bwd = (hp.h - ev.h) / step, (ev.h - hm.h) / step
        if abs(fwd - bwd) > 1e-4:
            continue  # a min/max or witness switch within ±step
        assert lf + lg @ u == pytest.approx((hp.h - hm.h) / (2 * step), rel=1e-5, abs=1e-6)
        checked += 1


def test_alpha_above_one_means_disjoint() -> None:
    rng = np.random.default_rng(25)
    cbf = make(TRI, BOX)
    above = 0
    for _ in range(400):
        s = random_state(rng)
        s["pos_b"] = s["pos_b"] / 2
        ev = cbf.evaluate(**s)
        if ev.alpha > 1:
            above += 1
            assert ev.d_min > 0
        if ev.d_min == 0.0:
            assert ev.alpha <= 1 and ev.h <= ev.alpha - ev.alpha0
    assert above > 50


def test_input_errors() -> None:
    cbf = make()
    with pytest.raises(NonFiniteInputError):
        cbf.evaluate(np.zeros(2), 0.0, np.array([np.nan, 0.0]), np.ones(2), 0.0, np.zeros(2))
    with pytest.raises(NonFiniteInputError):
        cbf.evaluate(np.zeros(2), 0.0, np.zeros(2), np.ones(2), 0.0, np.zeros(2), heading_rate_b=math.inf)
    with pytest.raises(TooManyVerticesError):
        make(shape_a=np.array([[math.cos(t), math.sin(t)] for t in np.linspace(0, 6, 9)]))
    for bad in ({"v_floor": 0.0}, {"smoothing": -1.0}, {"fd_step": math.nan}):
        for build in (make, _library_cbf):
            with pytest.raises(InvalidParameterError, match=next(iter(bad))):
                build(**bad)


def test_clockwise_shapes_are_accepted() -> None:
    s = {"pos_a": np.zeros(2), "heading_a": 0.1, "vel_a": np.array([1.0, 0.2]),
         "pos_b": np.array([5.0, 1.0]), "heading_b": 0.7, "vel_b": np.zeros(2)}  # fmt: skip
    ccw, cw = make(BOX, TRI).evaluate(**s), make(BOX[::-1], TRI[::-1]).evaluate(**s)
    assert (cw.alpha, cw.d_min, cw.alpha0_dot) == pytest.approx(
        (ccw.alpha, ccw.d_min, ccw.alpha0_dot), rel=1e-12
    )


def _library_cbf(**kw) -> DirectionalProjectionCbf2D:
    # A missing or stale library fails here (GeneratedCodeError): `make test` builds it first.
    return DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE, **kw)


def test_library_path_matches_casadi() -> None:
    """The Python pipeline on the compiled seg2d equals the one on the symbolic seg2d (same NumPy d_min)."""
    lib_cbf, ref = ReferenceCbf2D(BOX, TRI, SCHEDULE), make(BOX, TRI)
    rng = np.random.default_rng(26)
    for _ in range(100):
        s = random_state(rng)
        a, b = lib_cbf.evaluate(**s, heading_rate_a=0.2), ref.evaluate(**s, heading_rate_a=0.2)
        assert a.active == b.active and a.d_min == b.d_min and a.alpha0_dot == b.alpha0_dot
        assert a.alpha == pytest.approx(b.alpha, rel=1e-12, abs=1e-15)
        for ga, gb in ((a.grad_a, b.grad_a), (a.grad_b, b.grad_b)):
            got = np.concatenate((ga.position, ga.orientation, ga.velocity))
            want = np.concatenate((gb.position, gb.orientation, gb.velocity))
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_backend_selection_and_timings() -> None:
    """The C barrier and the NumPy reference record their timings in seconds under the shared keys."""
    c_cbf, py_cbf = _library_cbf(record_timings=True), make(BOX, TRI, record_timings=True)
    args = (np.zeros(2), 0.785, np.array([0.5, 0.5]), np.array([8.0, 6.0]), 0.1, np.array([0.5, -0.2]))
    ev_c, ev_py = c_cbf.evaluate(*args), py_cbf.evaluate(*args)
    assert set(ev_c.timings) == {"c", "total"} and set(ev_py.timings) == {"distance", "seg2d", "total"}
    assert 0 < ev_c.timings["c"] <= ev_c.timings["total"] < 1.0  # seconds
    assert 0 < ev_py.timings["seg2d"] <= ev_py.timings["total"] < 1.0
    assert ev_c.alpha == pytest.approx(ev_py.alpha, rel=1e-12) and ev_c.active and ev_py.active
    with pytest.raises(TypeError):  # the production class has no test-injection knobs
        DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE, function=SEG, n_max=N_MAX)


def test_runtime_module_does_not_import_casadi() -> None:
    code = ("import sys, runtime.barriers.cbf2d, runtime.geometry.distance2d; "
            "sys.exit('casadi' in sys.modules)")
    assert (
        subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": REPO}).returncode == 0
    )


def test_always_gradients_where_the_trigger_is_off() -> None:
    """gradients="always" (for a latch): ∂α/∂x where eq. 36 is off, equal in C and Python and to the
    gradient the default returns once the same geometry is active; the default keeps zeros there."""
    rng = np.random.default_rng(31)
    c_always = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE, gradients="always")
    py_always = make(BOX, TRI, gradients="always")
    c_default = DirectionalProjectionCbf2D(BOX, TRI, SCHEDULE)
    n = 0
    while n < 50:
        s = random_state(rng)
        ev = c_always.evaluate(**s)
        speed = float(np.linalg.norm(s["vel_b"] - s["vel_a"]))
        if ev.active or speed < c_always.v_floor:
            continue
        ref = py_always.evaluate(**s)
        for name in ("position", "orientation", "velocity"):
            np.testing.assert_allclose(getattr(ev.grad_a, name), getattr(ref.grad_a, name),
                                       rtol=1e-12, atol=1e-14)
        assert np.any(ev.grad_a.position != 0)
        assert not np.any(c_default.evaluate(**s).grad_a.position)
        # the same relative geometry and v_rel, flipped to approach: eq. 36 on, same α gradient
        flipped = dict(s, vel_a=-s["vel_a"], vel_b=-s["vel_b"])
        on = c_default.evaluate(**flipped)
        assert on.active
        np.testing.assert_allclose(on.grad_a.position, ev.grad_a.position, rtol=1e-9, atol=1e-12)
        n += 1
