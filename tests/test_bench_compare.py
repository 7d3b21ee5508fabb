"""``python -m bench.compare``: ratios of two releases' bench figures, the verdict and its exit status."""

from __future__ import annotations

import json

import pytest

from bench.compare import compare, flatten, main, over_limit, table


def _run(c_cold: float, ctrl: float, ipopt: float) -> dict:
    return {"min_scaling": {"by_n": {"4": {"c": {"cold": {"median_us": c_cold, "p99_us": 10 * c_cold}},
                                           "ipopt": {"time": {"median_us": ipopt}}}}},
            "controller": {"timing_us": {"total": {"p50": ctrl, "max": 99.0}}, "steps": 6000},
            "flag": True}


def test_flatten_keeps_numbers_only() -> None:
    f = flatten(_run(3.0, 38.0, 1e4))
    assert f["min_scaling.by_n.4.c.cold.median_us"] == 3.0
    assert f["controller.steps"] == 6000.0
    assert "flag" not in f
    assert flatten({"a": [1, {"b": 2.5}]}) == {"a[0]": 1.0, "a[1].b": 2.5}


def test_median_and_best_ratios_over_alternated_runs() -> None:
    before = [flatten(_run(c, 37.0, 1e4)) for c in (11.0, 12.0, 20.0)]
    after = [flatten(_run(c, 41.0, 2e4)) for c in (3.0, 2.5, 3.5)]
    r = {x.key: x for x in compare(before, after)}
    cold = r["min_scaling.by_n.4.c.cold.median_us"]
    got = (cold.before_median, cold.after_median, cold.before_best, cold.after_best)
    assert got == (12.0, 3.0, 11.0, 2.5)
    assert cold.median_ratio == pytest.approx(0.25) and cold.best_ratio == pytest.approx(2.5 / 11)
    assert "min_scaling.by_n.4.c.cold.p99_us" not in r  # medians only
    ctrl = r["controller.timing_us.total.p50"]
    assert ctrl.ratio() == pytest.approx(41 / 37) and not ctrl.reference
    assert r["min_scaling.by_n.4.ipopt.time.median_us"].reference
    flagged = over_limit(r.values(), 1.10)
    # IPOPT 2× slower is noise of a reference solver, not flagged
    assert [x.key for x in flagged] == ["controller.timing_us.total.p50"]
    text = table(r.values(), 1.10)
    assert text.startswith("**1 release figure(s) over 1.10×") and "Reference solvers" in text


def test_a_figure_missing_on_one_side_is_not_compared() -> None:
    before = [flatten({"a": {"median_us": 1.0}, "b": {"median_us": 1.0}})]
    after = [flatten({"a": {"median_us": 1.05}})]
    assert [r.key for r in compare(before, after)] == ["a.median_us"]
    assert "No release figure over" in table(compare(before, after))
    with pytest.raises(ValueError):
        compare([], after)


def test_cli_exit_status_and_jsonl_input(tmp_path, capsys) -> None:
    b, a = tmp_path / "before.jsonl", tmp_path / "after.json"
    b.write_text("\n".join(json.dumps(_run(c, 37.0, 1e4)) for c in (11.0, 12.0)) + "\n")
    a.write_text(json.dumps(_run(3.0, 37.5, 1e4)))
    assert main(["--before", str(b), "--after", str(a)]) == 0
    assert "No release figure over 1.10×" in capsys.readouterr().out
    a.write_text(json.dumps(_run(30.0, 37.5, 1e4)))
    out = tmp_path / "t.md"
    assert main(["--before", str(b), "--after", str(a), "--out", str(out)]) == 1
    assert "**over**" in out.read_text()
    with pytest.raises(SystemExit):
        main(["--before", str(b), "--after", str(a), "--limit", "0.9"])
