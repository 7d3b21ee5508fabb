"""Every public entry point of the runtime with representative bad inputs, and the typed error each raises
(issue 10, "Also").

The one list behind two things: tests/test_bad_inputs.py runs every case and requires exactly that
:class:`~runtime.errors.DpcbfError` subclass with the named substring in its message, and docs/errors.md is
rendered from it by :func:`markdown` (``python -m tests.bad_inputs --markdown > docs/errors.md``; a test
checks the committed file is current). The cases live in tests/bad_inputs_{solver,barriers,control}.py.
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # as conftest does: `python -m tests.bad_inputs` works too

from bad_input_kit import Case  # noqa: E402
from bad_inputs_barriers import barrier_cases  # noqa: E402
from bad_inputs_control import control_cases  # noqa: E402
from bad_inputs_solver import geometry_cases, solver_cases  # noqa: E402

from runtime import errors as E  # noqa: E402

CASES: list[Case] = [*solver_cases(), *barrier_cases(), *geometry_cases(), *control_cases()]

_INTRO = """\
# Errors: every bad input and the error it raises

<!-- Generated from tests/bad_inputs.py: `python -m tests.bad_inputs --markdown > docs/errors.md`.
     Do not edit; tests/test_bad_inputs.py checks that this file is current. -->

Every invalid argument of the runtime's public API raises a subclass of `runtime.errors.DpcbfError` whose
message names the argument and what was wrong, and whose `context` dict holds the offending values: never a
NaN, a hang, a bare `ValueError`/`TypeError`/`IndexError`, or a silent wrong answer. Each row below is a test
case of tests/test_bad_inputs.py; the fuzz test tests/test_fuzz_inputs.py checks the same contract on random
and hostile inputs not listed here.

## Exception hierarchy (runtime/errors.py)
"""


def hierarchy() -> list[str]:
    """The exception tree of runtime/errors.py: one bullet per class, its docstring's first paragraph."""
    order = list(vars(E))
    lines: list[str] = []

    def walk(cls: type, depth: int) -> None:
        extra = [b.__name__ for b in cls.__bases__ if not issubclass(b, E.DpcbfError) and b is not Exception]
        also = f" (also a `{'`, `'.join(extra)}`)" if extra else ""
        first = " ".join((inspect.getdoc(cls) or "").split("\n\n")[0].split())
        lines.append(f"{'  ' * depth}- `{cls.__name__}`{also}: {first}")
        for sub in sorted((s for s in cls.__subclasses__() if s.__module__ == E.__name__),
                          key=lambda s: order.index(s.__name__)):
            walk(sub, depth + 1)

    walk(E.DpcbfError, 0)
    return lines


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown() -> str:
    """docs/errors.md: the hierarchy, then one table row per case (grouped by entry point, in list order)."""
    out = [_INTRO, *hierarchy(), "", "## Bad inputs by entry point", "",
           "The last column is a substring the message is tested to contain.", "",
           "| Entry point | Bad input | Raises | Message contains |", "|---|---|---|---|"]
    out += [f"| `{c.entry}` | {_cell(c.bad)} | `{c.error.__name__}` | {_cell(c.match)} |" for c in CASES]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    if sys.argv[1:] != ["--markdown"]:
        sys.exit("usage: python -m tests.bad_inputs --markdown > docs/errors.md")
    sys.stdout.write(markdown())
