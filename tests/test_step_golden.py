"""The CBF-QP's per-step path gives bit-identical inputs and statuses to a saved run (issue 8, bench item).

``tests/data/step_golden.json`` holds, for each shipped Simulation 1 scene (``sims/mobile/*.json``), the
status of every controller step of a closed-loop run through the public API (:func:`sims.mobile.simulate.
simulate`, first :data:`DURATION_S` seconds), the SHA-256 of every step's applied u (float64 bytes) and, to
locate a difference, u of every :data:`EVERY`-th step as exact ``float.hex`` strings. It was written before
the per-step overheads were removed (commit a04afbf), so the fast paths must reproduce the previous path to
the last bit; the run is closed-loop, so any difference in one step shows in the later ones. The file
records the platform it was written on (bit-identity holds for one build of OSQP and NumPy): regenerate it
with ``python -m tests.test_step_golden --write`` from the repository root on a commit known to be right,
never to make a failing change pass.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
import osqp
import pytest

from sims.mobile.scenario import load_scenario
from sims.mobile.simulate import simulate

GOLDEN = Path(__file__).with_name("data") / "step_golden.json"
SCENES = ("paper", "scenario", "headon", "headon_latched")
DURATION_S = 22.0  # paper.json: both status changes of the 60 s run (steps 1951, 2030, 2087) are inside
EVERY = 100


def environment() -> dict[str, str]:
    """What bit-identity depends on beyond the code: the platform and the numeric libraries."""
    return {"machine": platform.machine(), "python": platform.python_version(), "numpy": np.__version__,
            "osqp": osqp.__version__}


def record(scene: str) -> dict[str, Any]:
    """Statuses (run-length encoded: [status, count] pairs), the digest of u and every EVERY-th u (hex)."""
    path = Path(__file__).resolve().parents[1] / "sims" / "mobile" / f"{scene}.json"
    res = simulate(load_scenario(path, duration=DURATION_S), use_cbf=True)
    runs: list[list[Any]] = []
    for s in res.status:
        if runs and runs[-1][0] == s:
            runs[-1][1] += 1
        else:
            runs.append([s, 1])
    u = np.ascontiguousarray(res.u, dtype=np.float64)
    return {"steps": len(res.status), "status": runs, "u_sha256": hashlib.sha256(u.tobytes()).hexdigest(),
            "u": [[float(x).hex() for x in row] for row in u[::EVERY]]}


@pytest.fixture(scope="module")
def golden() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(GOLDEN.read_text())
    return data


@pytest.mark.parametrize("scene", SCENES)
def test_step_path_reproduces_the_saved_run(golden: dict[str, Any], scene: str) -> None:
    got, want = record(scene), golden["scenes"][scene]
    env = f"saved on {golden['environment']}, running on {environment()}"
    assert got["steps"] == want["steps"]
    assert got["status"] == want["status"], env
    first = next((i for i, (a, b) in enumerate(zip(got["u"], want["u"], strict=True)) if a != b), None)
    assert first is None, f"u differs from step {first * EVERY} on ({env})"
    assert got["u_sha256"] == want["u_sha256"], f"u differs in a step between the sampled ones ({env})"


def test_the_saved_run_covers_every_link_it_claims(golden: dict[str, Any]) -> None:
    """The fixture exercises the shortcut and the hard QP on the paper's scene, with status changes."""
    runs = golden["scenes"]["paper"]["status"]
    assert {s for s, _ in runs} >= {"reference_feasible", "optimal"} and len(runs) >= 3


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.test_step_golden --write")
    out = {"environment": environment(), "duration_s": DURATION_S, "every": EVERY,
           "scenes": {s: record(s) for s in SCENES}}
    GOLDEN.write_text(json.dumps(out, indent=1) + "\n")
    print({s: out["scenes"][s]["status"] for s in SCENES})
