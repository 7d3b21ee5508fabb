"""Table-driven typed-error test of every public entry point (issue 10, "Also"): each case of
tests/bad_inputs.py raises exactly its DpcbfError subclass, with the argument named in the message, and
docs/errors.md is the table generated from the same list."""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_kit import Case, Fixtures
from bad_inputs import CASES, markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "errors.md"


@pytest.fixture(scope="module")
def fx() -> Fixtures:
    return Fixtures()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_raises_its_typed_error(case: Case, fx: Fixtures) -> None:
    with pytest.raises(Exception) as info:  # noqa: B017 - the class is checked exactly below
        case.call(fx)
    assert type(info.value) is case.error, f"{case.id}: {type(info.value).__name__}: {info.value}"
    assert case.match in str(info.value), f"{case.id}: message lacks {case.match!r}: {info.value}"


def test_cases_are_distinct_and_cover_every_entry_point() -> None:
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
    entries = {c.entry for c in CASES}
    for e in (
        "min_scaling",
        "MinScalingSolver()",
        "MinScalingSolver.batch",
        "MinScalingSolver.polygon_ellipse",
        "MinScalingSolver.kkt_sensitivity",
        "DirectionalProjectionCbf",
        "DirectionalProjectionCbf2D",
        "DirectionalProjectionCbf2D.evaluate",
        "DirectionalProjectionCbf3D",
        "DirectionalProjectionCbf3D.evaluate",
        "LatchedBarrier",
        "Alpha0Schedule",
        "ConvexPolytope.from_points",
        "ConvexPolytope.box",
        "CbfQpController()",
        "CbfQpController.solve",
        "CbfQpController.step",
        "CbfQpController.build_problem",
        "load_library",
    ):
        assert e in entries, e


def test_docs_errors_md_is_generated_from_the_cases() -> None:
    assert DOC.read_text() == markdown(), "regenerate: python -m tests.bad_inputs --markdown > docs/errors.md"
