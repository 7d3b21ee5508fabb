"""Smoke test of the benchmark code paths (``python -m bench --quick``): tiny counts, no timing assertions.

Correctness of what the bench compares is checked (same α* from every method on the quick pairs); speed is
only reported by the bench itself.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bench.__main__ import _hook, main
from bench.conic import exp_cone_problem, halfplane_rows, solve_clarabel
from bench.pairs import KINDS, make_cases, polygons_overlap

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_cases_are_deterministic_and_labelled_by_geometry():
    cases = make_cases((4, 8), per_kind=2, seed=7)
    again = make_cases((4, 8), per_kind=2, seed=7)
    assert [c.n for c in cases] == [4] * 4 + [8] * 4
    assert all(np.array_equal(a.va2, b.va2) for a, b in zip(cases, again, strict=True))
    for c in cases:
        assert c.kind in KINDS
        assert polygons_overlap(c.va, c.vb) == (c.kind == "overlapping")
        assert c.va.shape == c.va2.shape == (c.n, 2)
        assert 0 < np.abs(c.vb2 - c.vb).max() < 0.2 * np.ptp(c.vb, axis=0).max()  # a small move


def test_conic_form_matches_the_runtime(solver):
    a, b = SQUARE, SQUARE[::-1] + [3.0, 0.5]  # B clockwise on purpose
    rows, c = halfplane_rows(a)
    np.testing.assert_allclose(c, [0.5, 0.5])
    np.testing.assert_allclose(np.abs(rows).max(axis=1), 2.0)  # |a_i| = 1 / half-width
    p = exp_cone_problem(a, b, 20.0)
    assert p.a.shape == (2 + 3 * 8, 3 + 8) and p.n_exp == 8
    ref = solver.polygons(a, b, 20.0)
    res = solve_clarabel(a, b, 20.0)
    assert res.success
    assert abs(res.alpha - ref.alpha) < 1e-6


def test_hooks_record_errors_instead_of_raising():
    def boom() -> dict:
        raise RuntimeError("broken benchmark")

    failed = _hook(boom)
    assert failed["error"] == "RuntimeError: broken benchmark" and "boom" in failed["traceback"]
    assert _hook(lambda: {"ok": 1}) == {"ok": 1}


def test_a_failing_benchmark_fails_the_command(tmp_path, monkeypatch, lib, capsys):
    """A benchmark that raises is reported in the table and makes ``python -m bench`` exit 1."""
    import bench.__main__ as bm

    def broken(quick: bool) -> dict:
        return bm._hook(lambda: 1 / 0)

    monkeypatch.setattr(bm, "hook_controller", broken)
    assert bm.main(["--out", str(tmp_path), "--quick"]) == 1
    assert "benchmark controller failed: ZeroDivisionError" in capsys.readouterr().err
    assert "error" in json.loads((tmp_path / "bench.json").read_text())["controller"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory, lib) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("bench")
    assert main(["--out", str(out), "--quick"]) == 0
    return json.loads((out / "bench.json").read_text()), (out / "bench.md").read_text()


def test_quick_run_writes_json_and_markdown(quick_run):
    res, md = quick_run
    ms = res["min_scaling"]
    assert res["meta"]["quick"] is True
    assert set(ms["by_n"]) == {"4", "6", "8"}
    assert ms["errors"] == {}, ms["errors"]
    for g in ms["by_n"].values():
        for method in ("runtime_py", "c", "vm"):
            for mode in ("cold", "warm"):
                assert g[method][mode]["n"] > 0 and math.isfinite(g[method][mode]["median_us"])
        for name in ("ipopt", "clarabel", "scs"):
            assert g[name]["time"]["n"] > 0
        assert g["flags"]["warm"]["warm"] == 1.0  # every warm solve used its warm start
        assert g["not_converged"] == {"cold": 0, "warm": 0}
    names = {t["name"].split(",")[0] for t in ms["targets"]}
    assert names >= {"warm N=8 + gradients", "cold N=8 + gradients"}
    assert "| N | start |" in md and "## Targets" in md
    w = res["ms_worst"]  # issue 12: the cold-start distribution, C and Python, κ 5–3000
    assert "error" not in w, w.get("error")
    assert w["c"]["cold"]["not_converged"] == 0 and w["runtime_py"]["cold"]["not_converged"] == 0
    assert w["c"]["cold"]["time"]["n_pairs"] == w["settings"]["n_pairs"]
    assert "α* worst case" in md and "pred (C)" in md
    hk = res["ms_kappa1000"]  # issue 9 item 6: the runtime at κ = 1000, C and Python, N = 4 / 8
    assert "error" not in hk and hk["errors"] == {}, hk
    assert hk["settings"]["kappa"] == 1000.0 and set(hk["by_n"]) == {"4", "8"}
    for g in hk["by_n"].values():
        for method in ("runtime_py", "c"):
            for mode in ("cold", "warm"):
                assert g[method][mode]["n"] > 0 and math.isfinite(g[method][mode]["median_us"])
        assert g["not_converged"] == {"cold": 0, "warm": 0}
        assert g["c"]["agreement"]["max_abs_dalpha"] <= 1e-12 and g["c"]["same_iterations"]
    assert "| 8, κ = 1000 | cold |" in md and "| 4, κ = 1000 | warm |" in md


def test_quick_run_methods_agree(quick_run):
    """C harness = runtime (same code), VM = runtime (same algorithm), references to ~1e-6."""
    res, _ = quick_run
    for g in res["min_scaling"]["by_n"].values():
        assert g["c"]["agreement"]["max_abs_dalpha"] <= 1e-12
        assert g["c"]["same_iterations"]
        assert g["vm"]["agreement"]["max_abs_dalpha"] <= 1e-9
        assert g["vm"]["same_iterations"]  # the port still follows the C driver step for step
        for name in ("ipopt", "clarabel"):
            # IPOPT stalls on ~1-2 % of random pairs (see codegen/reference.py): compare where it succeeded
            assert g[name]["success"] >= g[name]["n"] - 1, (name, g[name]["statuses"])
            assert g[name]["max_abs_dalpha_successful"] <= 1e-6, name


def test_quick_run_hooks_report_or_record(quick_run):
    res, _ = quick_run
    for key in ("cbf2d", "cbf3d", "controller"):
        blk = res[key]
        assert "error" in blk or "skipped" in blk or "evaluate" in blk or "timing_us" in blk, key
    assert "evaluate" in res["cbf2d"], res["cbf2d"].get("error")
    assert "timing_us" in res["controller"], res["controller"].get("error")
    nat = res["native_step"]
    assert "c" in nat, nat.get("error")
    assert nat["parity"]["max_abs_du_c_vs_python_exact"] <= 1e-9 and nat["parity"]["same_statuses"]
    shipped = nat["shipped"]
    assert shipped["trigger"] == "latched" and shipped["parity"]["same_statuses"]
    assert shipped["parity"]["max_abs_du_c_vs_python_exact"] <= 1e-9
    names = {t["name"] for t in nat["targets"]}
    assert "one-call C path (shipped), step_input, u only, p99 / median" in names and len(names) == 8
