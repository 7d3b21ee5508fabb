"""The one C↔Python contract (codegen/contract.py): unique codes, manifest-built structs checked field by
field at load, one status→error map, hidden internals, and the generated Makefile (builds without Python)."""

from __future__ import annotations

import ctypes as C
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from codegen import contract as spec
from runtime import errors
from runtime.errors import GeneratedCodeStale
from runtime.native.contract import Contract, contract_of
from runtime.native.library import Library
from runtime.native.paths import REPO_ROOT, build_dir
from runtime.solver.min_scaling import MinScalingSolver

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
TRIANGLE = np.array([[3.0, 0.0], [4.0, 0.0], [3.5, 1.0]])


def test_spec_codes_are_unique_and_collisions_are_rejected(monkeypatch: pytest.MonkeyPatch) -> None:
    spec.validate()
    clash = (*spec.STATUSES, spec.Status("DP9D_NONFINITE", -31, "NonFiniteInputError", "x"))
    monkeypatch.setattr(spec, "STATUSES", clash)
    with pytest.raises(ValueError, match="-31 of DP9D_NONFINITE collides with DP2D_NONFINITE"):
        spec.validate()
    monkeypatch.setattr(spec, "STATUSES", (*spec.STATUSES[:-1], spec.Status("X", -14, "GeometryError", "x")))
    with pytest.raises(ValueError, match="collides with SHAPE_A"):  # -14 = SHAPE_A - DEGENERATE
        spec.validate()


