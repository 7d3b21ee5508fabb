"""Parity of every generated function of every artifact, called through the runtime (ctypes), with the CasADi
function it came from and with ``casadi.external`` on the same library (1e-12 relative)."""

from __future__ import annotations

import zlib

import casadi as cs
import numpy as np
import pytest
from shapes import random_convex_polygon

from codegen.config import CodegenConfig
from codegen.registry import ARTIFACTS, all_functions, artifact_config
from runtime.native.library import load_library

CFG = CodegenConfig()
BY_ARTIFACT = {a: {f.name(): f for f in all_functions(artifact_config(CFG, spec), spec)}
               for a, spec in ARTIFACTS.items()}
FUNCS = {name: f for funcs in BY_ARTIFACT.values() for name, f in funcs.items()}
ARTIFACT_OF = {name: a for a, funcs in BY_ARTIFACT.items() for name in funcs}


def _inputs(f: cs.Function, rng: np.random.Generator) -> list[np.ndarray]:
    """Meaningful inputs by name: padded polygons with their masks, ellipses, κ; uniform otherwise."""
    vals: list[np.ndarray] = []
    polys: dict[str, int] = {}
    for i in range(f.n_in()):
        name, n = f.name_in(i), f.numel_in(i)
        tag = name[-1]
        if name.startswith("theta") and n == 2 * CFG.n_max:
            k = int(rng.integers(3, CFG.n_max + 1))
            v = random_convex_polygon(rng, k, float(rng.uniform(0.5, 2))) + rng.uniform(-3, 3, 2)
            v = np.vstack([v, np.repeat(v[-1:], CFG.n_max - k, axis=0)])
            polys[tag] = k
            vals.append(v.ravel())
        elif name.startswith("theta") and n == 5:
            vals.append(np.array([*rng.uniform(-3, 3, 2), 1.5, 0.2, 0.8]))
        elif name.startswith("aux") and n == CFG.n_max and tag in polys:
            k = polys[tag]
            vals.append(np.array([1.0 if (q < k - 1 or q == CFG.n_max - 1) else 0.0 for q in range(n)]))
        elif name == "kappa":
            vals.append(np.array([20.0]))
        elif name == "lam":
            vals.append(np.array([0.37]))
        else:
            vals.append(rng.uniform(-1, 1, n))
    return vals


def _reshape(f: cs.Function, i: int, v: np.ndarray) -> np.ndarray:
    return v.reshape(f.size1_in(i), f.size2_in(i), order="F")


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_generated_matches_casadi(name: str) -> None:
    f = FUNCS[name]
    lib = load_library(ARTIFACT_OF[name])
    gen = lib.function(name)
    ext = cs.external(name, str(lib.path))
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # str hash() is salted per process: not a seed
    n_finite = 0
    for _ in range(5):
        x = _inputs(f, rng)
        ref = f(*[_reshape(f, i, v) for i, v in enumerate(x)])
        ref = ref if isinstance(ref, (list, tuple)) else [ref]
        got = gen(*[_reshape(f, i, v) for i, v in enumerate(x)])
        via_ext = ext(*[_reshape(f, i, v) for i, v in enumerate(x)])
        via_ext = via_ext if isinstance(via_ext, (list, tuple)) else [via_ext]
        for k, (r, g, e) in enumerate(zip(ref, got, via_ext, strict=True)):
            r = np.array(r, dtype=float).reshape(g.shape, order="F") if g.ndim == 2 else np.array(r).ravel()
            e = np.array(e, dtype=float).reshape(r.shape)
            scale = max(1.0, float(np.max(np.abs(r[np.isfinite(r)]), initial=0.0)))
            np.testing.assert_allclose(g, r, rtol=1e-12, atol=1e-12 * scale, err_msg=f"{name} out {k}")
            np.testing.assert_allclose(e, r, rtol=1e-12, atol=1e-12 * scale, err_msg=f"{name} out {k} ext")
            n_finite += int(np.count_nonzero(np.isfinite(r)))  # e.g. wpoly_prep: ln 0 = −inf on padding edges
    assert n_finite > 0, f"{name}: no finite output entries, parity check would be vacuous"


@pytest.mark.parametrize("artifact", sorted(ARTIFACTS))
def test_every_function_in_manifest(artifact: str) -> None:
    lib = load_library(artifact)
    assert lib.manifest["artifact"] == artifact and lib.model == ARTIFACTS[artifact].model
    assert set(lib.manifest["functions"]) == set(BY_ARTIFACT[artifact])
    for name, f in BY_ARTIFACT[artifact].items():
        sig = lib.manifest["functions"][name]
        assert [i["name"] for i in sig["inputs"]] == [f.name_in(i) for i in range(f.n_in())]


def test_casadi_int_pinned(lib) -> None:
    import ctypes

    assert lib.manifest["types"]["casadi_int"] == CFG.casadi_int
    assert lib.driver("sizeof_casadi_int")() == ctypes.sizeof(lib.int_t) == 8


def test_wrong_input_size_is_an_error(lib) -> None:
    f = lib.function("dpcbf_ee_merit")
    with pytest.raises(ValueError, match="needs 2 values"):
        f([0.0], [0, 0, 1, 0, 1], [2, 0, 1, 0, 1], 1.0)
