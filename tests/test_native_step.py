"""The one-call C control step (``codegen/csrc/step2d.c``, ``runtime.control.native_step``) against the Python
path, over the shipped Simulation 1 scenes, plus its exact QP and its typed errors.

Parity is asserted to 1e-9 against the Python path with the exact dense QP (``qp_solver="exact"``: the same
links, rows and checks as the OSQP path, with the exact minimiser instead of ADMM's iterate). Against the
shipped OSQP path the statuses are compared and |Δu| is bounded by OSQP's tolerances (eps 1e-6, rows
normalised); ``feasible_inexact`` steps of OSQP have no exact counterpart and are counted apart.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from typing import Any

import numpy as np
import pytest
from qp_reference import kkt_qp, relaxed_qp

from runtime.barriers.barrier import Alpha0Schedule
from runtime.barriers.cbf2d import DirectionalProjectionCbf2D
from runtime.barriers.trigger import LatchedBarrier
from runtime.control import BodyState, CbfQpController, ObstacleTerm
from runtime.control.dense_qp import DenseQp
from runtime.control.native_step import NativeCbfStep2D
from runtime.errors import InvalidParameterError, NonFiniteInputError, QpInfeasibleError
from runtime.geometry.polygon2d import rectangle
from sims.mobile.scenario import DEFAULT_SCENARIO, PAPER_SCENARIO, load_scenario
from sims.mobile.simulate import default_barrier, make_controller, simulate
from sims.mobile.unicycle import barrier_rates, body_state

SCENES = [PAPER_SCENARIO, PAPER_SCENARIO.with_name("headon.json")]
#: the latched trigger in C: the shipped scene (latch and certified backup) and the latched head-on case
LATCHED = [DEFAULT_SCENARIO, PAPER_SCENARIO.with_name("headon_latched.json")]
PARITY = 1e-9
#: |Δu| allowed against OSQP (eps_abs = eps_rel = 1e-6 on normalised rows; the relaxed QP's slack cost
#: scales the dual residual by ρ ~ 1e3).
OSQP_DU = {"optimal": 1e-4, "relaxed": 1e-3, "reference_feasible": 0.0, "brake": 0.0}
FIELDS = ("u", "h", "alpha", "alpha0", "d_min", "lf", "lg", "slack")


def _twin(b: Any) -> Any:
    """A latch of its own over the same barrier (a latch holds one loop's state), or ``b`` itself."""
    if isinstance(b, LatchedBarrier):
        return LatchedBarrier(b.barrier, b.schedule, b.release_cosine, b.release_speed, mode=b.mode)
    return b


def _latch_states(bars: list[Any]) -> list[tuple[bool, bool]]:
    return [(b.imposed, b.latched_only) for b in bars if isinstance(b, LatchedBarrier)]


class Shadow:
    """A controller for :func:`simulate`: the Python path drives the run; the C step is called on the same
    inputs at every step (with latches of its own) and both records and latch states are kept."""

    def __init__(self, sc: Any, solver: str) -> None:
        self.sc, self.solver = sc, solver
        self.pairs: list[tuple[Any, Any]] = []
        self.latches: list[tuple[list[tuple[bool, bool]], list[tuple[bool, bool]]]] = []

    def __call__(self, barriers: list[Any]) -> Shadow:
        self.ref_bars, self.own = list(barriers), [_twin(b) for b in barriers]
        self.ref = make_controller(self.sc, barriers, self.solver)
        self.native = make_controller(self.sc, self.own, "native")
        return self

    @property
    def stats(self) -> dict[str, int]:
        return self.ref.stats  # type: ignore[no-any-return]

    def step(self, u_ref: Any, ego: Any, drift: Any, inp: Any, terms: list[Any], **kwargs: Any) -> Any:
        ref = self.ref.step(u_ref, ego, drift, inp, terms, **kwargs)
        own = [dataclasses.replace(t, barrier=b) for t, b in zip(terms, self.own, strict=True)]
        self.pairs.append((ref, self.native.step(u_ref, ego, drift, inp, own, **kwargs)))
        self.latches.append((_latch_states(self.ref_bars), _latch_states(self.own)))
        return ref


def _diff(a: Any, b: Any, name: str) -> float:
    x, y = np.asarray(getattr(a, name), float), np.asarray(getattr(b, name), float)
    both_inf = np.isinf(x) & np.isinf(y) & (np.sign(x) == np.sign(y))  # below the speed floor
    with np.errstate(invalid="ignore"):  # inf - inf where both_inf; a NaN elsewhere fails the caller's <=
        d = np.where(both_inf, 0.0, x - y)
    return float(np.max(np.abs(d), initial=0.0))


@pytest.fixture(scope="module", params=SCENES + LATCHED, ids=lambda p: p.stem)
def exact_run(request: Any) -> tuple[Shadow, Any]:
    sc = load_scenario(request.param)
    sh = Shadow(sc, "exact")
    return sh, simulate(sc, controller=sh)


@pytest.fixture(scope="module", params=SCENES, ids=lambda p: p.stem)
def osqp_run(request: Any) -> Shadow:
    sc = load_scenario(request.param)
    sh = Shadow(sc, "osqp")
    simulate(sc, controller=sh)
    return sh


def test_c_step_equals_exact_python_path_on_shipped_scenes(exact_run: tuple[Shadow, Any]) -> None:
    sh, res = exact_run
    assert len(sh.pairs) == len(res.status) > 0
    statuses = Counter(r.status for r, _ in sh.pairs)
    assert statuses["optimal"] > 100, statuses  # the rows do constrain u in these scenes
    worst = {f: 0.0 for f in FIELDS}
    for i, (ref, nat) in enumerate(sh.pairs):
        assert nat.status == ref.status, (i, ref.status, nat.status)
        assert np.array_equal(nat.active, ref.active), i
        for f in FIELDS:
            worst[f] = max(worst[f], _diff(ref, nat, f))
        assert math.isclose(nat.max_violation, ref.max_violation, rel_tol=0.0, abs_tol=PARITY), i
    assert all(v <= PARITY for v in worst.values()), worst
    states = sh.latches
    assert all(py == c for py, c in states), next(i for i, (py, c) in enumerate(states) if py != c)
    if sh.sc.trigger.mode == "latched":  # the latch alone imposes rows at some steps: it matters here
        assert sum(only for py, _ in states for _, only in py) > 20
    else:
        assert states[0] == ([], [])


def test_c_step_against_shipped_osqp_path(osqp_run: Shadow) -> None:
    pairs = osqp_run.pairs
    inexact = [i for i, (r, _) in enumerate(pairs) if r.status == "feasible_inexact"]
    worst: dict[str, float] = {}
    for i, (ref, nat) in enumerate(pairs):
        if i in inexact:
            continue  # no exact counterpart: counted, not compared
        assert nat.status == ref.status, (i, ref.status, nat.status)
        du = _diff(ref, nat, "u")
        worst[ref.status] = max(worst.get(ref.status, 0.0), du)
        assert du <= OSQP_DU[ref.status], (i, ref.status, du)
        for f in ("h", "lf", "lg"):  # the barriers and rows are the same computation
            assert _diff(ref, nat, f) <= PARITY, (i, f)
    assert len(inexact) <= len(pairs) // 100, len(inexact)


@pytest.mark.parametrize("path", [PAPER_SCENARIO, DEFAULT_SCENARIO], ids=lambda p: p.stem)
def test_closed_loop_on_c_path_equals_exact_python_path(path: Any) -> None:
    sc = load_scenario(path, duration=12.0)  # scenario.json: the latch in C, the backup in Python
    runs = {s: simulate(_with_solver(sc, s)) for s in ("exact", "native")}
    assert runs["native"].status == runs["exact"].status
    assert np.max(np.abs(runs["native"].u - runs["exact"].u)) <= PARITY
    assert np.max(np.abs(runs["native"].state - runs["exact"].state)) <= PARITY
    assert runs["native"].controller_stats == runs["exact"].controller_stats


def _with_solver(sc: Any, solver: str) -> Any:
    import dataclasses

    return dataclasses.replace(sc, qp=dataclasses.replace(sc.qp, solver=solver))


def test_c_step_equals_exact_python_path_on_random_states(lib: Any, rng: np.random.Generator) -> None:
    """Random poses, velocities, rates, weights, γ and 1–3 obstacles (with and without the heading-rate
    coupling): every link but the brake is reached, and C equals the exact Python path."""
    from runtime.barriers.barrier import BodyRates

    seen: Counter[str] = Counter()
    for _ in range(12):
        k, couple = int(rng.integers(1, 4)), bool(rng.integers(0, 2))
        bars = [DirectionalProjectionCbf2D(rectangle(3.0, 2.0), rectangle(*rng.uniform(0.5, 4.0, size=2)),
                                           Alpha0Schedule(0.3, 0.05), 0.05, couple_heading_rate=couple,
                                           library=lib) for _ in range(k)]
        kw: dict[str, Any] = {"weights": [1.0, float(rng.uniform(0.5, 20.0))],
                              "gamma": float(rng.uniform(0.1, 3.0))}
        py = CbfQpController([-1.0, -2.0], [1.0, 2.0], max_constraints=k, qp_solver="exact", **kw)
        c = NativeCbfStep2D(bars, [-1.0, -2.0], [1.0, 2.0], library=lib, **kw)
        for _ in range(60):
            s = np.array([*rng.normal(size=2), rng.uniform(-math.pi, math.pi), rng.uniform(-1.0, 2.0)])
            terms = []
            for b in bars:
                v = rng.normal(size=2)
                rates = BodyRates(v, rng.normal(scale=0.1, size=1), rng.normal(scale=0.2, size=2))
                terms.append(ObstacleTerm(b, BodyState(rng.normal(scale=5.0, size=2), rng.uniform(-3, 3), v),
                                          rates, {"heading_rate_a": float(rng.normal(scale=0.5)),
                                                  "heading_rate_b": float(rates.orientation[0])}))
            drift, inp = barrier_rates(s)
            ur = rng.normal(scale=1.5, size=2)
            a = py.step(ur, body_state(s), drift, inp, terms, u_brake=np.zeros(2))
            b_ = c.step(ur, body_state(s), drift, inp, terms, u_brake=np.zeros(2))
            assert a.status == b_.status
            for f in FIELDS:
                assert _diff(a, b_, f) <= PARITY, f
            seen[a.status] += 1
    assert min(seen[s] for s in ("reference_feasible", "optimal", "relaxed")) > 30, seen


def test_latched_c_step_equals_exact_python_path_on_random_walks(lib: Any, rng: np.random.Generator) -> None:
    """Random walks of the robot and 1–3 obstacles (so a latch's state carries from step to step) under
    random release rules: every step's record and every latch state equal the Python path's."""
    from runtime.barriers.barrier import BodyRates

    seen: Counter[str] = Counter()
    for _ in range(10):
        k = int(rng.integers(1, 4))
        sched = Alpha0Schedule(float(rng.uniform(0.2, 2.0)), 0.05)
        rule = (float(rng.uniform(-0.5, 0.9)), float(rng.uniform(0.0, 0.3)))
        inner = [DirectionalProjectionCbf2D(rectangle(3.0, 2.0), rectangle(*rng.uniform(0.5, 3.0, size=2)),
                                            sched, 0.05, gradients="always", library=lib) for _ in range(k)]
        py_bars = [LatchedBarrier(b, sched, *rule) for b in inner]
        c_bars = [LatchedBarrier(b, sched, *rule) for b in inner]
        py = CbfQpController([-1.0, -2.0], [1.0, 2.0], max_constraints=k, qp_solver="exact")
        c = NativeCbfStep2D(c_bars, [-1.0, -2.0], [1.0, 2.0], library=lib)
        s = np.array([0.0, 0.0, rng.uniform(-math.pi, math.pi), 1.0])
        pos = rng.normal(scale=6.0, size=(k, 2))
        vel = rng.normal(scale=0.8, size=(k, 2))
        for _ in range(80):
            s = s + np.array([*rng.normal(scale=0.1, size=2), rng.normal(scale=0.05), rng.normal(scale=0.1)])
            pos = pos + 0.1 * vel
            terms = {"py": [], "c": []}
            for j in range(k):
                st = BodyState(pos[j].copy(), float(math.atan2(vel[j, 1], vel[j, 0])), vel[j].copy())
                rates = BodyRates(vel[j].copy(), np.zeros(1), rng.normal(scale=0.1, size=2))
                for key, bars in (("py", py_bars), ("c", c_bars)):
                    terms[key].append(ObstacleTerm(bars[j], st, rates, {"heading_rate_a": 0.0}))
            drift, inp = barrier_rates(s)
            ur = rng.normal(scale=1.0, size=2)
            a = py.step(ur, body_state(s), drift, inp, terms["py"], u_brake=np.zeros(2))
            b_ = c.step(ur, body_state(s), drift, inp, terms["c"], u_brake=np.zeros(2))
            assert a.status == b_.status
            assert np.array_equal(a.active, b_.active)
            for f in FIELDS:
                assert _diff(a, b_, f) <= PARITY, f
            assert _latch_states(py_bars) == _latch_states(c_bars)
            seen[a.status] += 1
            seen["latched_only"] += sum(b.latched_only for b in py_bars)
            seen["released"] += sum(not b.imposed for b in py_bars)
    assert seen["optimal"] > 20 and seen["latched_only"] > 50 and seen["released"] > 50, seen


def test_step_input_is_step_without_its_record(paper_step: tuple[Any, ...], lib: Any) -> None:
    ctrl, bars, s, terms, drift, inp = paper_step
    twin = NativeCbfStep2D(bars, ctrl.u_min, ctrl.u_max, weights=ctrl.W, gamma=ctrl._driver.args.gamma,
                           library=lib)
    with pytest.raises(InvalidParameterError):
        twin.last_record()  # no step yet
    ego = body_state(s)
    for ur in (np.array([0.1, 0.2]), np.array([0.0, 2.0]), np.array([-0.3, -1.0])):
        rec = ctrl.step(ur, ego, drift, inp, terms)
        u = twin.step_input(ur, ego, drift, inp, terms)
        assert np.array_equal(u, rec.u)
        later = twin.last_record()
        assert later.status == rec.status and later.total_time > 0.0
        for f in FIELDS + ("active", "alpha0"):
            assert _diff(rec, later, f) == 0.0, f
        assert later.max_violation == rec.max_violation
        u[0] = 99.0  # the returned input is the caller's copy
        assert twin.last_record().u[0] != 99.0
    assert sum(v for key, v in twin.stats.items() if key != "hard_failures") == 3  # step_input counts
    with pytest.raises(NonFiniteInputError):
        twin.step_input(np.array([np.nan, 0.0]), ego, drift, inp, terms)
    with pytest.raises(InvalidParameterError):
        twin.last_record()  # the last call raised: no record of it


@pytest.mark.parametrize("m", [1, 3])
def test_c_step_equals_exact_python_path_for_other_input_counts(lib: Any, rng: np.random.Generator,
                                                                m: int) -> None:
    """A body with m inputs entering every state rate (random input matrices, full SPD weights)."""
    from runtime.barriers.barrier import BodyRates

    seen: Counter[str] = Counter()
    for trial in range(4):
        k = int(rng.integers(1, 4))
        bars = [DirectionalProjectionCbf2D(rectangle(3.0, 2.0), rectangle(2.0, 1.0),
                                           Alpha0Schedule(0.3, 0.05), 0.05,
                                           couple_heading_rate=bool(trial % 2), library=lib)
                for _ in range(k)]
        a = rng.normal(size=(m, m))
        W, lo, hi = a @ a.T + 0.5 * np.eye(m), -rng.uniform(0.5, 2.0, m), rng.uniform(0.5, 2.0, m)
        py = CbfQpController(lo, hi, weights=W, max_constraints=k, qp_solver="exact")
        c = NativeCbfStep2D(bars, lo, hi, weights=W, library=lib)
        for _ in range(40):
            terms = []
            for b in bars:
                v = rng.normal(size=2)
                terms.append(ObstacleTerm(b, BodyState(rng.normal(scale=4.0, size=2), rng.uniform(-3, 3), v),
                                          BodyRates(v, 0.1 * rng.normal(size=1), 0.1 * rng.normal(size=2)),
                                          {"heading_rate_a": float(rng.normal())}))
            ego = BodyState(rng.normal(size=2), float(rng.uniform(-3, 3)), rng.normal(size=2))
            drift = BodyRates(ego.velocity, rng.normal(size=1), rng.normal(size=2))
            inp = BodyRates(0.1 * rng.normal(size=(2, m)), rng.normal(size=(1, m)), rng.normal(size=(2, m)))
            ur = rng.normal(size=m)
            r1 = py.step(ur, ego, drift, inp, terms, u_brake=np.zeros(m))
            r2 = c.step(ur, ego, drift, inp, terms, u_brake=np.zeros(m))
            assert r1.status == r2.status
            for f in FIELDS:
                assert _diff(r1, r2, f) <= PARITY, f
            seen[r1.status] += 1
    assert seen["optimal"] > 10 and seen["reference_feasible"] > 10, seen


# --- the exact QP against an independent solver ---------------------------------------------------------

def test_dense_qp_equals_independent_kkt_solver(rng: np.random.Generator) -> None:
    found = {"hard": 0, "infeasible": 0, "relaxed": 0}
    for _ in range(300):
        m, r = int(rng.integers(1, 4)), int(rng.integers(0, 4))
        a = rng.normal(size=(m, m))
        W = a @ a.T + 0.1 * np.eye(m)
        ur, lo = rng.normal(size=m), -rng.uniform(0.2, 2.0, size=m)
        hi = rng.uniform(0.2, 2.0, size=m)
        G = rng.normal(size=(r, m))
        G /= np.linalg.norm(G, axis=1, keepdims=True)
        b = rng.normal(scale=1.5, size=r)
        args = (W.tolist(), ur.tolist(), G.tolist(), b.tolist(), lo.tolist(), hi.tolist(), 1e2, 10.0)
        u = DenseQp(*args).solve()
        eye = np.eye(m)
        want = kkt_qp(2.0 * W, -2.0 * W @ ur, np.vstack([G, eye, -eye]), np.concatenate([b, lo, -hi]))
        if want is None:
            assert u is None
            found["infeasible"] += 1
        else:
            assert u is not None and np.max(np.abs(np.array(u) - want)) <= 1e-7
            found["hard"] += 1
        if r:
            ur_relaxed = DenseQp(*args, relaxed=True).solve()
            want_u, _ = relaxed_qp(ur, W, G, b, lo, hi, 1e2, 10.0)
            assert ur_relaxed is not None and np.max(np.abs(np.array(ur_relaxed) - want_u)) <= 1e-7
            found["relaxed"] += 1
    assert min(found.values()) > 20, found


# --- a constructed step that reaches the last links -------------------------------------------------------

def _headon(lib: Any, speed: float = 1.0) -> tuple[Any, ...]:
    """The robot and an obstacle exactly head-on (concentric projections: L_g h = 0, h < 0)."""
    bar = DirectionalProjectionCbf2D(rectangle(3.0, 2.0), rectangle(3.0, 2.0), Alpha0Schedule(0.3, 0.05),
                                     0.05, library=lib)
    s = np.array([0.0, 0.0, math.pi / 4, speed])
    pos_b, th_b = np.array([4.0, 4.0]), -3 * math.pi / 4
    vel_b = 0.3 * np.array([math.cos(th_b), math.sin(th_b)])
    from runtime.barriers.barrier import BodyRates

    rates = BodyRates(position=vel_b, orientation=np.zeros(1), velocity=np.zeros(2))
    term = ObstacleTerm(bar, BodyState(pos_b, th_b, vel_b), rates, {"heading_rate_a": 0.0})
    drift, inp = barrier_rates(s)
    return bar, s, term, drift, inp


def _pair(lib: Any, bars: list[Any]) -> tuple[CbfQpController, NativeCbfStep2D]:
    kw: dict[str, Any] = {"weights": [1.0, 10.0], "gamma": 0.3}
    return (CbfQpController([-1.0, -2.0], [1.0, 2.0], max_constraints=len(bars), qp_solver="exact", **kw),
            NativeCbfStep2D(bars, [-1.0, -2.0], [1.0, 2.0], library=lib, **kw))


def test_brake_and_infeasible_links_match(lib: Any) -> None:
    bar, s, term, drift, inp = _headon(lib)
    py, c = _pair(lib, [bar])
    ur = np.array([0.0, 0.5])
    a = py.step(ur, body_state(s), drift, inp, [term], u_brake=np.array([0.0, -3.0]))
    b = c.step(ur, body_state(s), drift, inp, [term], u_brake=np.array([0.0, -3.0]))
    assert a.status == b.status == "brake"
    assert np.array_equal(a.u, b.u) and a.u[1] == -2.0  # clipped to the box
    assert math.isclose(a.max_violation, b.max_violation, abs_tol=PARITY)
    with pytest.raises(QpInfeasibleError):
        py.step(ur, body_state(s), drift, inp, [term])
    with pytest.raises(QpInfeasibleError):
        c.step(ur, body_state(s), drift, inp, [term])
    with pytest.raises(NonFiniteInputError):
        c.step(ur, body_state(s), drift, inp, [term], u_brake=np.array([np.nan, 0.0]))
    assert c.stats["brake"] == 1 and c.stats["hard_failures"] >= 1


# --- typed errors ------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def paper_step(lib: Any) -> tuple[Any, ...]:
    sc = load_scenario(PAPER_SCENARIO)
    bars = [default_barrier(sc, j) for j in range(len(sc.obstacles))]
    ctrl = make_controller(sc, bars, "native")
    s = np.array([2.0, 2.0, 0.8, 1.0])
    samples = [o.motion.at(5.0) for o in sc.obstacles]
    terms = [ObstacleTerm(bars[j], BodyState(o.position, o.heading, o.velocity), o.rates(),
                          {"heading_rate_a": 0.1, "heading_rate_b": o.heading_rate})
             for j, o in enumerate(samples)]
    drift, inp = barrier_rates(s)
    return ctrl, bars, s, terms, drift, inp


def test_bad_inputs_raise_typed_errors(paper_step: tuple[Any, ...]) -> None:
    ctrl, bars, s, terms, drift, inp = paper_step
    ur, ego = np.array([0.1, 0.2]), body_state(s)
    assert ctrl.step(ur, ego, drift, inp, terms).status in ("optimal", "reference_feasible")
    bad_ego = BodyState(np.array([np.nan, 0.0]), 0.0, np.array([1.0, 0.0]))
    with pytest.raises(NonFiniteInputError):
        ctrl.step(ur, bad_ego, drift, inp, terms)
    with pytest.raises(NonFiniteInputError):
        ctrl.step(np.array([np.inf, 0.0]), ego, drift, inp, terms)
    bad_drift = type(drift)(position=np.array([np.nan, 0.0]), orientation=drift.orientation,
                            velocity=drift.velocity)
    with pytest.raises(NonFiniteInputError):
        ctrl.step(ur, ego, bad_drift, inp, terms)
    with pytest.raises(InvalidParameterError):
        ctrl.step(np.zeros(3), ego, drift, inp, terms)  # u_ref of the wrong size
    with pytest.raises(InvalidParameterError):
        ctrl.step(ur, ego, drift, inp, terms[:1])  # an obstacle missing
    with pytest.raises(InvalidParameterError):
        ctrl.step(ur, ego, drift, inp, terms[::-1])  # barriers in another order
    with pytest.raises(InvalidParameterError):
        ctrl.step(ur, BodyState(np.zeros(3), 0.0, np.zeros(1)), drift, inp, terms)  # (3,) + (1,) = 4 values
    with pytest.raises(InvalidParameterError):
        ctrl.step(ur, BodyState(np.array(["1.0", "0"]), 0.0, np.zeros(2)), drift, inp, terms)
    wide = type(inp)(position=np.zeros((2, 3)), orientation=np.zeros((1, 3)), velocity=np.zeros((2, 3)))
    with pytest.raises(InvalidParameterError):
        ctrl.step(ur, ego, drift, wide, terms)
    assert ctrl.step(ur, ego, drift, inp, terms).status in ("optimal", "reference_feasible")  # still usable


def test_bad_setup_raises_typed_errors(paper_step: tuple[Any, ...], lib: Any) -> None:
    _, bars, *_ = paper_step
    box = ([-1.0, -2.0], [1.0, 2.0])
    latched = default_barrier(load_scenario(DEFAULT_SCENARIO), 0)  # scenario.json: the latched trigger
    assert isinstance(latched, LatchedBarrier)
    NativeCbfStep2D([latched], *box, library=lib)  # a latch over a DP-CBF is supported
    other_rule = LatchedBarrier(latched.barrier, latched.schedule, 0.1, 0.0)
    centroid = LatchedBarrier(latched.barrier, latched.schedule, latched.release_cosine,
                              latched.release_speed, mode="centroid")
    mixed = ([latched, bars[0]], [latched, other_rule], [latched, centroid])
    for bad in (*mixed, [], bars * 4, tuple(bars)[:0]):
        with pytest.raises(InvalidParameterError):
            NativeCbfStep2D(bad, *box, library=lib)
    with pytest.raises(InvalidParameterError):
        NativeCbfStep2D(bars, *box, gamma=lambda h: h, library=lib)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError):
        NativeCbfStep2D(bars, *box, gamma=-1.0, library=lib)
    with pytest.raises(InvalidParameterError):
        NativeCbfStep2D(bars, np.zeros(5), np.ones(5), library=lib)
    with pytest.raises(InvalidParameterError):
        NativeCbfStep2D(bars, *box, slack_linear=0.0, slack_quadratic=0.0, library=lib)
    with pytest.raises(InvalidParameterError):
        CbfQpController(*box, qp_solver="cvxpy")
