"""Markdown rendering of ``bench.json`` (the same numbers, nothing recomputed except ratios shown)."""

from __future__ import annotations

from typing import Any


def _us(s: dict[str, Any] | None, key: str = "median_us") -> str:
    if not s or s.get(key) is None:
        return "–"
    v = float(s[key])
    return f"{v:.3g}" if v < 1000 else f"{v:,.0f}"


def _x(v: float | None) -> str:
    return "–" if v is None else (f"{v:.2g}×" if v < 10 else f"{v:,.0f}×")


def _e(v: float | None) -> str:
    return "–" if v is None else f"{v:.1e}"


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|",
            *["| " + " | ".join(r) + " |" for r in rows], ""]


def _runtime_rows(by_n: dict[str, Any], label: str = "") -> list[list[str]]:
    rows = []
    for n, g in by_n.items():
        for m in ("cold", "warm"):
            c, py, it, fl = (g["c"] or {}).get(m), g["runtime_py"][m], g["iterations"][m], g["flags"][m]
            rows.append([n + label, m, _us(c), _us(c, "p99_us"), _us(py), _us(py, "p99_us"),
                         _x(g["ratios"][f"python_over_c_{m}"]), f"{it['mean']:.1f}", f"{it['p99']:.0f}",
                         f"{100 * fl['cold_restart']:.0f} / {100 * fl['dual_fallback']:.0f}",
                         str(g["not_converged"][m])])
        c = g["c"] or {}
        if "pred" in c:  # C only: the predicted warm start (issue 12)
            it = c["pred_iterations"]
            rows.append([n + label, "pred (C)", _us(c["pred"]), _us(c["pred"], "p99_us"), "–", "–", "–",
                         f"{it['mean']:.1f}", f"{it['p99']:.0f}", "–", "–"])
    return rows


def _ref_rows(by_n: dict[str, Any]) -> list[list[str]]:
    rows = []
    for n, g in by_n.items():
        vm, r = g["vm"] or {}, g["ratios"]
        row = [n, _us(vm.get("cold")), _us(vm.get("warm")), _x(r["vm_over_runtime_cold"]),
               _x(r["vm_over_c_kkt_eval"])]
        for name in ("ipopt", "clarabel", "scs"):
            t = (g[name] or {}).get("time")
            row += [f"{_us(t)} ({_us(t, 'p99_us')})", _x(r[f"{name}_over_runtime"])]
            if name != "ipopt":
                row.append(_x(r[f"{name}_solver_reported_over_runtime"]))
        rows.append(row)
    return rows


def _agree_rows(by_n: dict[str, Any]) -> list[list[str]]:
    rows = []
    for n, g in by_n.items():
        cells = [n]
        blocks = ((g["c"] or {}).get("agreement"), (g["vm"] or {}).get("agreement"), g["ipopt"],
                  g["clarabel"], g["scs"])
        for blk in blocks:
            if not blk:
                cells.append("–")
                continue
            cell = f"{_e(blk['max_abs_dalpha'])} ({blk['within_1e-6']}/{blk['n']})"
            failed = blk["n"] - blk["success"] if "success" in blk else 0
            if failed:
                cell += f"; {failed} not successful, max over the rest {_e(blk['max_abs_dalpha_successful'])}"
            cells.append(cell)
        rows.append(cells)
    return rows


def _target_rows(targets: list[dict[str, Any]]) -> list[list[str]]:
    rows = []
    for t in targets:
        v = t["value"]
        val = "–" if v is None else (f"{v:.3g}" if t["unit"] != "x" else _x(v))
        met = {True: "met", False: "**not met**", None: "not evaluated"}[t["met"]]
        rows.append([t["name"], f"{val} {t['unit'] if t['unit'] != 'x' else ''}".strip(),
                     f"{t['comparison']} {t['limit']:g} {t['unit']}", met])
    return rows


def _cbf_rows(res: dict[str, Any]) -> list[list[str]]:
    rows = []
    c2, c3, ctl = res.get("cbf2d") or {}, res.get("cbf3d") or {}, res.get("controller") or {}
    if "evaluate" in c2:
        rows.append(["2D CBF evaluate", _us(c2["evaluate"]), _us(c2["evaluate"], "p99_us"),
                     f"C pipeline {_us(c2['c_pipeline'])} µs; Python around it "
                     f"{100 * c2['python_around_generated_share']:.0f} %"])
    if "evaluate" in c3:
        sh = c3["shares_of_median_record_total"]
        rows.append(["3D CBF evaluate", _us(c3["evaluate"]), _us(c3["evaluate"], "p99_us"),
                     f"c {100 * sh['c']:.0f} %, gjk {100 * sh['gjk']:.0f} %, rest {100 * sh['rest']:.0f} %; "
                     f"iterations mean {c3['iterations']['mean']:.1f}"])
    if "timing_us" in ctl:
        t = ctl["timing_us"]["total"]
        rows.append([f"controller step ({ctl['duration_s']:g} s scenario)", f"{t.get('p50', 0):.3g}",
                     f"{t.get('p99', 0):.3g}", f"wall {ctl['wall_time_s']:.2f} s, barrier p50 "
                     f"{ctl['timing_us']['barrier'].get('p50', 0):.3g} µs, QP p50 "
                     f"{ctl['timing_us']['qp'].get('p50', 0):.3g} µs"])
    if "shipped" in ctl:
        t, shipped = ctl["shipped"]["timing_us"]["total"], ctl["shipped"]
        rows.append(["controller step, shipped settings (latch + certified backup)", f"{t.get('p50', 0):.3g}",
                     f"{t.get('p99', 0):.3g}", f"wall {shipped['wall_time_s']:.2f} s; gatekeeper steps "
                     f"{shipped['guard']}"])
    for key, label in (("cbf2d", "2D CBF"), ("cbf3d", "3D CBF"), ("controller", "controller")):
        blk = res.get(key) or {}
        if "error" in blk:
            rows.append([label, "–", "–", f"error: {blk['error']}"])
    return rows


