"""Symbolic projection and its Jacobians (codegen/projection3d.py; eqs. 33–35, 46), and the generated C."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.config import CodegenConfig  # noqa: E402
from codegen.projection3d import functions  # noqa: E402
from runtime.geometry.rotation import exp_so3, project_points, projection_rotation, skew

CFG = CodegenConfig()


@pytest.fixture(scope="module")
def proj():
    fns = {f.name(): f for f in functions(CFG)}
    assert set(fns) == {"dpcbf_proj_frame", "dpcbf_proj3d"}
    return fns["dpcbf_proj3d"]


def _random_case(rng: np.random.Generator, k: int) -> tuple[np.ndarray, ...]:
    q = rng.normal(size=(k, 3)) * 0.1
    r = rng.normal(size=3)
    rot = exp_so3(rng.normal(size=3) * 2)
    v = rng.normal(size=3) * rng.uniform(0.05, 5.0)
    return q, r, rot, v


def _call(f, q: np.ndarray, r: np.ndarray, rot: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k = q.shape[0]
    qpad = np.zeros((CFG.k_max, 3))
    qpad[:k] = q
    p2, jac = f(qpad.T, r, rot, v)
    return np.array(p2).T[:k], np.array(jac)[: 2 * k]


def test_signature_pads_to_k_max(proj):
    assert proj.size_in(0) == (3, CFG.k_max)
    assert proj.size_out(0) == (2, CFG.k_max)
    assert proj.size_out(1) == (2 * CFG.k_max, 9)


def test_projection_matches_numpy(proj):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q, r, rot, v = _random_case(rng, int(rng.integers(4, CFG.k_max + 1)))
        p2, _ = _call(proj, q, r, rot, v)
        ref = project_points(r + q @ rot.T, projection_rotation(v))
        np.testing.assert_allclose(p2, ref, atol=1e-13)


def test_jacobian_closed_form_position_orientation(proj):
    """∂p'/∂r = P_xyᵀ and ∂p'/∂ω = −P_xyᵀ [R q]× (eq. 46) for every vertex."""
    rng = np.random.default_rng(1)
    for _ in range(100):
        q, r, rot, v = _random_case(rng, 8)
        _, jac = _call(proj, q, r, rot, v)
        basis = projection_rotation(v)[:, :2]
        for k in range(8):
            rows = jac[2 * k: 2 * k + 2]
            np.testing.assert_allclose(rows[:, 0:3], basis.T, atol=1e-13)
            np.testing.assert_allclose(rows[:, 3:6], -basis.T @ skew(rot @ q[k]), atol=1e-13)


def test_jacobian_matches_finite_differences(proj):
    rng = np.random.default_rng(2)
    h = 1e-6
    for trial in range(60):
        q, r, rot, v = _random_case(rng, 6)
        if trial % 3 == 0:  # near both poles, on each branch
            v = np.array([1e-3, -2e-3, 1.0 if trial % 2 else -1.0]) * rng.uniform(0.1, 3.0)
        _, jac = _call(proj, q, r, rot, v)
        fd = np.zeros_like(jac)
        for c in range(9):
            e = np.zeros(3)
            e[c % 3] = h
            if c < 3:
                plus, minus = _call(proj, q, r + e, rot, v)[0], _call(proj, q, r - e, rot, v)[0]
            elif c < 6:  # world-frame rotation perturbation R <- exp([w]x) R
                plus = _call(proj, q, r, exp_so3(e) @ rot, v)[0]
                minus = _call(proj, q, r, exp_so3(-e) @ rot, v)[0]
            else:
                plus, minus = _call(proj, q, r, rot, v + e)[0], _call(proj, q, r, rot, v - e)[0]
            fd[:, c] = ((plus - minus) / (2 * h)).ravel()
        np.testing.assert_allclose(jac, fd, atol=2e-7 * max(1.0, np.abs(jac).max()))


def test_velocity_jacobian_is_scale_free(proj):
    """p' depends on v_rel only through its direction: ∂p'/∂v · v = 0."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, r, rot, v = _random_case(rng, 5)
        _, jac = _call(proj, q, r, rot, v)
        np.testing.assert_allclose(jac[:, 6:9] @ v, 0.0, atol=1e-12)


def test_generated_c_matches_casadi(proj):
    """The compiled ``dpcbf_proj3d`` (when the library is built with it) equals the symbolic function."""
    from runtime.native.library import load_library

    lib = load_library()  # missing/stale code fails loudly: `make test` builds it first
    assert "dpcbf_proj3d" in lib.manifest["functions"], "codegen.projection3d must be in codegen/registry.py"
    fn = lib.function("dpcbf_proj3d")
    rng = np.random.default_rng(4)
    for _ in range(50):
        q, r, rot, v = _random_case(rng, CFG.k_max)
        want = _call(proj, q, r, rot, v)
        got = fn(q.T, r, rot, v)
        np.testing.assert_allclose(got[0], want[0].T, atol=1e-14)
        np.testing.assert_allclose(got[1], want[1], atol=1e-13)
