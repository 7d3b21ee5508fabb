"""Generation-time options. Everything here goes into the manifest hash."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class CodegenConfig:
    """Options fixed when C code is generated.

    Attributes
    ----------
    model : str
        Prefix of every emitted symbol and file (acados-style), e.g. ``dpcbf_pp_kkt``.
    n_max : int
        Largest polygon vertex count one compiled artifact serves (3 … n_max at run time).
    k_max : int
        Largest polyhedron vertex count for the 3D projection functions.
    casadi_int : str
        C type of ``casadi_int`` in the emitted code; the runtime pins its ctypes type from the manifest.
    cflags : tuple[str, ...]
        Compiler flags used by ``make build`` (recorded in the manifest).
    """

    model: str = "dpcbf"
    n_max: int = 8
    k_max: int = 16
    casadi_int: str = "long long int"
    casadi_real: str = "double"
    cflags: tuple[str, ...] = (
        "-O3", "-fPIC", "-shared", "-std=c99", "-Wall", "-Wno-unused-variable", "-fvisibility=hidden",
        "-DGCC_HASCLASSVISIBILITY",  # CasADi's CASADI_SYMBOL_EXPORT: generated functions stay visible
    )

    def name(self, suffix: str) -> str:
        """Model-prefixed symbol name."""
        return f"{self.model}_{suffix}"

    def as_dict(self) -> dict:
        d = asdict(self)
        d["cflags"] = list(self.cflags)
        return d
