"""Per-N summary of the α* benchmark records (:mod:`bench.min_scaling_bench`): timings, iterations, fallback
fractions, agreement with the runtime's α*, ratios and targets."""

from __future__ import annotations

import itertools
from typing import Any

from bench.pairs import KINDS, PairCase
from bench.stats import int_stats, max_abs, ratio, summarize_ns
from runtime.native.contract import current

FLAG_BITS = {k.lower(): current().flags[k] for k in ("WARM", "COLD_RESTART", "DUAL_FALLBACK", "BOUNDARY")}
_FALLBACK = FLAG_BITS["cold_restart"] | FLAG_BITS["dual_fallback"]  # the solve left the plain Newton path
ALPHA_AGREEMENT = 1e-6  # |α − α_runtime| counted as agreement for the reference solvers
TARGETS_US = {"c_warm_n8": 2.0, "py_warm_n8": 5.0, "py_cold": 10.0, "c_pred_n8": 1.0}
TARGET_SPEEDUP = 200.0
MODES = ("cold", "warm")


def _cat(records: list[dict[str, Any]], idx: list[int], key: str) -> list[float]:
    return list(itertools.chain.from_iterable(
        r[key] if isinstance(r[key], list) else [r[key]] for r in (records[i] for i in idx)))


def _flags(flags: list[int]) -> dict[str, float]:
    n = max(len(flags), 1)
    out = {name: sum(1 for f in flags if f & bit) / n for name, bit in FLAG_BITS.items()}
    out["any_fallback"] = sum(1 for f in flags if f & _FALLBACK) / n
    return out


def _timing(records: list[dict[str, Any]] | None, idx: list[int]) -> dict[str, Any] | None:
    if records is None:
        return None
    out = {m: summarize_ns(_cat(records, idx, f"t_{m}_ns")) for m in MODES}
    if "t_pred_ns" in records[0]:  # the C harness's predicted warm start (issue 12)
        out["pred"] = summarize_ns(_cat(records, idx, "t_pred_ns"))
        out["pred_iterations"] = int_stats([records[i]["pred"]["iterations"] for i in idx])
        n_le2 = sum(records[i]["pred"]["iterations"] <= 2 for i in idx)
        out["pred_at_most_2_steps"] = n_le2 / max(len(idx), 1)
    if "t_kkt_ns" in records[0]:
        out["kkt_eval"] = summarize_ns(_cat(records, idx, "t_kkt_ns"))
    return out


def _agreement(ref: list[dict[str, Any]], other: list[dict[str, Any]] | None, idx: list[int],
               get: Any) -> dict[str, Any] | None:
    if other is None:
        return None
    diffs = [get(other[i], m) - ref[i][m]["alpha"] for i in idx for m in MODES
             if get(other[i], m) is not None]
    return {"max_abs_dalpha": max_abs(diffs), "within_1e-6": sum(abs(d) <= ALPHA_AGREEMENT for d in diffs),
            "n": len(diffs)}


def _solver_block(records: list[dict[str, Any]] | None, idx: list[int], rt: list[dict[str, Any]]) -> Any:
    if records is None:
        return None
    diffs = [records[i]["alpha"] - rt[i]["cold"]["alpha"] for i in idx]
    ok = [d for d, i in zip(diffs, idx, strict=True) if records[i]["success"]]
    statuses: dict[str, int] = {}
    for i in idx:
        s = str(records[i].get("status", "success" if records[i]["success"] else "failure"))
        statuses[s] = statuses.get(s, 0) + 1
    solver_only = [1e9 * records[i]["solver_time_s"] for i in idx if "solver_time_s" in records[i]]
    return {"time": summarize_ns(_cat(records, idx, "t_ns")),
            "solver_reported_time": summarize_ns(solver_only),
            "iterations": int_stats(_cat(records, idx, "iterations")),
            "success": sum(bool(records[i]["success"]) for i in idx), "statuses": statuses,
            "max_abs_dalpha": max_abs(diffs), "within_1e-6": sum(abs(d) <= ALPHA_AGREEMENT for d in diffs),
            "max_abs_dalpha_successful": max_abs(ok), "n": len(idx)}


def _group(cases: list[PairCase], methods: dict[str, Any], idx: list[int]) -> dict[str, Any]:
    rt, c, vm = methods["runtime_py"], methods.get("c"), methods.get("vm")
    c_cases = c["cases"] if c else None
    g: dict[str, Any] = {
        "pairs": {k: sum(cases[i].kind == k for i in idx) for k in KINDS},
        "runtime_py": _timing(rt, idx), "c": _timing(c_cases, idx), "vm": _timing(vm, idx),
        "iterations": {m: int_stats([rt[i][m]["iterations"] for i in idx]) for m in MODES},
        "flags": {m: _flags([rt[i][m]["flags"] for i in idx]) for m in MODES},
        "not_converged": {m: sum(not rt[i][m]["converged"] for i in idx) for m in MODES},
    }
    if vm is not None:
        g["vm"]["evaluations"] = {m: int_stats([vm[i][m]["evaluations"] for i in idx]) for m in MODES}
        g["vm"]["not_converged"] = {m: sum(not vm[i][m]["converged"] for i in idx) for m in MODES}
        plain = [(i, m) for i in idx for m in MODES
                 if vm[i][m]["converged"] and not rt[i][m]["flags"] & _FALLBACK]
        g["vm"]["same_iterations"] = all(vm[i][m]["iterations"] == rt[i][m]["iterations"] for i, m in plain)
        g["vm"]["agreement"] = _agreement(rt, vm, idx,
                                          lambda r, m: r[m]["alpha"] if r[m]["converged"] else None)
    if c_cases is not None:
        g["c"]["agreement"] = _agreement(rt, c_cases, idx, lambda r, m: r[m]["alpha"])
        g["c"]["same_iterations"] = all(c_cases[i][m]["iterations"] == rt[i][m]["iterations"]
                                        for i in idx for m in MODES)
    for name in ("ipopt", "clarabel", "scs"):
        g[name] = _solver_block(methods.get(name), idx, rt)
    g["ratios"] = _ratios(g)
    return g


