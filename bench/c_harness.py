"""Compile and run ``bench/c/bench_min_scaling.c`` against the generated C (see that file for the protocol).

The harness is compiled at bench time from the generated sources and the drivers listed in the manifest
(the same files as ``build/libdpcbf.so``) with the manifest's flags minus ``-shared``/``-fPIC`` (an
executable), into the output folder. It honours ``DPCBF_GENERATED_DIR`` like the runtime.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from bench.pairs import PairCase
from runtime.native.drivers import driver_dir, driver_files
from runtime.native.manifest import read_manifest
from runtime.native.paths import generated_dir

HARNESS_SOURCE = Path(__file__).with_name("c") / "bench_min_scaling.c"
MODEL = "dpcbf"  # the harness includes dpcbf_*.h and calls dpcbf_* symbols


class HarnessError(RuntimeError):
    """The C harness could not be built or run (message carries the compiler's / program's output)."""


def compile_harness(out_dir: Path, gen_dir: Path | None = None) -> tuple[Path, list[str]]:
    """Build the harness executable into ``out_dir``; returns (path, compiler command)."""
    gen_dir = gen_dir or generated_dir()
    man = read_manifest(gen_dir)
    if man["model"] != MODEL:
        raise HarnessError(f"the harness is written for model {MODEL!r}, generated code is {man['model']!r}")
    b = man["build"]
    flags = [f for f in b["cflags"] if f not in ("-shared", "-fPIC")]
    exe = out_dir / "bench_min_scaling"
    cmd = [os.environ.get("CC") or b["cc"], *flags, str(HARNESS_SOURCE),
           *[str(gen_dir / s) for s in b["sources"]], *map(str, driver_files(man)),
           "-I", str(gen_dir), "-I", str(driver_dir(man)), "-o", str(exe), *b["libs"]]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise HarnessError(f"compiling the C harness failed:\n{shlex.join(cmd)}\n{proc.stdout}{proc.stderr}")
    return exe, cmd


def _fmt(x: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def write_cases(path: Path, cases: list[PairCase], probes: list[list[np.ndarray]] | None, *, rounds: int,
                warmup: int, kappa: float, max_iter: int, tol: float, n_max: int, kkt_batch: int) -> None:
    """The cases file; ``probes[i]`` = the inputs of ``<model>_pp_kkt`` for case i in argument order, or None
    to skip the KKT probe. A case's own ``kappa`` overrides ``kappa``."""
    n_in = len(probes[0]) if probes else 0
    lines = ["DPCBF_BENCH 3",
             f"{len(cases)} {rounds} {warmup} {kappa!r} {max_iter} {tol!r} {n_max} {kkt_batch} {n_in}"]
    for i, c in enumerate(cases):
        k_i = -1.0 if c.kappa is None else float(c.kappa)  # ≤ 0: the header's κ
        lines += [f"{c.va.shape[0]} {c.vb.shape[0]} {k_i!r}", _fmt(c.va), _fmt(c.vb), _fmt(c.va2),
                  _fmt(c.vb2)]
        for x in probes[i] if probes else []:
            lines.append(f"{x.size} {_fmt(x)}")
    path.write_text("\n".join(lines) + "\n")


def kkt_input_names(gen_dir: Path | None = None) -> list[str]:
    """Input names of ``<model>_pp_kkt`` in the generated code the harness is built from."""
    man = read_manifest(gen_dir or generated_dir())
    return [i["name"] for i in man["functions"][f"{MODEL}_pp_kkt"]["inputs"]]


def run_harness(exe: Path, cases_file: Path, timeout_s: float = 600.0) -> dict[str, Any]:
    """Run the harness and parse its JSON output."""
    proc = subprocess.run([str(exe), str(cases_file)], capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode != 0:
        raise HarnessError(f"C harness exited with {proc.returncode}:\n{proc.stderr}")
    return json.loads(proc.stdout)
