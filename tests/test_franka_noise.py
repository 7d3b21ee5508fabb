"""Velocity noise in Simulation 2 (issue 11 item 3): the 3D perception, the controller hook, the suite's
``VARIANT@LEVEL`` variants."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from runtime.errors import InvalidParameterError
from runtime.robots.franka import FrankaModel
from sims.eval.noise import VelocityNoise, perception
from sims.franka.controller import Controller
from sims.franka.scenario import load_scenario
from sims.franka.suite.task import NoisyVariant, variants, with_noise


def test_noise_in_3d_scales_with_the_relative_speed_and_is_reproducible() -> None:
    va, vb = np.array([0.3, -0.1, 0.2]), np.array([0.0, 0.05, 0.0])
    rel = vb - va
    a, b = VelocityNoise(0.2, 0.0, (5, 1)), VelocityNoise(0.2, 0.0, (5, 1))
    xa = np.array([a(3, va, vb) for _ in range(4000)])
    xb = np.array([b(3, va, vb) for _ in range(4000)])
    assert xa.shape == (4000, 3) and np.array_equal(xa, xb)  # seeded per (seed, pair)
    err = (xa - va - rel) / (0.2 * np.linalg.norm(rel))  # standard normal per axis
    assert np.all(np.abs(err.mean(axis=0)) < 0.06) and np.allclose(err.std(axis=0), 1.0, atol=0.05)
    other = np.array([a(4, va, vb) for _ in range(10)])  # another pair draws from its own generator
    assert not np.allclose(other, xa[:10])


def test_bias_in_3d_underestimates_the_closing_speed_exactly() -> None:
    va, vb = np.array([0.3, -0.1, 0.2]), np.array([0.0, 0.05, 0.0])
    seen = VelocityNoise(0.0, 0.2, (0,))(0, va, vb)
    assert np.allclose(seen - va, 0.8 * (vb - va), rtol=0, atol=1e-15)
    assert perception("0", 3) is None


def test_2d_noise_stream_is_unchanged() -> None:
    """The dimension-free form draws the same 2D numbers as before (σ|v_rel| ξ, ξ from standard_normal(2))."""
    va, vb = np.array([1.0, 0.5]), np.array([-0.2, 0.1])
    got = VelocityNoise(0.1, 0.0, (7, 9))(0, va, vb)
    xi = np.random.default_rng([7, 9, 0]).standard_normal(2)
    rel = vb - va
    assert np.array_equal(got, va + (rel + 0.1 * float(np.hypot(*rel)) * xi))


def test_with_noise_names_and_errors() -> None:
    known = variants()
    v = with_noise(known["shipped"], "0.1")
    assert isinstance(v, NoisyVariant) and v.name == "shipped@0.1" and v.noise == "0.1"
    assert v.overrides == known["shipped"].overrides
    assert with_noise(known["shipped"], "0") is known["shipped"]
    with pytest.raises(InvalidParameterError, match="unknown noise level"):
        with_noise(known["shipped"], "0.3")
    with pytest.raises(InvalidParameterError, match="needs a CBF"):
        with_noise(known["nocbf"], "0.2")


def test_controller_barriers_see_the_perceived_velocity() -> None:
    """The perception is called per evaluated pair with that body's velocity and the obstacle's true one;
    an identity perception changes nothing; Gaussian noise turns the projection direction (h changes), a
    bias only scales v_rel (h, a function of its direction, stays; its velocity gradient, hence L_g h, does
    not)."""
    sc = load_scenario()
    sc = replace(sc, obstacle=replace(sc.obstacle, velocity=np.array([0.05, -0.08, 0.0])),
                 arm=replace(sc.arm, prefilter_distance=10.0))
    model = FrankaModel()
    rng = np.random.default_rng(2)
    q, dq, zero = sc.q0 + rng.normal(0, 0.1, 7), rng.normal(0, 0.5, 7), np.zeros(7)
    calls: list[tuple[int, np.ndarray, np.ndarray]] = []

    def identity(p: int, va: np.ndarray, vb: np.ndarray) -> np.ndarray:
        calls.append((p, np.array(va), np.array(vb)))
        return np.asarray(vb)

    truth = Controller(sc, model, use_cbf=False).step(q, dq, q, dq, zero, t=0.2)
    same = Controller(sc, model, use_cbf=False, perception=identity).step(q, dq, q, dq, zero, t=0.2)
    n = len(truth.rows)
    assert sorted(c[0] for c in calls) == list(range(n))  # every pair once (all within the pre-filter)
    assert all(np.allclose(c[2], [0.05, -0.08, 0.0]) for c in calls)
    assert [r.h for r in same.rows] == [r.h for r in truth.rows]
    noisy = Controller(sc, model, use_cbf=False, perception=VelocityNoise(0.2, 0.0, (1,)))
    moved = noisy.step(q, dq, q, dq, zero, t=0.2).rows
    assert any(abs(a.h - b.h) > 1e-3 for a, b in zip(moved, truth.rows, strict=True))
    biased = Controller(sc, model, use_cbf=False, perception=VelocityNoise(0.0, 0.5, (1,)))
    scaled = biased.step(q, dq, q, dq, zero, t=0.2).rows
    on = [i for i, r in enumerate(truth.rows) if r.active]
    assert on and all(scaled[i].h == pytest.approx(truth.rows[i].h, abs=1e-9) for i in on)
    assert any(np.max(np.abs(scaled[i].lg - truth.rows[i].lg)) > 1e-6 for i in on)


def test_cli_adds_the_noisy_variants(tmp_path) -> None:
    import json

    from sims.franka.suite.__main__ import main

    out = tmp_path / "s"
    argv = ["--out", str(out), "--seeds", "5", "--workers", "0", "--duration", "0.2",
            "--variants", "nocbf", "distance_hocbf", "--noise", "0.2"]
    assert main(argv) == 0
    recs = [json.loads(x) for x in (out / "records.jsonl").read_text().splitlines()]
    assert [(r["variant"], r["noise"]) for r in recs] == [("nocbf", "0"), ("distance_hocbf", "0"),
                                                         ("distance_hocbf@0.2", "0.2")]
    assert all("error" not in r for r in recs)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["variants"] == ["nocbf", "distance_hocbf", "distance_hocbf@0.2"]
    with pytest.raises(SystemExit):
        main([*argv[:-1], "0.3"])  # not a level
    with pytest.raises(SystemExit):
        main([*argv, "--noise-for", "c3bf"])  # not among the variants chosen
    with pytest.raises(SystemExit):
        main([*argv, "--noise-for", "nocbf"])  # no barrier to perturb


def test_cli_noise_for_picks_the_variants(tmp_path) -> None:
    import json

    from sims.franka.suite.__main__ import main

    out = tmp_path / "s"
    assert main(["--out", str(out), "--seeds", "5", "--workers", "0", "--duration", "0.1", "--variants",
                 "c3bf", "distance_hocbf", "--noise", "bias0.2", "--noise-for", "distance_hocbf"]) == 0
    recs = [json.loads(x) for x in (out / "records.jsonl").read_text().splitlines()]
    assert [r["variant"] for r in recs] == ["c3bf", "distance_hocbf", "distance_hocbf@bias0.2"]
