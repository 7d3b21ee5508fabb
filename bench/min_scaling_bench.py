"""α* + gradients of polygon pairs (N = 4, 6, 8 for both shapes, κ = 20): every method on the same pairs;
and the runtime alone (C harness and Python, cold and warm) at κ = 1000 on the N = 4 and 8 pairs
(:func:`bench_high_kappa`, issue 9 item 6).

Methods (each records per-case results and per-call wall times; :mod:`bench.ms_aggregate` summarises):

* ``runtime_py``: ``MinScalingSolver.polygons`` from Python (ctypes → generated C), gradients on, dz off.
  Cold: no warm start. Warm: the perturbed pair (:mod:`bench.pairs`) with the base pair's result as
  ``warm_start``. One ``perf_counter_ns`` pair around each call (its own cost is in ``meta``).
* ``c``: the C harness (``bench/c/bench_min_scaling.c``) calling ``dpcbf_min_scaling_pp`` directly, same
  cold/warm protocol and gradients, ``clock_gettime`` around each call; plus the per-evaluation time of
  ``dpcbf_pp_kkt`` alone.
* ``vm``: the same algorithm on the uncompiled CasADi SX functions (:mod:`bench.casadi_vm`).
* ``ipopt``: :func:`codegen.reference.ipopt_min_scaling` (CasADi nlpsol, cold by construction), α* only.
* ``clarabel``, ``scs``: the exponential-cone program (:mod:`bench.conic`), α* only, assembly included.

Timing rounds go over all cases in turn (cold then warm per case), so slow drifts of a shared machine
spread over every case rather than biasing one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from bench.c_harness import compile_harness, run_harness, write_cases
from bench.pairs import PairCase, make_cases


@dataclass(frozen=True)
class MinScalingSettings:
    """Counts and solver options of the α* benchmark."""

    sizes: tuple[int, ...] = (4, 6, 8)
    per_kind: int = 10  # separated and overlapping pairs per N
    kappa: float = 20.0
    max_iter: int = 50
    tol: float = 1e-11
    py_rounds: int = 300
    py_warmup: int = 20
    c_rounds: int = 2000
    c_warmup: int = 50
    kkt_batch: int = 32
    vm_rounds: int = 3
    vm_kkt_batch: int = 50
    ipopt_rounds: int = 2
    conic_rounds: int = 2
    seed: int = 20240601


QUICK = MinScalingSettings(per_kind=1, py_rounds=3, py_warmup=1, c_rounds=5, c_warmup=1, kkt_batch=2,
                           vm_rounds=1, vm_kkt_batch=2, ipopt_rounds=1, conic_rounds=1)


def _res(r: Any) -> dict[str, Any]:
    return {"alpha": r.alpha, "iterations": r.iterations, "flags": r.flags, "status": r.status,
            "converged": r.converged}


def run_runtime(cases: list[PairCase], st: MinScalingSettings) -> list[dict[str, Any]]:
    """(a) The runtime from Python: reference results and per-call times [ns] per case."""
    from runtime.solver.min_scaling import MinScalingSolver

    solver = MinScalingSolver(max_iter=st.max_iter, tol=st.tol)
    k, pc = st.kappa, time.perf_counter_ns
    base = [solver.polygons(c.va, c.vb, k) for c in cases]
    out = [{"cold": _res(b), "warm": _res(solver.polygons(c.va2, c.vb2, k, warm_start=b)),
            "z": b.z.tolist(), "lam": b.lam, "t_cold_ns": [], "t_warm_ns": []}
           for c, b in zip(cases, base, strict=True)]
    for rnd in range(-st.py_warmup, st.py_rounds):
        for c, b, rec in zip(cases, base, out, strict=True):
            t0 = pc()
            solver.polygons(c.va, c.vb, k)
            t1 = pc()
            solver.polygons(c.va2, c.vb2, k, warm_start=b)
            t2 = pc()
            if rnd >= 0:
                rec["t_cold_ns"].append(t1 - t0)
                rec["t_warm_ns"].append(t2 - t1)
    return out


def _kkt_probes(cases: list[PairCase], runtime: list[dict[str, Any]], st: MinScalingSettings,
                n_max: int) -> tuple[list[list[Any]] | None, str]:
    """Inputs of ``dpcbf_pp_kkt`` at each base pair's solution (built with CasADi), or None and why not."""
    from bench.c_harness import kkt_input_names

    try:
        from bench.casadi_vm import CasadiVmSolver

        vm = CasadiVmSolver(n_max=n_max, max_iter=st.max_iter, tol=st.tol)
    except Exception as exc:  # noqa: BLE001 - the probe is optional (no CasADi on a robot computer)
        return None, f"no KKT probe: {type(exc).__name__}: {exc}"
    want = kkt_input_names()
    probes = []
    for c, r in zip(cases, runtime, strict=True):
        names, vals = vm.kkt_inputs(c.va, c.vb, st.kappa, (r["z"][0], r["z"][1], r["lam"]))
        if names != want:
            return None, f"no KKT probe: codegen/ inputs {names} differ from the generated code's {want}"
        probes.append(vals)
    return probes, "KKT probe at each base pair's solution"


