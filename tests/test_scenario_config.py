"""The scenario schema of both sims (sims/config): typed errors naming the key, unknown keys, checked modes,
shared defaults, the δ default, ``extends`` chains and cycles, and headon_latched.json as a variant."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from runtime.barriers.barrier import Alpha0Schedule
from runtime.errors import InvalidParameterError
from sims.config import ScenarioError, SpatialCbfConfig, TriggerConfig, build, read_scenario
from sims.franka import scenario as franka
from sims.franka.__main__ import main as franka_main
from sims.mobile import scenario as mobile
from sims.mobile.__main__ import main as mobile_main

MOBILE_DIR = mobile.DEFAULT_SCENARIO.parent
HEADON, HEADON_LATCHED = MOBILE_DIR / "headon.json", MOBILE_DIR / "headon_latched.json"

# sims/mobile/headon_latched.json as shipped before the schema (commit 82e01d2), verbatim but compact.
OLD_HEADON_LATCHED: dict[str, Any] = {
    "description": "Stress case of headon.json with the latched trigger (sims/trigger.py, a deviation from "
                   "eq. 36): the constraint stays imposed while d_min shrinks and until the obstacle is left "
                   "behind, so the side-by-side pass that ends in contact under eq. 36 keeps its constraint.",
    "dt": 0.01, "duration": 30.0,
    "robot": {"length": 3.0, "width": 2.0, "position": [0.0, 0.0], "heading_deg": 45.0, "speed": 0.0},
    "task": {"origin": [0.0, 0.0], "heading_deg": 45.0, "v_des": 1.0, "lookahead": 2.0, "k_heading": 2.0,
             "k_speed": 1.0, "k_brake": 2.0},
    "obstacles": [{"name": "oncoming", "color": "tab:purple", "length": 3.0, "width": 2.0,
                   "position": [10.02, 9.98], "velocity": [-0.3, -0.3], "omega": 0.0}],
    "cbf": {"tau": 0.3, "delta": 0.05, "gamma": 0.3, "kappa": None, "v_floor": 0.05, "smoothing": 0.001,
            "alpha0_rate": "analytic", "trigger": "latched", "release_cosine": 0.3, "release_speed": 0.01},
    "qp": {"u_min": [-1.0, -2.0], "u_max": [1.0, 2.0], "weights": [1.0, 10.0], "slack_linear": 1000.0,
           "slack_quadratic": 1000.0},
}


def _old_to_new(old: dict[str, Any]) -> dict[str, Any]:
    """The pre-schema layout mapped key by key: cbf.gamma → qp.gamma, cbf.trigger/release_* → trigger.*;
    the unused 2D ``kappa: null`` is dropped."""
    new = json.loads(json.dumps(old))
    cbf = new["cbf"]
    new["qp"]["gamma"] = cbf.pop("gamma")
    assert cbf.pop("kappa") is None
    new["trigger"] = {"mode": cbf.pop("trigger"), "release_cosine": cbf.pop("release_cosine"),
                      "release_speed": cbf.pop("release_speed")}
    return new


def _plain(obj: Any) -> Any:
    """A config as nested dicts/lists (arrays as lists, tuples as lists), for exact comparisons."""
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def _write(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(json.dumps(data))
    return path


def _edited(path: Path, tmp_path: Path, edit: dict[str, Any]) -> Path:
    """A copy of ``path`` with ``edit`` (dotted key → value; value ``...`` deletes the key)."""
    data = read_scenario(path)
    for key, value in edit.items():
        *parents, last = key.split(".")
        node = data
        for p in parents:
            node = node[int(p)] if isinstance(node, list) else node[p]
        if value is ...:
            del node[last]
        else:
            node[last] = value
    return _write(tmp_path / "edited.json", data)


@pytest.mark.parametrize(("loader", "edit", "message"), [
    (franka.load_scenario, {"cbf.kappa": -1}, "cbf.kappa: must be > 0, got -1.0"),
    (franka.load_scenario, {"cbf.kappa": True}, "cbf.kappa: must be a number, got True"),
    (franka.load_scenario, {"cbf.delta": -0.1}, "cbf.delta: must be >= 0, got -0.1"),
    (franka.load_scenario, {"qp.fade_time": float("nan")}, "qp.fade_time: must be finite, got nan"),
    (franka.load_scenario, {"qp.weights": [1, 1, 1, 1, 1]}, "qp.weights: must be a list of 6 numbers"),
    (franka.load_scenario, {"block.size": [0.1, 0.0, 0.1]}, "block.size[1]: must be > 0, got 0.0"),
    (franka.load_scenario, {"robot": [0.0] * 7}, "robot: must be an object"),
    (mobile.load_scenario, {"dt": 0}, "dt: must be > 0, got 0.0"),
    (mobile.load_scenario, {"obstacles.1.width": "wide"}, "obstacles[1].width: must be a number, got 'wide'"),
    (mobile.load_scenario, {"obstacles.0.velocity": [0, 0]}, "obstacles[0].velocity: must be non-zero"),
    (mobile.load_scenario, {"obstacles": []}, "obstacles: must be a non-empty list"),
    (mobile.load_scenario, {"trigger.release_cosine": 1.5}, "trigger.release_cosine: must be <= 1, got 1.5"),
    (mobile.load_scenario, {"qp.u_min": [-1, 3]}, "qp.u_min: must be < qp.u_max"),
    (mobile.load_scenario, {"obstacles.0.name": 3}, "obstacles[0].name: must be a string, got 3"),
])
def test_bad_values_name_the_key_and_the_value(tmp_path, loader, edit, message) -> None:
    shipped = franka.DEFAULT_SCENARIO if loader is franka.load_scenario else mobile.DEFAULT_SCENARIO
    bad = _edited(shipped, tmp_path, edit)
    with pytest.raises(ScenarioError) as err:
        loader(bad)
    assert str(err.value).startswith(message)
    assert isinstance(err.value, InvalidParameterError) and isinstance(err.value, ValueError)
    assert err.value.path == message.split(":")[0] and err.value.context["file"] == str(bad)


def test_error_carries_path_and_value(tmp_path) -> None:
    with pytest.raises(ScenarioError) as err:
        franka.load_scenario(_edited(franka.DEFAULT_SCENARIO, tmp_path, {"cbf.kappa": -1}))
    assert (err.value.path, err.value.value, err.value.problem) == ("cbf.kappa", -1.0, "must be > 0")


@pytest.mark.parametrize(("loader", "edit", "path"), [
    (mobile.load_scenario, {"notes": {"dt": "step [s]"}}, "notes"),  # the old notes are docstrings now
    (mobile.load_scenario, {"cbf.kappa": None}, "cbf.kappa"),  # 2D: no LogSumExp, no κ
    (mobile.load_scenario, {"cbf.gamma": 0.3}, "cbf.gamma"),  # γ lives in qp
    (mobile.load_scenario, {"trigger.release": 0.3}, "trigger.release"),
    (franka.load_scenario, {"cbf.smoothing": 0.001}, "cbf.smoothing"),  # 3D has no eq. 42 smoothing
    # obstacle.velocity and obstacle.omega are keys since issue 15 (sims/franka/motion.py); the box
    # does not rotate, so an angular velocity is not one
    (franka.load_scenario, {"obstacle.angular_velocity": [0, 0, 0]}, "obstacle.angular_velocity"),
])
def test_unknown_keys_are_errors(tmp_path, loader, edit, path) -> None:
    shipped = franka.DEFAULT_SCENARIO if loader is franka.load_scenario else mobile.DEFAULT_SCENARIO
    with pytest.raises(ScenarioError, match="unknown key") as err:
        loader(_edited(shipped, tmp_path, edit))
    assert err.value.path == path


def test_missing_required_keys_are_errors(tmp_path) -> None:
    with pytest.raises(ScenarioError, match=r"^cbf\.kappa: required key missing") as err:
        franka.load_scenario(_edited(franka.DEFAULT_SCENARIO, tmp_path, {"cbf.kappa": ...}))
    assert err.value.path == "cbf.kappa"
    with pytest.raises(ScenarioError, match=r"^qp\.gamma: required key missing"):
        mobile.load_scenario(_edited(mobile.DEFAULT_SCENARIO, tmp_path, {"qp.gamma": ...}))


@pytest.mark.parametrize(("edit", "message"), [
    ({"trigger.mode": "eq36"}, "trigger.mode: must be one of 'centroid', 'latched', got 'eq36'"),
    ({"cbf.alpha0_rate": "exact"},
     "cbf.alpha0_rate: must be one of 'analytic', 'finite_difference', got 'exact'"),
    ({"cbf.gradients": "never"},
     "cbf.gradients: must be one of 'auto', 'when_active', 'always', got 'never'"),
    ({"trigger.mode": "latched", "cbf.gradients": "when_active"},
     "cbf.gradients: must be 'always' or 'auto' with trigger.mode 'latched', got 'when_active'"),
])
def test_modes_are_checked(tmp_path, edit, message) -> None:
    with pytest.raises(ScenarioError) as err:
        mobile.load_scenario(_edited(mobile.DEFAULT_SCENARIO, tmp_path, edit))
    assert str(err.value).startswith(message)


def test_duration_override_is_validated() -> None:
    assert mobile.load_scenario(duration=0.5).steps == 50
    with pytest.raises(ScenarioError, match=r"^duration: must be > 0, got -1"):
        franka.load_scenario(duration=-1.0)


def test_shared_defaults_and_gradient_modes(tmp_path) -> None:
    assert (TriggerConfig().mode, TriggerConfig().release_cosine, TriggerConfig().release_speed) == \
        ("centroid", 0.3, 0.01)
    no_trigger = mobile.load_scenario(_edited(mobile.DEFAULT_SCENARIO, tmp_path, {"trigger": ...}))
    assert no_trigger.trigger == TriggerConfig() and no_trigger.gradients == "when_active"
    assert mobile.load_scenario(HEADON_LATCHED).gradients == "always"
    sc = franka.load_scenario()
    assert sc.gradients == "always"
    # Franka's latch thresholds differ from the shared defaults and are written in its file.
    assert (sc.trigger.mode, sc.trigger.release_cosine, sc.trigger.release_speed) == ("latched", 0.5, 0.01)
    assert not sc.qp.weights.flags.writeable  # a run cannot change its scenario


def test_delta_default_is_the_lse_offset_of_a_hexagon(tmp_path) -> None:
    """cbf.delta null: δ = lse_offset(6, κ) = ln(6)/κ (eq. 22), pinned; the 2D default is 0 (eq. 42 exact)."""
    edit = {"cbf.delta": None, "cbf.kappa": 20}
    sc = franka.load_scenario(_edited(franka.DEFAULT_SCENARIO, tmp_path, edit))
    assert sc.alpha0 == Alpha0Schedule(tau=10.0, delta=math.log(6) / 20)
    assert franka.load_scenario().alpha0.delta == 0.5  # the shipped margin
    assert mobile.load_scenario(_edited(mobile.DEFAULT_SCENARIO, tmp_path, {"cbf.delta": None})).alpha0 == \
        Alpha0Schedule(tau=0.3, delta=0.0)


def test_weighted_padding_needs_no_offset_and_reaches_the_barrier(tmp_path) -> None:
    """cbf.padding "weighted": the default δ is its containment offset 0, and the controller's barrier uses
    it; an unknown padding is a ScenarioError naming the field."""
    from runtime.robots.franka import FrankaModel
    from sims.franka.controller import Controller

    sc = franka.load_scenario(_edited(franka.DEFAULT_SCENARIO, tmp_path,
                                      {"cbf.delta": None, "cbf.padding": "weighted"}))
    assert sc.cbf.padding == "weighted" and sc.alpha0 == Alpha0Schedule(tau=10.0, delta=0.0)
    assert all(b.barrier.padding == "weighted" for b in Controller(sc, FrankaModel()).barriers)
    assert franka.load_scenario().cbf.padding == "uniform"  # the paper's, shipped
    with pytest.raises(ScenarioError, match="padding"):
        franka.load_scenario(_edited(franka.DEFAULT_SCENARIO, tmp_path, {"cbf.padding": "exact"}))


def test_headon_latched_is_headon_plus_the_trigger(tmp_path) -> None:
    variant = json.loads(HEADON_LATCHED.read_text())
    assert variant["extends"] == "headon.json"
    assert set(variant) == {"extends", "description", "trigger"}
    assert set(variant["trigger"]) == {"mode", "release_cosine", "release_speed"}
    merged = read_scenario(HEADON_LATCHED)
    assert merged == _old_to_new(OLD_HEADON_LATCHED)
    loaded = mobile.load_scenario(HEADON_LATCHED)
    assert _plain(loaded) == _plain(build(mobile.Scenario, _old_to_new(OLD_HEADON_LATCHED)))
    base = mobile.load_scenario(HEADON)
    same = dataclasses.replace(loaded, trigger=base.trigger, description=base.description)
    assert _plain(same) == _plain(base)


def test_extends_chain_resolves_relative_to_each_file(tmp_path) -> None:
    (tmp_path / "sub").mkdir()
    _write(tmp_path / "base.json", {"dt": 0.1, "cbf": {"tau": 1.0, "delta": 0.2}, "obstacles": [1, 2]})
    _write(tmp_path / "sub" / "mid.json",
           {"extends": "../base.json", "cbf": {"delta": 0.3}, "obstacles": [3]})
    _write(tmp_path / "sub" / "top.json", {"extends": "mid.json", "duration": 2.0})
    assert read_scenario(tmp_path / "sub" / "top.json") == {
        "dt": 0.1, "duration": 2.0, "cbf": {"tau": 1.0, "delta": 0.3}, "obstacles": [3]}  # lists replace


def test_extends_of_a_shipped_scenario_runs_from_the_cli(tmp_path) -> None:
    rel = os.path.relpath(HEADON_LATCHED, tmp_path)
    short = _write(tmp_path / "short.json",
                   {"extends": rel, "duration": 0.2, "trigger": {"release_speed": 0.02}})
    sc = mobile.load_scenario(short)
    assert (sc.steps, sc.trigger.mode, sc.trigger.release_speed) == (20, "latched", 0.02)
    assert mobile_main(["--scenario", str(short), "--out", str(tmp_path / "run")]) == 0
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["steps"] == 20


def test_extends_cycles_and_missing_bases_are_errors(tmp_path) -> None:
    _write(tmp_path / "a.json", {"extends": "b.json", "dt": 0.1})
    _write(tmp_path / "b.json", {"extends": "a.json"})
    with pytest.raises(ScenarioError, match=r"^extends: cycle a\.json -> b\.json -> a\.json"):
        read_scenario(tmp_path / "a.json")
    _write(tmp_path / "self.json", {"extends": "self.json"})
    with pytest.raises(ScenarioError, match=r"cycle self\.json -> self\.json"):
        mobile.load_scenario(tmp_path / "self.json")
    _write(tmp_path / "orphan.json", {"extends": "missing.json"})
    with pytest.raises(ScenarioError, match=r"^extends: scenario file not found") as err:
        read_scenario(tmp_path / "orphan.json")
    assert err.value.context["file"] == str((tmp_path / "orphan.json").resolve())
    _write(tmp_path / "num.json", {"extends": 3})
    with pytest.raises(ScenarioError, match=r"^extends: must be a file name"):
        read_scenario(tmp_path / "num.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ScenarioError, match="must hold a JSON object"):
        read_scenario(tmp_path / "list.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(ScenarioError, match="not valid JSON"):
        read_scenario(tmp_path / "broken.json")
    with pytest.raises(ScenarioError, match="scenario file not found"):
        mobile.load_scenario(tmp_path / "nowhere.json")


@pytest.mark.parametrize(("main", "shipped"), [(mobile_main, mobile.DEFAULT_SCENARIO),
                                               (franka_main, franka.DEFAULT_SCENARIO)])
def test_cli_reports_a_bad_scenario_without_running(tmp_path, capsys, main, shipped) -> None:
    bad = _edited(shipped, tmp_path, {"trigger.mode": "sticky"})
    with pytest.raises(SystemExit) as ex:
        main(["--scenario", str(bad), "--out", str(tmp_path / "run")])
    assert ex.value.code == 2
    assert "trigger.mode: must be one of 'centroid', 'latched', got 'sticky'" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_a_bound_holds_exactly_where_the_validator_accepts(kappa: float) -> None:
    data = {"kappa": kappa, "tau": 10.0, "v_floor": 0.01}
    if math.isfinite(kappa) and kappa > 0:
        assert build(SpatialCbfConfig, data, "cbf").kappa == kappa
    else:
        with pytest.raises(ScenarioError) as err:
            build(SpatialCbfConfig, data, "cbf")
        assert err.value.path == "cbf.kappa"


def test_duplicate_keys_and_huge_numbers_are_errors(tmp_path) -> None:
    text = mobile.PAPER_SCENARIO.read_text().replace('"dt": 0.01,', '"dt": 0.01, "dt": 0.02,')
    (tmp_path / "dup.json").write_text(text)
    with pytest.raises(ScenarioError, match=r"^dt: key given twice"):
        mobile.load_scenario(tmp_path / "dup.json")
    huge = _edited(mobile.DEFAULT_SCENARIO, tmp_path, {"qp.slack_linear": 10**400})
    with pytest.raises(ScenarioError, match=r"^qp\.slack_linear: must be finite"):
        mobile.load_scenario(huge)
