"""Many polygon pairs in one C call (cold starts): :meth:`MinScalingSolver.batch`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from runtime.errors import GeometryError, NotConvergedError
from runtime.solver.inputs import check_kappa, load_polygon, raise_status
from runtime.solver.result import MinScalingBatch

if TYPE_CHECKING:
    from runtime.solver.min_scaling import MinScalingSolver


def solve_batch(solver: MinScalingSolver, verts_a: Sequence[ArrayLike], verts_b: Sequence[ArrayLike],
                kappa: float) -> MinScalingBatch:
    """α* and dα*/d vertices of pairs (verts_a[i], verts_b[i]) [m]; buffers are local (thread-safe)."""
    verts_a, verts_b = _polygons("verts_a", verts_a), _polygons("verts_b", verts_b)
    n, nm = len(verts_a), solver.n_max
    if len(verts_b) != n:
        raise GeometryError("verts_a and verts_b must hold the same number of polygons",
                            n_a=n, n_b=len(verts_b))
    kappa = check_kappa(kappa)
    va, vb = np.zeros((n, nm, 2)), np.zeros((n, nm, 2))
    na, nb = np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.int32)
    for i in range(n):
        na[i] = load_polygon(va[i], verts_a[i], f"verts_a[{i}]", nm)
        nb[i] = load_polygon(vb[i], verts_b[i], f"verts_b[{i}]", nm)
    out, status = np.zeros((n, 7)), np.zeros(n, dtype=np.int32)
    ga, gb = np.zeros((n, nm, 2)), np.zeros((n, nm, 2))
    t0 = time.perf_counter()
    solver.lib.driver("min_scaling_pp_batch")(
        n, va.ctypes.data, na.ctypes.data, 2 * nm, vb.ctypes.data, nb.ctypes.data, 2 * nm, kappa,
        solver.max_iter, solver.tol, out.ctypes.data, status.ctypes.data, ga.ctypes.data, gb.ctypes.data)
    t = time.perf_counter() - t0
    bad = np.flatnonzero(status < 0)
    if bad.size:
        i = int(bad[0])
        raise_status(int(status[i]), {"A": int(na[i]), "B": int(nb[i])}, {"A": "verts_a", "B": "verts_b"},
                     kappa, pair=i)
    nf = np.flatnonzero(~np.isfinite(out[:, :3]).all(axis=1))
    if nf.size:  # status non_finite: never hand back a NaN α
        raise NotConvergedError("the alpha* solver ended in a non-finite iterate (coordinates near the "
                                "double range, ~1e150 m, or an extreme kappa)", pair=int(nf[0]))
    ok = status == 0
    return MinScalingBatch(
        alpha=out[:, 0].copy(), z=out[:, 1:3].copy(), lam=out[:, 3].copy(), converged=ok,
        iterations=out[:, 4].astype(np.int64), grad_a=[ga[i, : na[i]] * ok[i] for i in range(n)],
        grad_b=[gb[i, : nb[i]] * ok[i] for i in range(n)], solve_time=t,
    )


def _polygons(name: str, polys: object) -> Sequence[ArrayLike]:
    """A sequence (list, tuple or (P, N, 2) array) of polygons; anything else is a GeometryError naming it."""
    if isinstance(polys, (list, tuple)) or (isinstance(polys, np.ndarray) and polys.ndim >= 1):
        return polys  # type: ignore[return-value]  # elements are checked by load_polygon
    raise GeometryError(f"{name} must be a list, tuple or array of (N, 2) polygons",
                        **{name: type(polys).__name__})