def render(res: dict[str, Any]) -> str:
    """The whole report as Markdown."""
    ms = res["min_scaling"]
    st, by_n = ms["settings"], ms["by_n"]
    kind = "quick" if res["meta"]["quick"] else "full"
    out = [f"# dpcbf benchmarks ({res['meta']['date']}, {kind} run)", "",
           f"α* + gradients, κ = {st['kappa']:g}, N vertices for both shapes, {st['per_kind']} separated + "
           f"{st['per_kind']} overlapping pairs per N; times in µs per call (median, p99).", ""]
    out += ["## Runtime: C harness vs Python (`MinScalingSolver.polygons`)", ""]
    hk = res.get("ms_kappa1000") or {}
    high = _runtime_rows(hk["by_n"], f", κ = {hk['settings']['kappa']:g}") if "by_n" in hk else []
    out += _table(["N", "start", "C med", "C p99", "Py med", "Py p99", "Py/C", "iter mean", "iter p99",
                   "% cold restart / dual", "not conv."], _runtime_rows(by_n) + high)
    if "error" in hk:
        out += [f"κ = 1000 rows: error: {hk['error']}", ""]
    elif hk.get("errors"):
        failed = "; ".join(f"{k}: {v}" for k, v in hk["errors"].items())
        out += [f"κ = 1000 rows, methods that failed: {failed}", ""]
    elif high:
        out += [f"Rows marked κ = {hk['settings']['kappa']:g}: the same N = 4 / 8 pairs at κ = 1000 "
                "(issue 9 item 6), runtime only.", ""]
    out += ["## Reference solvers (α* only except the VM; ratios vs the runtime's cold Python call)", ""]
    out += _table(["N", "VM cold", "VM warm", "VM/rt", "KKT eval VM/C", "IPOPT med (p99)", "IPOPT/rt",
                   "Clarabel med (p99)", "Clarabel/rt", "(solver-timed)", "SCS med (p99)", "SCS/rt",
                   "(solver-timed)"], _ref_rows(by_n))
    out += ["VM: the C driver's algorithm ported to Python over the uncompiled CasADi SX functions "
            "(bench/casadi_vm.py), gradients on. IPOPT/Clarabel/SCS: whole call from Python (problem "
            "assembly included), α* only — gradients would need an extra KKT/sensitivity solve. "
            "(solver-timed): the solver's own reported time over the runtime's cold call. rt = runtime cold "
            "call from Python.", ""]
    out += ["## Agreement with the runtime's α*: max |Δα| (solves within 1e-6 / solves)", "",
            "C harness and VM: cold and warm solves; reference solvers: the base pairs (cold). "
            "Not successful: the solver's own status (IPOPT: neither attempt succeeded; Clarabel: not "
            "`Solved`, e.g. `AlmostSolved`; SCS: not `solved`).", ""]
    out += _table(["N", "C harness", "CasADi VM", "IPOPT", "Clarabel", "SCS"], _agree_rows(by_n))
    out += ["## Targets (medians)", ""]
    out += _table(["target", "measured", "limit", "status"],
                  _target_rows(ms["targets"] + (res.get("controller") or {}).get("targets", [])
                               + (res.get("native_step") or {}).get("targets", [])))
    if res.get("ms_worst"):
        from bench.ms_worst import render_worst

        out += render_worst(res["ms_worst"])
    rows = _cbf_rows(res)
    if rows:
        out += ["## CBF evaluations and controller", ""]
        out += _table(["what", "median µs", "p99 µs", "notes"], rows)
    if res.get("native_step"):
        from bench.native_step_bench import render_native_step

        out += render_native_step(res["native_step"])
    if ms["errors"]:
        out += ["Methods that failed: " + "; ".join(f"{k}: {v}" for k, v in ms["errors"].items()), ""]
    out += [f"Machine: {res['meta']['machine']}; load average before/after "
            f"{res['meta']['loadavg_before']} / {res['meta']['loadavg_after']}. Method details: bench/*.py "
            "docstrings and bench.json.", ""]
    return "\n".join(out)
