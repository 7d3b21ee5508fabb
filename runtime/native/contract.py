"""The C↔Python contract as the runtime sees it: built from the manifest's ``contract`` section, which
``python -m codegen`` writes from ``codegen/contract.py`` (the one spec of driver structs, status codes and
flag bits).

* :meth:`Contract.struct` gives ctypes ``Structure`` classes built from the manifest's field tables;
  :meth:`Contract.check_layout` compares every field's offset and size, and every struct's size, with what the
  compiled library reports (``<model>_contract_layout``) and raises :class:`GeneratedCodeStale` naming the
  first field that differs: two swapped doubles no longer pass.
* :meth:`Contract.error` is the one place that turns a driver's status code into a typed error.
* :func:`signatures` types the drivers from the manifest (ctypes argument and return types).
"""

from __future__ import annotations

import ctypes as C
from collections.abc import Callable
from functools import lru_cache
from typing import Any

from runtime import errors
from runtime.errors import DpcbfError, GeneratedCodeStale

SCALAR_CTYPES: dict[str, Any] = {"double": C.c_double, "int": C.c_int, "long long": C.c_longlong}


class _Probe(C.Structure):
    _fields_ = [("x", C.c_int)]


_CFIELD = type(_Probe.x)  # ctypes' field descriptor (offset, size)


def _ctype(t: str, *, restype: bool = False) -> Any:
    """ctypes type of a contract C type: scalars as themselves, pointers as addresses."""
    if restype and t == "const char *":
        return C.c_char_p
    if t.endswith("*"):
        return C.c_void_p
    return SCALAR_CTYPES[t]


def _field_ctype(f: dict[str, Any]) -> Any:
    t = _ctype(f["ctype"])
    return t * f["count"] if f["count"] > 1 else t


class Contract:
    """Structs, status codes and flags of one manifest (see the module docstring)."""

    def __init__(self, section: dict[str, Any]) -> None:
        self.section = section
        self.structs: dict[str, type[C.Structure]] = {
            name: type(f"{name}_t", (C.Structure,), {
                "_fields_": [(f["name"], _field_ctype(f)) for f in spec["fields"]],
                "__doc__": spec["doc"],
            })
            for name, spec in section["structs"].items()
        }
        for name, spec in section["structs"].items():  # the runtime's ABI is the generator's
            cls = self.structs[name]
            for f in spec["fields"]:
                d = getattr(cls, f["name"])
                if (d.offset, d.size) != (f["offset"], f["size"]):
                    raise GeneratedCodeStale(
                        f"struct {name}: field {f['name']} is laid out differently here than where the code "
                        "was generated; run `make generate && make build` on this machine",
                        here=(d.offset, d.size), manifest=(f["offset"], f["size"]))
        self.status: dict[str, int] = {s["name"]: s["code"] for s in section["statuses"]}
        self.flags: dict[str, int] = dict(section["flags"])
        self._by_code = {s["code"]: s for s in section["statuses"] if not s["subcodes"]}
        self._ranges = [s for s in section["statuses"] if s["subcodes"]]
        self._shapes = {s["code"]: s for s in section["shape_codes"]}

    def struct(self, name: str) -> type[C.Structure]:
        """The ctypes class of contract struct ``name`` (e.g. ``dp2d_args``)."""
        try:
            return self.structs[name]
        except KeyError:
            raise GeneratedCodeStale(f"struct {name} is not in the manifest's contract; run "
                                     "`make generate && make build`", available=sorted(self.structs),
                                     ) from None

    def offset(self, struct: str, field: str) -> int:
        """Byte offset of a field (as checked against the library at load)."""
        return int(getattr(self.struct(struct), field).offset)

    def check_layout(self, report: Callable[..., Any]) -> None:
        """Every struct's size and every field's (offset, size), by name, equal what the compiled library
        reports (``report(i, &offset, &size)`` -> name of entry i, NULL past the end); every field of the
        manifest is reported."""
        off, size = C.c_longlong(), C.c_longlong()
        seen: set[str] = set()
        i = 0
        while (raw := report(i, C.byref(off), C.byref(size))) is not None:
            key = raw.decode()
            struct, _, field = key.partition(".")
            if struct not in self.structs:
                raise GeneratedCodeStale(f"the library has struct {struct}, the manifest does not; "
                                         "run `make generate && make build`", struct=struct)
            cls = self.structs[struct]
            if field:
                d = getattr(cls, field, None)
                want = (d.offset, d.size) if isinstance(d, _CFIELD) else None
                what = f"{field} offset" if want is None or want[0] != off.value else f"{field} size"
            else:
                want, what = (0, C.sizeof(cls)), "sizeof"
            if want != (off.value, size.value):
                raise GeneratedCodeStale(
                    f"struct {struct}: {what} differs between the library and the manifest; "
                    "run `make generate && make build`",
                    struct=struct, field=what, library=(off.value, size.value), manifest=want)
            seen.add(key)
            i += 1
        expected = set(self.section["structs"]) | {
            f"{n}.{f['name']}" for n, spec in self.section["structs"].items() for f in spec["fields"]}
        if missing := sorted(expected - seen):
            raise GeneratedCodeStale("the library lacks contract entries the manifest has; run `make build`",
                                     missing=missing[:10])

    def status_name(self, code: int) -> str:
        """The enum name of a status code in lower case (``max_iter``; ``shape_a`` for the whole range), or
        ``str(code)`` for an unknown one."""
        if code in self._by_code:
            return str(self._by_code[code]["name"]).lower()
        for r in self._ranges:
            if r["code"] - code in self._shapes:
                return str(r["name"]).lower()
        return str(code)

    def error(self, code: int, where: str | None = None, **context: Any) -> DpcbfError:
        """The typed error for a nonzero status code, with the spec's message (``where`` prefixes shape
        errors, e.g. ``"pair 2, shape B"``); an unknown code gives :class:`GeneratedCodeStale`."""
        s = self._by_code.get(code)
        if s is not None and s["error"]:
            cls = getattr(errors, s["error"])
            return cls(s["message"], **context)  # type: ignore[no-any-return]
        for r in self._ranges:
            shape = self._shapes.get(r["code"] - code)
            if shape is not None:
                cls = getattr(errors, shape["error"])
                return cls(f"{where or r['message']}: {shape['message']}", **context)  # type: ignore[no-any-return]
        return GeneratedCodeStale(f"unknown status code {code} from the library; run `make generate && make "
                                  "build`", status=code, **context)


