"""Projection frame ᵂR_P(v) (eq. 34 and the flipped branch replacing eq. 35): NumPy and CasADi versions."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from runtime.errors import NonFiniteInputError, ProjectionError
from runtime.geometry.rotation import (
    BRANCH_SWITCH,
    exp_so3,
    project_points,
    projection_rotation,
    rotation_from_unit,
    skew,
    unit_direction,
)


def _directions(n: int, seed: int = 0) -> np.ndarray:
    """n random unit vectors plus the poles, near-poles and both sides of the branch switch."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    eps = 1e-12
    special = [
        (0, 0, 1), (0, 0, -1), (eps, 0, -1), (0, eps, -1), (eps, -eps, 1), (1, 0, 0), (0, 1, 0), (-1, 0, 0),
    ]
    for c in (BRANCH_SWITCH - 1e-12, BRANCH_SWITCH, BRANCH_SWITCH + 1e-12):
        s = np.sqrt(1 - c * c)
        special += [(s, 0, c), (0, s, c), (s / np.sqrt(2), -s / np.sqrt(2), c)]
    v = np.vstack([v, np.array(special, dtype=float)])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _check_frames(dirs: np.ndarray, frames: np.ndarray) -> None:
    eye = np.broadcast_to(np.eye(3), frames.shape)
    np.testing.assert_allclose(np.einsum("nji,njk->nik", frames, frames), eye, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(frames), 1.0, atol=1e-14)
    np.testing.assert_allclose(frames[:, :, 2], dirs, atol=1e-15)


def test_numpy_frame_is_rotation_with_third_column_v():
    dirs = _directions(10_000)
    frames = np.array([rotation_from_unit(u) for u in dirs])
    _check_frames(dirs, frames)


def test_both_branches_used_and_south_pole_is_flip():
    dirs = _directions(2000, seed=1)
    assert np.any(dirs[:, 2] < BRANCH_SWITCH) and np.any(dirs[:, 2] >= BRANCH_SWITCH)
    # At v = (0, 0, −1) the flipped branch is D = diag(1, −1, −1) itself (eq. 35 as printed is not).
    np.testing.assert_array_equal(rotation_from_unit(np.array([0.0, 0.0, -1.0])), np.diag([1.0, -1.0, -1.0]))
    np.testing.assert_array_equal(rotation_from_unit(np.array([0.0, 0.0, 1.0])), np.eye(3))


def test_symbolic_frame_matches_numpy_and_has_bounded_derivative():
    import casadi as cs

    from codegen.config import CodegenConfig
    from codegen.projection3d import functions

    frame = {f.name(): f for f in functions(CodegenConfig())}["dpcbf_proj_frame"]
    dirs = _directions(10_000, seed=2)
    scaled = dirs * np.random.default_rng(3).uniform(0.01, 100.0, size=(dirs.shape[0], 1))  # not unit
    out = np.array(frame.map(dirs.shape[0])(scaled.T))  # (3, 3N): frames side by side
    frames = out.reshape(3, -1, 3).transpose(1, 0, 2)
    _check_frames(dirs, frames)
    # Away from the switch both versions take the same branch (at it, rounding may pick either; both valid).
    same = np.abs(dirs[:, 2] - BRANCH_SWITCH) > 1e-9
    ref = np.array([rotation_from_unit(u) for u in dirs[same]])
    np.testing.assert_allclose(frames[same], ref, atol=1e-14)
    # The clamped denominators keep the unused branch finite, so derivatives are finite everywhere.
    v = cs.SX.sym("v", 3)
    jac = cs.Function("j", [v], [cs.jacobian(frame(v), v)])
    for u in dirs[-17:]:
        j = np.array(jac(u))
        assert np.all(np.isfinite(j)) and np.abs(j).max() < 10.0


def test_projection_rotation_normalises_and_projects():
    v = np.array([0.3, -4.0, 2.0])
    rot = projection_rotation(v)
    np.testing.assert_allclose(rot[:, 2], v / np.linalg.norm(v), atol=1e-15)
    p = np.random.default_rng(4).normal(size=(5, 3))
    # Points differing only along v project to the same plane point.
    np.testing.assert_allclose(project_points(p + 0.7 * v, rot), project_points(p, rot), atol=1e-14)
    np.testing.assert_allclose(project_points(p, rot), (rot.T @ p.T).T[:, :2], atol=1e-15)


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([1e-9, 0.0, 0.0])])
def test_unit_direction_rejects_small_speed(bad):
    with pytest.raises(ProjectionError) as info:
        unit_direction(bad, floor=1e-6)
    assert info.value.context["floor"] == 1e-6
    with pytest.raises(ProjectionError):
        projection_rotation(np.zeros(3))


def test_unit_direction_rejects_nan():
    with pytest.raises(NonFiniteInputError):
        unit_direction(np.array([np.nan, 1.0, 0.0]))


def test_exp_so3_is_rotation_and_matches_first_order():
    rng = np.random.default_rng(5)
    for w in rng.normal(size=(50, 3)):
        r = exp_so3(w)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(r @ w, w, atol=1e-14)  # rotation axis is fixed
    w = rng.normal(size=3) * 1e-5
    np.testing.assert_allclose(exp_so3(w), np.eye(3) + skew(w), atol=1e-9)
    x = rng.normal(size=3)
    np.testing.assert_allclose(skew(w) @ x, np.cross(w, x), atol=1e-18)


def test_runtime_3d_modules_import_neither_casadi_nor_coal():
    """coal is loaded only when a 3D barrier is built, with a clear error if absent; casadi never."""
    code = (
        "import sys\n"
        "import runtime.barriers.cbf3d, runtime.geometry.distance3d, runtime.geometry.polytope\n"
        "import runtime.geometry.hull, runtime.geometry.rotation\n"
        "assert 'casadi' not in sys.modules and 'coal' not in sys.modules, sorted(sys.modules)\n"
        "sys.modules['coal'] = None  # as if not installed\n"
        "from runtime.geometry.distance3d import PairDistance\n"
        "from runtime.geometry.polytope import ConvexPolytope\n"
        "try:\n"
        "    PairDistance(ConvexPolytope.box(1, 1, 1), ConvexPolytope.box(1, 1, 1))\n"
        "except ImportError as exc:\n"
        "    assert 'pip install coal' in str(exc), exc\n"
        "else:\n"
        "    raise AssertionError('no ImportError')\n"
    )
    repo = Path(__file__).resolve().parent.parent
    env = dict(os.environ, PYTHONPATH=str(repo))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=repo)
    assert proc.returncode == 0, proc.stderr
