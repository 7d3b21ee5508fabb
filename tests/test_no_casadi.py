"""The runtime imports and runs without CasADi: a subprocess where importing casadi raises."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from runtime.native.paths import REPO_ROOT

SCRIPT = textwrap.dedent(
    """
    import sys
    class Block:
        def find_spec(self, name, path=None, target=None):
            if name == "casadi" or name.startswith("casadi."):
                raise ImportError("casadi is blocked in this test")
    sys.meta_path.insert(0, Block())
    try:
        import casadi  # noqa: F401
        raise SystemExit("casadi import was not blocked")
    except ImportError:
        pass

    import numpy as np
    import runtime
    from runtime import min_scaling
    from runtime.native.library import load_library

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    r = min_scaling(sq, sq + [3.0, 0.4], kappa=20.0)
    assert r.converged and np.isfinite(r.alpha) and r.grad_a.shape == (4, 2), r
    f = load_library().function("dpcbf_ee_merit")
    fa, fb = f([0.5, 0.0], [0, 0, 1, 0, 1], [2, 0, 1, 0, 1], 1.0)
    assert abs(fa[0] - 0.25) < 1e-15 and abs(fb[0] - 2.25) < 1e-15
    assert "casadi" not in sys.modules
    print("ALPHA", r.alpha)
    """
)


def test_runtime_runs_without_casadi() -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, cwd=REPO_ROOT
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "ALPHA" in proc.stdout