def _ratios(g: dict[str, Any]) -> dict[str, Any]:
    py, c, vm = g["runtime_py"], g["c"] or {}, g["vm"] or {}
    out: dict[str, Any] = {f"python_over_c_{m}": ratio(py[m], c.get(m)) for m in MODES}
    out |= {f"vm_over_runtime_{m}": ratio(vm.get(m), py[m]) for m in MODES}
    out |= {f"vm_over_c_{m}": ratio(vm.get(m), c.get(m)) for m in MODES}
    out["vm_over_c_kkt_eval"] = ratio(vm.get("kkt_eval"), c.get("kkt_eval"))
    for name in ("ipopt", "clarabel", "scs"):
        t = (g[name] or {}).get("time")
        out[f"{name}_over_runtime"] = ratio(t, py["cold"])
        out[f"{name}_over_runtime_warm"] = ratio(t, py["warm"])
        out[f"{name}_over_c"] = ratio(t, c.get("cold"))
        solver_only = (g[name] or {}).get("solver_reported_time")
        out[f"{name}_solver_reported_over_runtime"] = ratio(solver_only, py["cold"])
    return out


def _target(name: str, value: float | None, limit: float, at_most: bool, unit: str) -> dict[str, Any]:
    met = None if value is None else (value <= limit if at_most else value >= limit)
    return {"name": name, "value": value, "limit": limit, "comparison": "<=" if at_most else ">=",
            "unit": unit, "met": met}


def targets(by_n: dict[str, Any]) -> list[dict[str, Any]]:
    """The brief's targets, evaluated on medians (met / not met, never asserted)."""
    out = []
    n8 = by_n.get("8")
    if n8:
        c_warm = (n8["c"] or {}).get("warm", {}).get("median_us")
        out.append(_target("warm N=8 + gradients, C, median", c_warm, TARGETS_US["c_warm_n8"], True, "us"))
        out.append(_target("warm N=8 + gradients, Python, median", n8["runtime_py"]["warm"].get("median_us"),
                           TARGETS_US["py_warm_n8"], True, "us"))
        pred = (n8["c"] or {}).get("pred")
        out.append(_target("predicted warm N=8 + gradients, C, median (issue 12)",
                           pred.get("median_us") if pred else None, TARGETS_US["c_pred_n8"], True, "us"))
        share = (n8["c"] or {}).get("pred_at_most_2_steps")
        out.append(_target("predicted warm N=8: share of solves with <= 2 Newton steps (issue 12)", share,
                           1.0, False, "share"))
    for n, g in by_n.items():
        value = g["runtime_py"]["cold"].get("median_us")
        out.append(_target(f"cold N={n} + gradients, Python, median", value, TARGETS_US["py_cold"], True,
                           "us"))
    for name in ("ipopt", "clarabel", "scs"):
        vals = [(g["ratios"][f"{name}_over_runtime"], n) for n, g in by_n.items()
                if g["ratios"][f"{name}_over_runtime"] is not None]
        worst = min(vals) if vals else (None, "-")
        out.append(_target(f"{name} / runtime cold (Python), min over N (at N={worst[1]})", worst[0],
                           TARGET_SPEEDUP, False, "x"))
    return out


def summarize(cases: list[PairCase], methods: dict[str, Any]) -> dict[str, Any]:
    """``by_n`` (and ``by_n_kind``) summaries, targets, and the C harness's metadata."""
    sizes = sorted({c.n for c in cases})
    by_n = {str(n): _group(cases, methods, [c.index for c in cases if c.n == n]) for n in sizes}
    by_kind = {f"{n}/{k}": _group(cases, {"runtime_py": methods["runtime_py"], "c": methods.get("c")},
                                  [c.index for c in cases if c.n == n and c.kind == k])
               for n in sizes for k in KINDS if any(c.n == n and c.kind == k for c in cases)}
    c = methods.get("c") or {}
    c_meta = {k: v for k, v in c.items() if k != "cases"}
    if "clock_overhead_ns" in c_meta:
        c_meta["clock_overhead"] = summarize_ns(c_meta.pop("clock_overhead_ns"))
    return {"by_n": by_n, "by_n_kind": {k: {key: g[key] for key in ("pairs", "runtime_py", "c", "iterations",
                                                                    "flags", "not_converged")}
                                        for k, g in by_kind.items()},
            "targets": targets(by_n), "c_harness": c_meta}
