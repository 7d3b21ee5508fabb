"""The one native-binding helper of the barriers: bind a driver's struct (layout-checked), call, map errors.

The struct classes and the status table live in :mod:`runtime.barriers.abi`; this module only connects them
to a loaded :class:`runtime.native.library.Library`.
"""

from __future__ import annotations

import ctypes as C
from typing import Any, Generic, TypeVar

from runtime.barriers.abi import driver_error
from runtime.errors import GeneratedCodeStale

S = TypeVar("S", bound=C.Structure)


class NativeDriver(Generic[S]):
    """``<model>_<name>_call(const args*)`` of the library with its argument struct preallocated.

    Parameters
    ----------
    lib
        The loaded library (``lib.driver(short)`` gives typed C functions).
    name : {"dp2d", "dp3d"}
        Driver name.
    struct_type
        The ctypes class from :mod:`runtime.barriers.abi` (built from the manifest's contract).

    Raises
    ------
    GeneratedCodeStale
        The library lacks the driver, or was generated from another contract than ``struct_type``.
    """

    def __init__(self, lib: Any, name: str, struct_type: type[S]) -> None:
        self.name = name
        self._fn = lib.driver(f"{name}_call")  # typed from the manifest; GeneratedCodeStale if absent
        if lib.contract.struct(f"{name}_args") is not struct_type:  # the library's layout was checked at load
            raise GeneratedCodeStale(
                f"{name}_args of runtime/barriers/abi.py is not the struct of the loaded library's manifest;"
                " run `make generate && make build`",
                library=str(getattr(lib, "path", "?")),
            )
        self.args: S = struct_type()
        self._ptr = C.addressof(self.args)

    def call(self) -> int:
        """Run the driver on ``self.args`` (the caller holds the barrier's lock); returns the raw status."""
        return int(self._fn(self._ptr))

    def bound_call(self) -> tuple[Any, int]:
        """(the typed ctypes function, the struct's address) for per-step callers: ``fn(ptr)`` is
        :meth:`call` without the method and conversion layers (the restype is ``c_int``)."""
        return self._fn, self._ptr

    def error(self, status: int, **context: Any) -> Exception:
        """The typed error for a nonzero status (:func:`runtime.barriers.abi.driver_error`)."""
        return driver_error(self.name, status, context)
