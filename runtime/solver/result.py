"""Result records of the α* solver (paper problem 8): one solve (:class:`MinScaling`) and a batch.

The status codes and flag bits are those of the one C↔Python contract (``codegen/contract.py``, via the
manifest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from runtime.errors import NotConvergedError
from runtime.native.contract import current

Array = NDArray[np.float64]

_CONTRACT = current()
#: Solver status code → name (0 converged; > 0 not converged, the result still written).
STATUS_NAMES = {0: "converged", **{c: n.lower() for n, c in _CONTRACT.status.items() if c > 0}}
FLAG_WARM, FLAG_COLD_RESTART, FLAG_DUAL_FALLBACK, FLAG_BOUNDARY, FLAG_SEGMENT_RESTART = (
    _CONTRACT.flags[k] for k in ("WARM", "COLD_RESTART", "DUAL_FALLBACK", "BOUNDARY", "SEGMENT_RESTART"))


@dataclass(slots=True)
class MinScaling:
    """Result of one α* solve.

    Attributes
    ----------
    alpha : float
        α* (dimensionless).
    z : (2,) array
        Optimal point z* [m] (common frame).
    lam : float
        Multiplier λ_A* ∈ (0, 1) (λ_B = 1 − λ_A, eq. 10a).
    grad_a, grad_b : arrays or None
        dα*/dθ: (N, 2) per polygon vertex [1/m], or (5,) for an ellipse (c_x, c_y, P11, P12, P22).
        ``None`` if not converged or not requested.
    dz_a, dz_b : arrays or None
        dz*/dθ, (2, N, 2) for polygons, (2, 5) for ellipses, if requested.
    iterations : int
        Newton iterations (all phases).
    converged : bool
        α* is accurate to ``tol``·max(1, α*): either the scaled KKT residual (eqs. 10b–d) met ``tol``, or
        the last Newton step bounds the error of α by ``tol``·max(1, α) and moves z (relative to the pair's
        scale) and λ by at most √tol, so the gradients are accurate to about √tol relative (thin or far
        shapes, whose residual cannot reach ``tol`` in floating point). Anything else is ``False``; see
        ``converged``/``step_converged`` in ``codegen/csrc/min_scaling.c``.
    status : str
        ``converged``, ``max_iter``, ``line_search_failed``, ``non_finite`` or ``workspace``.
    residual : float
        Final scaled KKT residual (above ``tol`` when the Newton-step test established convergence).
    flags : int
        Bits: 1 warm start used, 2 warm start failed and cold restart, 4 dual fallback, 8 boundary λ.
    solve_time : float
        Wall time of the C call [s].
    """

    alpha: float
    z: Array
    lam: float
    grad_a: Array | None
    grad_b: Array | None
    dz_a: Array | None
    dz_b: Array | None
    iterations: int
    converged: bool
    status: str
    residual: float
    flags: int
    solve_time: float

    @property
    def warm_start(self) -> Array:
        """(z_x, z_y, λ) to pass as ``warm_start`` next time."""
        return np.array([self.z[0], self.z[1], self.lam])

    def check(self) -> MinScaling:
        """Return self, or raise :class:`NotConvergedError` with context."""
        if not self.converged:
            raise NotConvergedError(
                "minimum scaling solver did not converge", status=self.status,
                iterations=self.iterations, residual=self.residual, flags=self.flags,
            )
        return self


@dataclass(slots=True)
class MinScalingBatch:
    """Results of :meth:`MinScalingSolver.batch` for n pairs (one C call).

    Attributes
    ----------
    alpha, lam : (n,) arrays
    z : (n, 2) array [m]
    converged : (n,) bool array
    iterations : (n,) int array
    grad_a, grad_b : lists of (N_i, 2) / (M_i, 2) arrays, dα*/d vertices (zeros where not converged)
    solve_time : float
        Wall time of the C call for all pairs [s].
    """

    alpha: Array
    z: Array
    lam: Array
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    grad_a: list[Array]
    grad_b: list[Array]
    solve_time: float