def run_c(cases: list[PairCase], runtime: list[dict[str, Any]], st: MinScalingSettings,
          work_dir: Path, *, kkt: bool = True, name: str = "cases.txt") -> dict[str, Any]:
    """(b) The C harness; the KKT probe point is each base pair's solution (``kkt`` False: no probe)."""
    from runtime.native.library import load_library

    exe, cmd = compile_harness(work_dir)
    path = work_dir / name
    n_max = load_library().n_max
    probes, note = _kkt_probes(cases, runtime, st, n_max) if kkt else (None, "no KKT probe requested")
    write_cases(path, cases, probes, rounds=st.c_rounds, warmup=st.c_warmup, kappa=st.kappa,
                max_iter=st.max_iter, tol=st.tol, n_max=n_max, kkt_batch=st.kkt_batch)
    out = run_harness(exe, path)
    out["compile_command"] = cmd
    out["kkt_probe"] = note
    return out


def run_vm(cases: list[PairCase], runtime: list[dict[str, Any]],
           st: MinScalingSettings) -> list[dict[str, Any]]:
    """(c) The Newton iterations on CasADi SX functions in the VM."""
    from bench.casadi_vm import CasadiVmSolver
    from runtime.native.library import load_library

    vm = CasadiVmSolver(n_max=load_library().n_max, max_iter=st.max_iter, tol=st.tol)
    out = []
    for c, rt in zip(cases, runtime, strict=True):
        rec: dict[str, Any] = {"t_cold_ns": [], "t_warm_ns": []}
        for _ in range(st.vm_rounds):
            t0 = time.perf_counter_ns()
            b = vm.solve(c.va, c.vb, st.kappa)
            t1 = time.perf_counter_ns()
            w = vm.solve(c.va2, c.vb2, st.kappa, warm=(b.z[0], b.z[1], b.lam))
            t2 = time.perf_counter_ns()
            rec["t_cold_ns"].append(t1 - t0)
            rec["t_warm_ns"].append(t2 - t1)
        for key, r in (("cold", b), ("warm", w)):
            rec[key] = {"alpha": r.alpha, "iterations": r.iterations, "evaluations": r.evaluations,
                        "flags": r.flags, "converged": r.converged}
        zl = (rt["z"][0], rt["z"][1], rt["lam"])
        rec["t_kkt_ns"] = 1e9 * vm.kkt_eval_seconds(c.va, c.vb, st.kappa, zl, st.vm_kkt_batch)
        out.append(rec)
    return out


def run_ipopt(cases: list[PairCase], st: MinScalingSettings) -> list[dict[str, Any]]:
    """(d) IPOPT through CasADi nlpsol (one untimed call per N first: nlpsol construction is cached)."""
    from codegen.reference import ipopt_min_scaling

    for n in sorted({c.n for c in cases}):
        c0 = next(c for c in cases if c.n == n)
        ipopt_min_scaling(c0.va, c0.vb, st.kappa)
    out = []
    for c in cases:
        ts = []
        for _ in range(st.ipopt_rounds):
            t0 = time.perf_counter_ns()
            r = ipopt_min_scaling(c.va, c.vb, st.kappa)
            ts.append(time.perf_counter_ns() - t0)
        out.append({"alpha": r.alpha, "success": r.success, "iterations": r.iterations, "t_ns": ts})
    return out