@lru_cache(maxsize=8)
def _cached(key: str, section_json: str) -> Contract:
    import json

    return Contract(json.loads(section_json))


def contract_of(manifest: dict[str, Any]) -> Contract:
    """The contract of a manifest (one instance, so one set of Structure classes, per manifest hash)."""
    import json

    if "contract" not in manifest:
        raise GeneratedCodeStale("the manifest has no contract section; run `make generate && make build`")
    return _cached(manifest["hash"], json.dumps(manifest["contract"], sort_keys=True))


def current() -> Contract:
    """The contract of the configured ``generated/`` folder (no library needed: for tables and benchmarks).

    The manifest is read and parsed once per version of the file (path, mtime, size), not on every call:
    several modules and the error paths ask for it.
    """
    from runtime.native.manifest import MANIFEST, read_manifest
    from runtime.native.paths import generated_dir

    gen = generated_dir()
    try:
        st = (gen / MANIFEST).stat()
    except OSError:
        return contract_of(read_manifest(gen))  # raises the typed error naming the fix
    return _current(str(gen), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=8)
def _current(gen: str, mtime_ns: int, size: int) -> Contract:
    from pathlib import Path

    from runtime.native.manifest import read_manifest

    return contract_of(read_manifest(Path(gen)))


def signatures(manifest: dict[str, Any]) -> dict[str, tuple[Any, list[Any]]]:
    """Driver name (without the model prefix) -> (restype, argtypes) from the manifest."""
    drivers = contract_of(manifest).section["drivers"]
    return {name: (_ctype(d["restype"], restype=True), [_ctype(t) for _, t in d["args"]])
            for name, d in drivers.items()}


def check_library(manifest: dict[str, Any], driver: Callable[[str], Any]) -> Contract:
    """Load-time checks of a library against its manifest's contract: the layout table, then the one
    workspace check of the drivers (instead of one per call). Returns the contract."""
    c = contract_of(manifest)
    if not c.structs:  # an artifact without drivers (a robot model): nothing to lay out or size
        return c
    c.check_layout(driver("contract_layout"))
    status = driver("workspace_check")()
    if status != 0:
        raise c.error(status)
    return c
