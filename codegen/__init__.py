"""Symbolic CasADi side of dpcbf: builds the functions that ``python -m codegen`` exports to C.

Never imported by :mod:`runtime`. Each module contributes ``functions(cfg) -> list[casadi.Function]`` whose
names carry the model prefix; :mod:`codegen.emit` writes them, the hand-written C drivers in ``csrc/`` and a
manifest into ``generated/``.
"""

from codegen.config import CodegenConfig

__all__ = ["CodegenConfig"]