def run_conic(cases: list[PairCase], st: MinScalingSettings,
              solve: Callable[..., Any]) -> list[dict[str, Any]]:
    """(e) One conic solver on every case (one untimed warm-up solve first)."""
    solve(cases[0].va, cases[0].vb, st.kappa)
    out = []
    for c in cases:
        ts = []
        for _ in range(st.conic_rounds):
            t0 = time.perf_counter_ns()
            r = solve(c.va, c.vb, st.kappa)
            ts.append(time.perf_counter_ns() - t0)
        out.append({"alpha": r.alpha, "status": r.status, "success": r.success, "iterations": r.iterations,
                    "solver_time_s": r.solver_time_s, "t_ns": ts})
    return out


def _guard(fn: Callable[[], Any], errors: dict[str, str], name: str) -> Any:
    """Run one method; on failure record ``Type: message`` under ``errors[name]`` and return None."""
    try:
        return fn()
    except Exception as exc:  # noqa: BLE001 - a missing optional solver must not stop the other methods
        errors[name] = f"{type(exc).__name__}: {exc}"
        return None


def _case_record(c: PairCase, i: int, methods: dict[str, Any]) -> dict[str, Any]:
    """Per-case results of every method, without the timing samples."""
    rec: dict[str, Any] = {"index": c.index, "n": c.n, "kind": c.kind}
    for name, recs in methods.items():
        if recs is not None:
            r = (recs["cases"] if name == "c" else recs)[i]
            rec[name] = {k: v for k, v in r.items() if not k.startswith("t_")}
    return rec


def bench_min_scaling(st: MinScalingSettings, work_dir: Path) -> dict[str, Any]:
    """Run every method on the same cases and return the raw records plus the per-N summary."""
    from bench import conic
    from bench.ms_aggregate import summarize

    work_dir.mkdir(parents=True, exist_ok=True)
    cases = make_cases(st.sizes, st.per_kind, st.seed)
    t0 = time.perf_counter()
    runtime = run_runtime(cases, st)  # the reference: its failure is a real error, not an optional one
    errors: dict[str, str] = {}
    methods: dict[str, Any] = {"runtime_py": runtime}
    methods["c"] = _guard(lambda: run_c(cases, runtime, st, work_dir), errors, "c")
    methods["vm"] = _guard(lambda: run_vm(cases, runtime, st), errors, "vm")
    methods["ipopt"] = _guard(lambda: run_ipopt(cases, st), errors, "ipopt")
    methods["clarabel"] = _guard(lambda: run_conic(cases, st, conic.solve_clarabel), errors, "clarabel")
    methods["scs"] = _guard(lambda: run_conic(cases, st, conic.solve_scs), errors, "scs")
    return {
        "settings": asdict(st),
        "cases": [_case_record(c, i, methods) for i, c in enumerate(cases)],
        "errors": errors,
        "wall_time_s": time.perf_counter() - t0,
        **summarize(cases, methods),
    }


HIGH_KAPPA = 1000.0  # issue 9 item 6: the cost of α* at κ = 1000
HIGH_KAPPA_SIZES = (4, 8)


def bench_high_kappa(st: MinScalingSettings, work_dir: Path) -> dict[str, Any]:
    """The runtime at κ = :data:`HIGH_KAPPA` on the N = 4 and 8 pairs of ``st`` (same seed, same pairs as
    the κ = 20 rows): C harness and Python, cold and warm, with gradients; ``by_n`` as in
    :func:`bench_min_scaling` (reference solvers and targets left out)."""
    from bench.ms_aggregate import summarize

    work_dir.mkdir(parents=True, exist_ok=True)
    hs = replace(st, kappa=HIGH_KAPPA, sizes=tuple(n for n in st.sizes if n in HIGH_KAPPA_SIZES))
    cases = make_cases(hs.sizes, hs.per_kind, hs.seed)
    t0 = time.perf_counter()
    runtime = run_runtime(cases, hs)
    errors: dict[str, str] = {}
    c = _guard(lambda: run_c(cases, runtime, hs, work_dir, kkt=False, name="cases_kappa1000.txt"), errors,
               "c")
    by_n = summarize(cases, {"runtime_py": runtime, "c": c})["by_n"]
    return {"settings": asdict(hs), "by_n": by_n, "errors": errors, "wall_time_s": time.perf_counter() - t0}
