"""``python -m bench --out DIR [--quick]``: run every benchmark once, write ``DIR/bench.json`` and
``DIR/bench.md`` and print the Markdown table.

``--quick`` uses tiny repetition counts (smoke test; numbers are not meaningful). A benchmark that raises
does not hide the others: its section records the error and traceback, every other section still runs, the
report is written, and the command then exits with status 1 naming the failed sections.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _hook(run: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """Run one benchmark; an exception is recorded as ``error`` (and fails the command, see ``main``)."""
    try:
        return run()
    except Exception as exc:  # noqa: BLE001 - recorded, reported and turned into exit status 1 by main()
        return {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=8)}


def hook_ms_worst(quick: bool, work_dir: Path) -> dict[str, Any]:
    """Cold α* solves of 10⁴ random pairs at κ 5–3000, C and Python (``bench.ms_worst.bench_worst``)."""
    from bench.ms_worst import QUICK_WORST, WorstSettings, bench_worst

    return _hook(lambda: bench_worst(QUICK_WORST if quick else WorstSettings(), work_dir))


def hook_high_kappa(quick: bool, work_dir: Path) -> dict[str, Any]:
    """α* at κ = 1000, C and Python, cold and warm, N = 4 / 8 (``min_scaling_bench.bench_high_kappa``)."""
    from bench.min_scaling_bench import QUICK, MinScalingSettings, bench_high_kappa

    return _hook(lambda: bench_high_kappa(QUICK if quick else MinScalingSettings(), work_dir))


def hook_cbf2d(quick: bool) -> dict[str, Any]:
    """Per-call time of ``DirectionalProjectionCbf2D.evaluate`` (``bench.cbf_bench.bench_cbf2d``)."""
    from bench.cbf_bench import bench_cbf2d

    return _hook(lambda: bench_cbf2d(*((20, 1) if quick else (1000, 5))))


def hook_cbf3d(quick: bool) -> dict[str, Any]:
    """Per-call time of ``DirectionalProjectionCbf3D.evaluate`` (``bench.cbf_bench.bench_cbf3d``)."""
    from bench.cbf_bench import bench_cbf3d

    return _hook(lambda: bench_cbf3d(*((10, 1) if quick else (300, 5))))


def hook_controller(quick: bool) -> dict[str, Any]:
    """Per-step controller time and wall time of the mobile scenario (``bench.controller_bench``)."""
    from bench.controller_bench import WALL_TARGET_DURATION_S, bench_controller

    return _hook(lambda: bench_controller(0.2 if quick else WALL_TARGET_DURATION_S))


def hook_native_step(quick: bool) -> dict[str, Any]:
    """Controller step, Python path vs one-call C path, side by side (``bench.native_step_bench``)."""
    from bench.native_step_bench import bench_native_step

    return _hook(lambda: bench_native_step(*((0.2, 1) if quick else (60.0, 2))))


def _timer_overhead_ns(n: int = 2000) -> float:
    pc = time.perf_counter_ns
    samples = []
    for _ in range(n):
        t0 = pc()
        samples.append(pc() - t0)
    samples.sort()
    return float(samples[n // 2])


def _meta(quick: bool) -> dict[str, Any]:
    from runtime.native.library import load_library

    lib = load_library()
    try:
        import casadi

        casadi_version = casadi.__version__
    except ImportError:
        casadi_version = None
    import numpy

    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "quick": quick, "python": sys.version.split()[0],
        "numpy": numpy.__version__, "casadi": casadi_version,
        "machine": f"{platform.machine()} {platform.processor() or platform.platform()}, "
                   f"{os.cpu_count()} CPUs",
        "loadavg_before": [round(x, 2) for x in os.getloadavg()],
        "library": str(lib.path), "generated_dir": str(lib.gen_dir), "manifest_hash": lib.manifest["hash"],
        "python_timer_overhead_ns": _timer_overhead_ns(),
        "note": "one run; per-call wall times include one timer read pair each (overheads listed here and "
                "under min_scaling.c_harness.clock_overhead)",
    }


def run(out: Path, quick: bool) -> dict[str, Any]:
    """Every benchmark, in one process; returns the JSON-ready result."""
    from bench.min_scaling_bench import QUICK, MinScalingSettings, bench_min_scaling

    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"meta": _meta(quick)}
    t0 = time.perf_counter()
    res["min_scaling"] = bench_min_scaling(QUICK if quick else MinScalingSettings(), out / "work")
    res["ms_kappa1000"] = hook_high_kappa(quick, out / "work")
    res["ms_worst"] = hook_ms_worst(quick, out / "work")
    res["cbf2d"] = hook_cbf2d(quick)
    res["cbf3d"] = hook_cbf3d(quick)
    res["controller"] = hook_controller(quick)
    res["native_step"] = hook_native_step(quick)
    res["meta"]["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    res["meta"]["wall_time_s"] = time.perf_counter() - t0
    return res


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("out/bench"), help="output folder")
    p.add_argument("--quick", action="store_true", help="tiny repetition counts (smoke test)")
    args = p.parse_args(argv)
    from bench.report import render

    res = run(args.out, args.quick)
    text = json.dumps(_finite_or_null(res), indent=1, allow_nan=False, default=_json_default)
    (args.out / "bench.json").write_text(text + "\n")
    md = render(res)
    (args.out / "bench.md").write_text(md)
    print(md)
    print(f"wrote {args.out / 'bench.json'} and {args.out / 'bench.md'}")
    failed = [name for name, section in res.items() if isinstance(section, dict) and "error" in section]
    if failed:
        for name in failed:
            print(f"benchmark {name} failed: {res[name]['error']}\n{res[name]['traceback']}", file=sys.stderr)
        return 1
    return 0


def _finite_or_null(o: Any) -> Any:
    """The result with NaN/inf floats replaced by None (strict JSON)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite_or_null(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite_or_null(v) for v in o]
    return o


def _json_default(o: Any) -> Any:
    """numpy scalars and paths in the records."""
    if hasattr(o, "item"):
        return o.item()
    return str(o)


if __name__ == "__main__":
    sys.exit(main())
