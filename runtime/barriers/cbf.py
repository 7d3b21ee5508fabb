"""One entry point for the directional projection CBF in 2D and 3D (paper section V).

``DirectionalProjectionCbf(shape_a, shape_b, kappa=…, tau=…, delta=…)`` builds the 2D barrier (eq. 42,
polygons given as (N, 2) body-frame vertices) or the 3D one (eqs. 33–36, polyhedra given as (K, 3)
body-frame vertex sets or :class:`runtime.geometry.polytope.ConvexPolytope`) and forwards ``evaluate``.

State conventions are those of :mod:`runtime.barriers.barrier` (world frame, SI units); see the docstrings of
:class:`runtime.barriers.cbf2d.DirectionalProjectionCbf2D` and
:class:`runtime.barriers.cbf3d.DirectionalProjectionCbf3D`
for the exact ``evaluate`` arguments.
"""

from __future__ import annotations

from typing import Any

from runtime.barriers.barrier import Alpha0Schedule, CbfEvaluation
from runtime.barriers.options import check_names, positive
from runtime.errors import GeometryError
from runtime.solver.inputs import KAPPA_MIN, real_array
from runtime.solver.min_scaling import lse_offset


class DirectionalProjectionCbf:
    """h = α* − α0 (eq. 36) between a controlled body A and an obstacle B.

    Parameters
    ----------
    shape_a, shape_b
        2D: (N, 2) convex polygons in their body frames [m]. 3D: (K, 3) vertex sets or ConvexPolytope.
    kappa : float
        LogSumExp sharpness κ > 0 of the projected polygons (3D only; the 2D segments of eq. 42 need none,
        but it is validated in 2D too).
    tau : float
        Decay τ [1/m] of α0 = exp(−τ·d_min) + δ (eq. 37).
    delta : float, optional
        Offset δ. Default: 0 in 2D (the segments are exact); in 3D the containment offset of the padding
        (:func:`runtime.solver.min_scaling.lse_offset`), so that α* > 1 + δ certifies disjoint bodies:
        ln(n_max)/κ for ``padding="uniform"`` (the largest hull the library accepts), 0 for
        ``padding="weighted"``.
    alpha0 : float, optional
        A constant α0 instead of eq. 37.
    **options
        Passed to the 2D or 3D implementation (``OPTIONS`` of each class, e.g. ``v_floor``, ``gradients``);
        an unknown name raises InvalidParameterError.
    """

    def __init__(
        self, shape_a: Any, shape_b: Any, kappa: float = 20.0, tau: float = 1.0, delta: float | None = None,
        alpha0: float | None = None, **options: Any,
    ) -> None:
        dim = _dimension(shape_a)
        if _dimension(shape_b) != dim:
            raise GeometryError("shapes A and B must both be 2D or both 3D")
        self.dim = dim
        kappa = positive("kappa", kappa, KAPPA_MIN)  # checked in 2D too, where eq. 42 does not use it
        if dim == 2:
            from runtime.barriers.cbf2d import DirectionalProjectionCbf2D

            check_names("2D", options, DirectionalProjectionCbf2D.OPTIONS)
            schedule = Alpha0Schedule(tau=tau, delta=0.0 if delta is None else delta, constant=alpha0)
            self.impl: Any = DirectionalProjectionCbf2D(shape_a, shape_b, schedule, **options)
        else:
            from runtime.barriers.cbf3d import DirectionalProjectionCbf3D
            from runtime.geometry.polytope import ConvexPolytope
            from runtime.native.artifacts import library_arg

            check_names("3D", options, DirectionalProjectionCbf3D.OPTIONS)
            lib = library_arg(options.get("library"))
            padding = options.get("padding", "uniform")  # its offset: eq. 22 for the largest hull, or 0
            d = lse_offset(lib.n_max, kappa, padding) if delta is None else delta
            schedule = Alpha0Schedule(tau=tau, delta=d, constant=alpha0)
            pa = shape_a if isinstance(shape_a, ConvexPolytope) else ConvexPolytope.from_points(shape_a)
            pb = shape_b if isinstance(shape_b, ConvexPolytope) else ConvexPolytope.from_points(shape_b)
            self.impl = DirectionalProjectionCbf3D(pa, pb, kappa, schedule, **options)
        self.alpha0 = schedule
        self.always_gradients: bool = self.impl.always_gradients  # what LatchedBarrier checks

    def evaluate(self, *args: Any, **kwargs: Any) -> CbfEvaluation:
        """Evaluate h, α*, α0, α̇0, the trigger and the state gradients (see the 2D/3D classes)."""
        ev: CbfEvaluation = self.impl.evaluate(*args, **kwargs)
        return ev


def _dimension(shape: Any) -> int:
    from_attr = getattr(shape, "vertices", None)
    arr = real_array(from_attr if from_attr is not None else shape, "shape")  # ragged: no raw ValueError
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise GeometryError("a shape must be an (N, 2) polygon or a (K, 3) vertex set", shape=arr.shape)
    return int(arr.shape[1])
