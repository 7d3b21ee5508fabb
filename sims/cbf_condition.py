"""Realized versus predicted CBF condition along a simulated trajectory (issue 9 item 4).

Shared by Simulation 1 (``sims.mobile.metrics``), Simulation 2 (``sims.franka.metrics``) and the suite
(``sims.suite.record``). At every imposed step k (constraint j imposed at k, h_k and h_{k+1} finite; h is
non-finite below the speed floor, where nothing is imposed):

    realized_k  = (h_{k+1} − h_k)/dt + γ h_k           [1/s], from the simulated motion
    predicted_k = L_f h_k + L_g h_k u_k + γ h_k          [1/s], the QP's linear model (eqs. 40–41)

with u_k the input applied over [t_k, t_{k+1}] and the linear class-K function Γ(h) = γ h. The QP imposes
predicted_k ≥ 0 (up to its tolerance and any tightening of h); the realized value tells whether the motion
delivered it. A violation is realized_k < −1e-3 (1 + |h_k|); a model shortfall is realized_k < predicted_k −
:data:`MODEL_GAP`. Violations are split by the QP status of step k (``failing``: relaxed / brake; otherwise
``satisfied``). :func:`cbf_steps` returns the per-step arrays, which :mod:`sims.cbf_condition_plot` draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.control import STATUS_BRAKE, STATUS_RELAXED
from runtime.errors import InvalidParameterError

MODEL_GAP = 0.05  # realized − predicted below −this counts as a model shortfall [1/s]
VIOLATION_TOL = 1e-3  # realized below −VIOLATION_TOL (1 + |h|) counts as a violation [1/s]
_FAILING = (STATUS_RELAXED, STATUS_BRAKE)

EMPTY: dict[str, Any] = {"imposed_steps": 0, "violations": 0, "violations_qp_satisfied": 0,
                         "violations_qp_failing": 0, "min_realized": None, "min_predicted": None,
                         "model_shortfalls": 0, "min_model_gap": None}


def _per_obstacle(h: Any, active: Any, lf: Any, lg: Any, u: Any) -> tuple[np.ndarray, ...]:
    """Arrays as (n, k), (n, k), (n, k), (n, k, m), (n, m); one obstacle may be given without its axis."""
    h, lf = np.asarray(h, dtype=float), np.asarray(lf, dtype=float)
    active, lg, u = np.asarray(active, dtype=bool), np.asarray(lg, dtype=float), np.asarray(u, dtype=float)
    if h.ndim == 1:
        h, active, lf, lg = h[:, None], active[:, None], lf[:, None], lg[:, None, :]
    n, k = h.shape
    if active.shape != (n, k) or lf.shape != (n, k) or lg.ndim != 3 or lg.shape[:2] != (n, k) \
            or u.shape != (n, lg.shape[2]):
        raise InvalidParameterError(
            "cbf_condition needs h, active, lf of shape (n[, k]), lg (n[, k], m) and u (n, m)",
            h=h.shape, active=active.shape, lf=lf.shape, lg=lg.shape, u=u.shape)
    return h, active, lf, lg, u


@dataclass(frozen=True)
class CbfSteps:
    """Per-step arrays of the CBF condition, steps k = 0 … n − 2, one column per obstacle / pair.

    ``realized`` and ``predicted`` [1/s] (module docstring) are (n − 1, k) and meaningful where ``imposed``;
    ``violation`` ⊂ ``imposed``; ``failing`` (n − 1,) marks the steps whose QP was relaxed or braked; ``t``
    (n − 1,) is t_k = k·dt [s].
    """

    t: np.ndarray
    h: np.ndarray
    realized: np.ndarray
    predicted: np.ndarray
    imposed: np.ndarray
    violation: np.ndarray
    failing: np.ndarray


def cbf_steps(h: Any, active: Any, lf: Any, lg: Any, u: Any, status: Sequence[str], *, dt: float,
              gamma: float, overridden: Any = None) -> CbfSteps:
    """The per-step arrays behind :func:`cbf_condition` (same arguments; no ``use_cbf``)."""
    h, active, lf, lg, u = _per_obstacle(h, active, lf, lg, u)
    n = h.shape[0]
    if len(status) != n:
        raise InvalidParameterError("cbf_condition needs one status per step", status=len(status), steps=n)
    h0, h1 = h[:-1], h[1:]
    imposed = active[:-1] & np.isfinite(h0) & np.isfinite(h1)
    if overridden is not None:  # u was not applied there: the QP's model says nothing about the motion
        skip = np.asarray(overridden, dtype=bool)
        if skip.shape != (n,):
            raise InvalidParameterError("cbf_condition needs one overridden flag per step", steps=n,
                                        overridden=skip.shape)
        imposed = imposed & ~skip[:-1, None]
    with np.errstate(invalid="ignore"):  # h = +inf below the speed floor: such steps are not imposed
        realized = (h1 - h0) / dt + gamma * h0
        predicted = lf[:-1] + np.einsum("ikm,im->ik", lg[:-1], u[:-1]) + gamma * h0
        viol = imposed & (realized < -VIOLATION_TOL * (1.0 + np.abs(h0)))
    failing = np.array([s in _FAILING for s in status[:-1]], dtype=bool)
    return CbfSteps(t=dt * np.arange(max(n - 1, 0)), h=h0, realized=realized, predicted=predicted,
                    imposed=imposed, violation=viol, failing=failing)


def cbf_condition(h: Any, active: Any, lf: Any, lg: Any, u: Any, status: Sequence[str], *, dt: float,
                  gamma: float, use_cbf: bool = True, overridden: Any = None) -> dict[str, Any]:
    """Realized versus predicted CBF condition over the imposed steps (module docstring).

    Parameters
    ----------
    h, active, lf : (n,) or (n, k) arrays
        Barrier value h_k = α* − α0 (eq. 36), whether its row was imposed, and the QP's L_f h [1/s].
    lg : (n, m) or (n, k, m) array
        The QP's L_g h per unit input [1/s].
    u : (n, m) array
        Input applied over step k (the QP's decision variable).
    status : n str
        QP status per step.
    dt, gamma : float
        Step [s] and the linear class-K gain γ [1/s].
    use_cbf : bool
        A run without the CBF imposes nothing (all counts 0, minima None).
    overridden : (n,) bool array, optional
        Steps where a filter after the QP (a certified backup) applied another input than ``u``: not
        counted as imposed (the QP's prediction was not acted on).

    Returns
    -------
    dict
        ``imposed_steps``, ``violations`` (+ ``_qp_satisfied`` / ``_qp_failing``), ``min_realized``,
        ``min_predicted``, ``model_shortfalls``, ``min_model_gap`` (realized − predicted) [1/s].
    """
    c = cbf_steps(h, active, lf, lg, u, status, dt=dt, gamma=gamma, overridden=overridden)
    if len(status) < 2 or not use_cbf or not c.imposed.any():
        return dict(EMPTY)
    imposed, viol, failing = c.imposed, c.violation, c.failing[:, None]
    with np.errstate(invalid="ignore"):
        gap = c.realized - c.predicted
    return {
        "imposed_steps": int(imposed.sum()),
        "violations": int(viol.sum()),
        "violations_qp_satisfied": int((viol & ~failing).sum()),
        "violations_qp_failing": int((viol & failing).sum()),
        "min_realized": float(c.realized[imposed].min()),
        "min_predicted": float(c.predicted[imposed].min()),
        "model_shortfalls": int((imposed & (gap < -MODEL_GAP)).sum()),
        "min_model_gap": float(gap[imposed].min()),
    }