def test_flag_bits_are_distinct(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(spec, "FLAGS", (*spec.FLAGS, spec.Flag("OTHER", 4, "bit 4 again")))
    with pytest.raises(ValueError, match="flag bits"):
        spec.validate()


def test_manifest_structs_match_the_compiled_layout(lib: Library) -> None:
    for name, cls in lib.contract.structs.items():
        assert lib.driver(f"{name}_size")() == C.sizeof(cls), name
    # packed results are views of the double buffers the runtime reads (e.g. dp2d_result.grad_a at 12)
    assert lib.contract.offset("dp2d_result", "grad_a") == 12 * 8
    assert C.sizeof(lib.contract.struct("ms_result")) == 7 * 8


def _swapped(section: dict, struct: str, a: str, b: str) -> dict:
    sec = json.loads(json.dumps(section))
    fields = sec["structs"][struct]["fields"]
    i, j = (next(k for k, f in enumerate(fields) if f["name"] == n) for n in (a, b))
    fields[i], fields[j] = fields[j], fields[i]
    fields[i]["offset"], fields[j]["offset"] = fields[j]["offset"], fields[i]["offset"]  # self-consistent
    return sec


def test_manifest_records_each_field_layout(lib: Library) -> None:
    f = {x["name"]: x for x in lib.manifest["contract"]["structs"]["dp2d_args"]["fields"]}
    assert (f["va"]["offset"], f["v_floor"]["offset"], f["na"]["ctype"]) == (0, 48, "int")
    bad = json.loads(json.dumps(lib.manifest))
    fields = bad["contract"]["structs"]["ms_args"]["fields"]
    next(x for x in fields if x["name"] == "kappa")["offset"] += 8  # as if generated under another ABI
    with pytest.raises(GeneratedCodeStale, match="ms_args: field kappa is laid out differently"):
        contract_of(bad)


def test_swapped_struct_field_in_the_manifest_is_caught_at_load(lib: Library, tmp_path: Path) -> None:
    """Two swapped doubles keep the struct's size (the old check passed them); the offsets do not."""
    gen = tmp_path / "generated"
    shutil.copytree(lib.gen_dir, gen)
    man = json.loads((gen / "manifest.json").read_text())
    man["contract"] = _swapped(man["contract"], "dp2d_args", "v_floor", "eps")
    (gen / "manifest.json").write_text(json.dumps(man))
    assert C.sizeof(contract_of(man).struct("dp2d_args")) == C.sizeof(lib.contract.struct("dp2d_args"))
    with pytest.raises(GeneratedCodeStale, match="dp2d_args: v_floor offset") as exc:
        Library(gen, lib.path)
    assert exc.value.context["field"] == "v_floor offset" and exc.value.context["library"] == (48, 8)


@pytest.mark.slow
def test_swapped_struct_field_in_the_compiled_header_is_caught_at_load(lib: Library, tmp_path: Path) -> None:
    """A library compiled from a header whose struct disagrees with the manifest does not load."""
    from runtime.native.build import build
    from runtime.native.manifest import sha256_file

    gen = tmp_path / "generated"
    shutil.copytree(lib.gen_dir, gen)
    h = gen / f"{lib.model}_contract.h"
    text = h.read_text()
    tol = "    double tol; /* scaled KKT tolerance */\n"
    kappa = "    double kappa; /* LogSumExp sharpness of eq. 23 (> 0) */\n"
    assert kappa + tol in text
    h.write_text(text.replace(kappa + tol, tol + kappa, 1))  # ms_args: kappa and tol swapped in C only
    man = json.loads((gen / "manifest.json").read_text())
    man["files"][h.name] = sha256_file(h)
    (gen / "manifest.json").write_text(json.dumps(man))
    path = build(gen, tmp_path / "build")
    with pytest.raises(GeneratedCodeStale, match="ms_args: kappa offset"):
        Library(gen, path)


def test_every_status_maps_to_its_typed_error(lib: Library) -> None:
    c: Contract = lib.contract
    for s in spec.STATUSES:
        if s.code == 0 or s.subcodes:
            continue
        err = c.error(s.code, status=s.code)
        assert type(err) is getattr(errors, s.error), s.name
        assert s.message in str(err)
    for name, code, error, message in spec.SHAPE_CODES:
        err = c.error(c.status["SHAPE_B"] - code, "pair 3, shape B")
        assert type(err) is getattr(errors, error) and str(err) == f"pair 3, shape B: {message}", name
    assert isinstance(c.error(-999), GeneratedCodeStale)
    assert c.status_name(1) == "max_iter" and c.status_name(c.status["SHAPE_A"] - 5) == "shape_a"


def test_internals_are_hidden_and_drivers_exported(lib: Library) -> None:
    for internal in ("prep_polygon", "fold_poly", "shift_poly", "poly_constants"):
        with pytest.raises(AttributeError):
            getattr(lib.cdll, f"{lib.model}_{internal}")
    for d in spec.DRIVERS:
        getattr(lib.cdll, f"{lib.model}_{d.name}")
    getattr(lib.cdll, f"{lib.model}_pp_kkt")  # CasADi-generated functions stay visible


def test_generated_folder_holds_only_generated_files() -> None:
    gen = REPO_ROOT / "generated"
    for p in gen.iterdir():
        if p.suffix in (".c", ".h", "") and p.is_file():
            head = p.read_text()[:400]
            assert "Generated by python -m codegen" in head or "generated by CasADi" in head, p.name
    assert not (gen / "dpcbf_min_scaling.c").exists()


@pytest.mark.slow
def test_generated_makefile_builds_a_loadable_library(lib: Library, tmp_path: Path) -> None:
    """A C consumer builds with `make -C generated` (no Python); the result passes every load check."""
    make = shutil.which("make")
    assert make is not None, "make is required"
    out = tmp_path / "out"
    out.mkdir()
    csrc = REPO_ROOT / "codegen" / "csrc"
    proc = subprocess.run([make, "-C", str(lib.gen_dir), f"OUT={out}", f"CSRC={csrc}"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    built = Library(lib.gen_dir, out / f"lib{lib.model}.so")
    r = MinScalingSolver(library=built).polygons(SQUARE, TRIANGLE)
    ref = MinScalingSolver(library=lib).polygons(SQUARE, TRIANGLE)
    assert r.converged and r.alpha == ref.alpha
    assert build_dir() != out
