"""Load the compiled library through ctypes, after checking it against the manifest (acados-style load step).

``load_library(artifact)`` verifies, in order: the manifest exists and parses; the symbolic sources (in a
source checkout) and the generated files still hash as recorded; the library exists and matches its build
stamp (size and sha256, checked before ``dlopen``: :mod:`runtime.native.stamp`) and was built from this
manifest (hash compiled in); ``casadi_int``/``casadi_real`` sizes match; each function's signature and work
sizes match; every contract struct's layout matches field by field and the drivers' work memory suffices
(:mod:`runtime.native.contract`). Any mismatch raises :class:`GeneratedCodeMissing` or
:class:`GeneratedCodeStale` naming the fixing command. In an installed wheel (no checkout) a missing or
failing library is first compiled from the shipped generated code, with a message on stderr
(:func:`auto_build`).
"""

from __future__ import annotations

import ctypes as C
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from runtime.errors import GeneratedCodeStale
from runtime.native.artifacts import artifact_dir
from runtime.native.contract import Contract, check_library, signatures
from runtime.native.manifest import check_generated_files, check_sources, read_manifest
from runtime.native.paths import build_dir, generated_dir, is_checkout
from runtime.native.signatures import CASADI_INT_TYPES, CASADI_REAL_TYPES
from runtime.native.stamp import FIX, verify_library


class GeneratedFunction:
    """A CasADi-generated function called through ctypes with preallocated buffers.

    ``arg``/``res`` pointer arrays are sized from ``<name>_work`` (sz_arg, sz_res), not from n_in/n_out, and
    ``iw``/``w`` work vectors from sz_iw/sz_w. Inputs and outputs are dense, column-major.
    """

    def __init__(self, cdll: C.CDLL, name: str, sig: dict[str, Any], int_t: type) -> None:
        self.name = name
        self._fn = getattr(cdll, name)
        self._fn.restype = C.c_int
        self._fn.argtypes = [C.c_void_p, C.c_void_p, C.c_void_p, C.c_void_p, C.c_int]
        self._check(cdll, sig, int_t)
        sz_arg, sz_res, sz_iw, sz_w = self.work_sizes
        self.inputs = [np.zeros(i["nrow"] * i["ncol"]) for i in sig["inputs"]]
        self.outputs = [np.zeros(o["nrow"] * o["ncol"]) for o in sig["outputs"]]
        self.in_shapes = [(i["nrow"], i["ncol"]) for i in sig["inputs"]]
        self.out_shapes = [(o["nrow"], o["ncol"]) for o in sig["outputs"]]
        self.in_names = [i["name"] for i in sig["inputs"]]
        self.out_names = [o["name"] for o in sig["outputs"]]
        self._arg = (C.c_void_p * max(sz_arg, 1))()
        self._res = (C.c_void_p * max(sz_res, 1))()
        for k, buf in enumerate(self.inputs):
            self._arg[k] = buf.ctypes.data
        for k, buf in enumerate(self.outputs):
            self._res[k] = buf.ctypes.data
        self._iw = np.zeros(max(sz_iw, 1), dtype=np.dtype(int_t))
        self._w = np.zeros(max(sz_w, 1))
        self._call_args = (
            C.cast(self._arg, C.c_void_p), C.cast(self._res, C.c_void_p),
            self._iw.ctypes.data, self._w.ctypes.data, 0,
        )

    def _check(self, cdll: C.CDLL, sig: dict[str, Any], int_t: type) -> None:
        n_in = getattr(cdll, f"{self.name}_n_in")
        n_out = getattr(cdll, f"{self.name}_n_out")
        n_in.restype = n_out.restype = int_t
        if n_in() != len(sig["inputs"]) or n_out() != len(sig["outputs"]):
            raise GeneratedCodeStale(
                f"{self.name}: input/output count differs from the manifest; run `make build`",
                lib=(n_in(), n_out()), manifest=(len(sig["inputs"]), len(sig["outputs"])),
            )
        work = getattr(cdll, f"{self.name}_work")
        work.restype = C.c_int
        sizes = [int_t() for _ in range(4)]
        work(*[C.byref(s) for s in sizes])
        got = [s.value for s in sizes]
        # The emitted C may need less work memory than the CasADi Function reports, so iw/w come from the
        # library; the pointer-array sizes must agree with the manifest.
        want = [sig["work"][k] for k in ("sz_arg", "sz_res")]
        if got[:2] != want:
            raise GeneratedCodeStale(f"{self.name}: sz_arg/sz_res differ from the manifest; run `make build`",
                                     lib=got[:2], manifest=want)
        self.work_sizes = got
        for kind, ios in (("in", sig["inputs"]), ("out", sig["outputs"])):
            sp_fn = getattr(cdll, f"{self.name}_sparsity_{kind}")
            sp_fn.restype = C.POINTER(int_t)
            sp_fn.argtypes = [int_t]
            for k, io in enumerate(ios):
                sp = sp_fn(k)
                # Compressed sparsity: [nrow, ncol, 1] marks a dense matrix.
                if (sp[0], sp[1], sp[2]) != (io["nrow"], io["ncol"], 1):
                    raise GeneratedCodeStale(
                        f"{self.name}: {kind}put {k} ({io['name']}) sparsity differs from the manifest; "
                        "run `make build`", lib=(sp[0], sp[1], sp[2]), manifest=(io["nrow"], io["ncol"], 1),
                    )

    def call_buffers(self) -> int:
        """Evaluate on the current contents of ``self.inputs`` into ``self.outputs`` (no copies)."""
        # restype is c_int, so ctypes already hands back a Python int; the annotation records that.
        status: int = self._fn(*self._call_args)
        return status

    def __call__(self, *args: Any) -> tuple[np.ndarray, ...]:
        """Evaluate with array-like inputs (dense, column-major); returns copies of the outputs.

        Column vectors come back 1-D; matrices as (nrow, ncol).
        """
        if len(args) != len(self.inputs):
            raise TypeError(f"{self.name} takes {len(self.inputs)} inputs ({self.in_names}), got {len(args)}")
        for k, (buf, a) in enumerate(zip(self.inputs, args, strict=True)):
            arr = np.asarray(a, dtype=float)
            if arr.size != buf.size:
                raise ValueError(
                    f"{self.name}: input {self.in_names[k]} needs {buf.size} values, got {arr.size}"
                )
            buf[:] = arr.reshape(-1, order="F") if arr.ndim == 2 else arr.ravel()
        status = self._fn(*self._call_args)
        if status != 0:
            raise RuntimeError(f"{self.name} returned status {status}")
        out = []
        for buf, (nr, nc) in zip(self.outputs, self.out_shapes, strict=True):
            out.append(buf.copy() if nc == 1 else buf.reshape((nr, nc), order="F").copy())
        return tuple(out)


