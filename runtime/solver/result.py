"""Result records of the α* solver (paper problem 8): one solve (:class:`MinScaling`) and a batch.

The status codes and flag bits are those of the one C↔Python contract (``codegen/contract.py``, via the
manifest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runtime.errors import InvalidParameterError, NotConvergedError
from runtime.native.contract import current

Array = NDArray[np.float64]
_LAM_PRED = 1e-9  # a predicted λ stays this far inside (0, 1)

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
    dlam_a, dlam_b : (N, 2) arrays or None
        dλ_A*/dθ per polygon vertex [1/m] (eq. 12), with ``dz`` for two polygons; with ``dz_a``/``dz_b`` they
        give the first-order prediction of :meth:`predicted_warm_start`.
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
        Bits: 1 warm start used, 2 warm start failed and cold restart, 4 dual fallback, 8 boundary λ,
        32 polygons: Newton from the hard-max cold start failed and restarted on the centre segment.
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
    dlam_a: Array | None = None
    dlam_b: Array | None = None

    @property
    def warm_start(self) -> Array:
        """(z_x, z_y, λ) to pass as ``warm_start`` next time."""
        return np.array([self.z[0], self.z[1], self.lam])

    def predicted_warm_start(self, d_verts_a: ArrayLike, d_verts_b: ArrayLike) -> Array:
        """First-order prediction of the solution after the polygons' vertices move by ``d_verts_a``,
        ``d_verts_b`` [m] ((N, 2), (M, 2), the caller's vertex order): (z + dz/dθ·Δθ, λ + dλ/dθ·Δθ) from this
        solve's sensitivities (eq. 12), to pass as ``warm_start`` of the moved pair.

        Its error is second order in the move, so Newton from it needs one step fewer than from
        :attr:`warm_start` (``bench.ms_worst``: ≤ 2 steps for 1 % / 0.01 rad moves). λ is kept in
        [1e-9, 1 − 1e-9] (a warm start must be inside (0, 1)).

        Raises
        ------
        InvalidParameterError
            No sensitivities (solve with ``dz=True``; two polygons only), or a move of the wrong shape or
            not finite (the argument is named).
        """
        if self.dz_a is None or self.dz_b is None or self.dlam_a is None or self.dlam_b is None:
            raise InvalidParameterError("predicted_warm_start needs this solve's sensitivities: solve the "
                                        "two polygons with dz=True", converged=self.converged)
        out = self.warm_start
        for name, d, dz, dl in (("d_verts_a", d_verts_a, self.dz_a, self.dlam_a),
                                ("d_verts_b", d_verts_b, self.dz_b, self.dlam_b)):
            try:
                x = np.asarray(d, dtype=np.float64)
            except (TypeError, ValueError):
                raise InvalidParameterError(f"{name} must be a real (N, 2) array", value=repr(d)) from None
            if x.shape != dl.shape or not np.isfinite(x).all():
                raise InvalidParameterError(f"{name} must be a finite array of shape {dl.shape}",
                                            shape=x.shape)
            out[:2] += dz.reshape(2, -1) @ x.ravel()
            out[2] += float(dl.ravel() @ x.ravel())
        out[2] = min(max(out[2], _LAM_PRED), 1.0 - _LAM_PRED)
        return out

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
