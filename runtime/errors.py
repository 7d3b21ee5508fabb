"""One exception hierarchy for the whole product.

Every error carries a ``context`` dict with the values that explain it, so a caller (or a log) can tell what
was wrong without re-running. Messages say what to do where there is something to do.
"""

from __future__ import annotations

from typing import Any


class DpcbfError(Exception):
    """Base of every error raised by dpcbf.

    Parameters
    ----------
    message
        What went wrong, and where possible which command or argument fixes it.
    **context
        Values that explain the error (shapes, counts, paths, statuses). Kept on ``self.context``.
    """

    def __init__(self, message: str, **context: Any) -> None:
        self.context: dict[str, Any] = context
        if context:
            details = ", ".join(f"{k}={v!r}" for k, v in context.items())
            message = f"{message} [{details}]"
        super().__init__(message)


# --- generated code and build -------------------------------------------------------------------------------
class GeneratedCodeError(DpcbfError):
    """Problems with the generated C code or the compiled library."""


class GeneratedCodeMissing(GeneratedCodeError):
    """The generated sources or the compiled library do not exist."""


class GeneratedCodeStale(GeneratedCodeError):
    """Generated code, library and symbolic sources disagree (hash, CasADi version or signature)."""


class BuildError(GeneratedCodeError):
    """The C compiler failed; the message holds its full output."""


# --- geometry input -----------------------------------------------------------------------------------------
class GeometryError(DpcbfError, ValueError):
    """Invalid shape input."""


class NonFiniteInputError(GeometryError):
    """An input holds NaN or inf."""


class DegeneratePolygonError(GeometryError):
    """Fewer than 3 distinct vertices, duplicate or collinear vertices, or zero area."""


class NonConvexPolygonError(GeometryError):
    """The vertices do not describe a convex polygon."""


class TooManyVerticesError(GeometryError):
    """More vertices than the generated code was built for (N_max at generation time)."""


# --- solvers ------------------------------------------------------------------------------------------------
class SolverError(DpcbfError):
    """A numerical solver did not deliver a usable answer."""


class NotConvergedError(SolverError):
    """An iterative solver stopped without meeting its tolerance."""


class ProjectionError(DpcbfError, ValueError):
    """The directional projection is undefined, e.g. zero relative velocity."""


class QpInfeasibleError(SolverError):
    """The CBF-QP has no solution, even with its documented relaxation."""


class InvalidParameterError(DpcbfError, ValueError):
    """A numeric parameter is out of its valid range (e.g. κ ≤ 0)."""


# --- artifacts: damaged files and robot descriptions (issue 8 item 5, issue 10 item 2) ---------------------
class CorruptArtifactError(GeneratedCodeStale):
    """A generated or built file is damaged: a manifest that is not valid JSON, or a library whose size or
    sha256 differs from the stamp written when it was built (truncated, overwritten, empty)."""


class RobotDescriptionError(DpcbfError):
    """The robot description (URDF) is not installed, or differs from the pinned one the model is built on."""
