"""Symbolic CasADi side of dpcbf: builds the functions that ``python -m codegen`` exports to C.

Never imported by :mod:`runtime`. Each module contributes ``functions(cfg) -> list[casadi.Function]`` whose
names carry the model prefix; :mod:`codegen.emit` writes them, the C↔Python contract of
:mod:`codegen.contract` and a manifest into ``generated/``. The hand-written C drivers in ``csrc/`` are
compiled from there against the generated headers (``dpcbf_model.h`` gives them the model prefix).
"""

from codegen.config import CodegenConfig

__all__ = ["CodegenConfig"]