class Library:
    """The compiled dpcbf library with its manifest."""

    def __init__(self, gen_dir: Path | None = None, lib_path: Path | None = None) -> None:
        self.gen_dir = gen_dir or generated_dir()
        self.manifest = read_manifest(self.gen_dir)
        check_sources(self.manifest)
        check_generated_files(self.manifest, self.gen_dir)
        self.model: str = self.manifest["model"]
        self.path = lib_path or build_dir() / self.manifest["build"]["library"]
        verify_library(self.path, self.manifest)  # before dlopen: a damaged .so can kill the process
        self.cdll = _open(self.path)
        self._bind_drivers()
        built_from = self.driver("manifest_hash")().decode()
        if built_from != self.manifest["hash"]:
            raise GeneratedCodeStale(
                "library was built from other generated code; run `make build`",
                library_hash=built_from[:12], manifest_hash=self.manifest["hash"][:12],
            )
        types = self.manifest["types"]
        self.int_t = CASADI_INT_TYPES[types["casadi_int"]]
        real_t = CASADI_REAL_TYPES[types["casadi_real"]]
        if self.driver("sizeof_casadi_int")() != C.sizeof(self.int_t) or \
                self.driver("sizeof_casadi_real")() != C.sizeof(real_t):
            raise GeneratedCodeStale(
                "casadi_int/casadi_real sizes differ from the manifest; run `make build`"
            )
        self.contract: Contract = check_library(self.manifest, self.driver)  # struct layouts, workspace
        self._functions: dict[str, GeneratedFunction] = {}

    def _bind_drivers(self) -> None:
        self._drivers: dict[str, Any] = {}
        for short, (restype, argtypes) in signatures(self.manifest).items():
            try:
                sym = getattr(self.cdll, f"{self.model}_{short}")
            except AttributeError:
                continue  # optional drivers; driver() raises with a fix if one is asked for
            sym.restype = restype
            sym.argtypes = argtypes
            self._drivers[short] = sym

    def driver(self, short: str) -> Any:
        """A C entry point of the contract (name without model prefix), typed from the manifest."""
        try:
            return self._drivers[short]
        except KeyError:
            raise GeneratedCodeStale(
                f"driver {self.model}_{short} is not in the library; run `make generate && make build`"
            ) from None

    def function(self, name: str) -> GeneratedFunction:
        """A CasADi-generated function by full name (e.g. ``dpcbf_pp_kkt``), with its own buffers."""
        if name not in self.manifest["functions"]:
            raise GeneratedCodeStale(
                f"function {name} is not in the manifest; run `make generate && make build`",
                available=sorted(self.manifest["functions"])[:20],
            )
        return GeneratedFunction(self.cdll, name, self.manifest["functions"][name], self.int_t)

    @property
    def n_max(self) -> int:
        return int(self.manifest["config"]["n_max"])

    @property
    def k_max(self) -> int:
        return int(self.manifest["config"]["k_max"])


def _open(path: Path) -> C.CDLL:
    try:
        return C.CDLL(str(path))
    except OSError as exc:  # e.g. another architecture, or a missing libm: still a typed error
        raise GeneratedCodeStale(f"the dynamic loader rejected the library ({exc}); {FIX}",
                                 path=str(path)) from None


def auto_build() -> bool:
    """Whether a missing or failing library is compiled on first use: in an installed wheel, not in a checkout
    (there ``make build`` is the step; env ``DPCBF_AUTO_BUILD=1``/``0`` overrides)."""
    env = os.environ.get("DPCBF_AUTO_BUILD")
    return env == "1" if env in ("0", "1") else not is_checkout()


@lru_cache(maxsize=8)
def _load(gen_dir: str, build: str) -> Library:
    if auto_build():
        from runtime.native.build import build_if_needed

        build_if_needed(Path(gen_dir), Path(build), announce=True)
    return Library(Path(gen_dir))  # the library path follows from build_dir() (= ``build``) and the manifest


def load_library(artifact: str = "core") -> Library:
    """The checked library of one artifact (``core`` or ``franka``) for the configured folders, loaded and
    checked once per process."""
    return _load(str(artifact_dir(artifact, generated_dir())), str(build_dir()))
