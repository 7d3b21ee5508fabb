"""Figure of the realized versus predicted CBF condition of one run (issue 9 item 4; headless, Agg).

From the per-step arrays of :func:`sims.cbf_condition.cbf_steps` (the same code that fills
``metrics.json["cbf_condition"]``), over the imposed steps only:

(a) realized_k = (h_{k+1} − h_k)/dt + γ h_k (dots) and predicted_k = L_f h_k + L_g h_k u_k + γ h_k (line)
    [1/s] over time t_k, one colour per obstacle / pair, violations (realized_k < −1e-3 (1 + |h_k|)) ringed
    in red. The axes are symlog, linear within ±1e-3 /s (the threshold) and logarithmic beyond: realized
    reaches −1e3 /s where a constraint switches on or h jumps, while the QP keeps predicted ≥ 0.
(b) realized against predicted, the line y = x (the QP's linear model exact) and the violation threshold at
    |h| = 0 (−1e-3 /s; the threshold grows with |h|, the marks use each step's own).

The title gives the counts of ``metrics.json``: violations / imposed steps (of which with the QP relaxed or
braked) and min realized.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from runtime.errors import InvalidParameterError  # noqa: E402
from sims.cbf_condition import VIOLATION_TOL, CbfSteps, cbf_steps  # noqa: E402

_LINTHRESH = VIOLATION_TOL  # symlog: linear within ±1e-3 /s, the violation threshold at h = 0


def figure_cbf_condition(h: Any, active: Any, lf: Any, lg: Any, u: Any, status: Sequence[str],
                         path: Path, *, dt: float, gamma: float, labels: Sequence[str] | None = None,
                         title: str = "CBF condition", overridden: Any = None) -> Path:
    """Write the two-panel figure of the module docstring to ``path`` and return it.

    Parameters
    ----------
    h, active, lf, lg, u, status, dt, gamma, overridden
        As :func:`sims.cbf_condition.cbf_condition` (h, active, lf (n[, k]); lg (n[, k], m); u (n, m)).
    path : Path
        PNG file to write.
    labels : k str, optional
        Legend name per obstacle / pair (default ``0 … k−1``); only those with imposed steps are drawn.

    Raises
    ------
    InvalidParameterError
        Shapes as :func:`~sims.cbf_condition.cbf_condition` requires, or not one label per column.
    title : str
        First part of the figure title; the counts follow it.
    """
    c = cbf_steps(h, active, lf, lg, u, status, dt=dt, gamma=gamma, overridden=overridden)
    k = c.imposed.shape[1]
    names = list(labels) if labels is not None else [str(j) for j in range(k)]
    if len(names) != k:
        raise InvalidParameterError("figure_cbf_condition needs one label per obstacle / pair",
                                    labels=len(names), columns=k)
    fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [2, 1]})
    n_imp, n_viol = int(c.imposed.sum()), int(c.violation.sum())
    if n_imp == 0:
        head = f"{title}: no imposed steps (nothing to compare)"
        for ax in (ax_t, ax_s):
            ax.text(0.5, 0.5, "no imposed steps", ha="center", va="center", transform=ax.transAxes)
    else:
        n_fail = int((c.violation & c.failing[:, None]).sum())
        head = (f"{title}: {n_viol} violations / {n_imp} imposed steps ({n_fail} with the QP relaxed or "
                f"braked), min realized {c.realized[c.imposed].min():.3g} /s")
        _draw(ax_t, ax_s, c, names)
    ax_t.set(xlabel="t [s]", ylabel="ḣ + γh [1/s]", title="(a) realized (dots) and predicted (line)")
    ax_s.set(xlabel="predicted L_f h + L_g h u + γh [1/s]", ylabel="realized [1/s]",
             title="(b) realized vs predicted")
    fig.suptitle(head)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw(ax_t: Any, ax_s: Any, c: CbfSteps, names: list[str]) -> None:
    drawn = [j for j in range(len(names)) if c.imposed[:, j].any()]
    colours = plt.get_cmap("tab10" if len(drawn) <= 10 else "tab20")
    for i, j in enumerate(drawn):
        m, name, col = c.imposed[:, j], names[j], colours(i % colours.N)
        # the predicted line is broken where the row is not imposed
        ax_t.plot(c.t, np.where(m, c.predicted[:, j], np.nan), "-", color=col, lw=1.0)
        ax_t.plot(c.t[m], c.realized[m, j], ".", color=col, ms=3, label=name)
        ax_s.plot(c.predicted[m, j], c.realized[m, j], ".", color=col, ms=3)  # colours as in (a)
    v = c.violation
    if v.any():
        rows, cols = np.nonzero(v)
        kw = {"s": 40, "facecolors": "none", "edgecolors": "red", "linewidths": 1.0}
        ax_t.scatter(c.t[rows], c.realized[rows, cols], label="violation", **kw)
        ax_s.scatter(c.predicted[rows, cols], c.realized[rows, cols], label="violation", **kw)
    lo = float(min(c.predicted[c.imposed].min(), c.realized[c.imposed].min()))
    hi = float(max(c.predicted[c.imposed].max(), c.realized[c.imposed].max()))
    ax_s.plot([lo, hi], [lo, hi], "k-", lw=0.8, label="y = x")
    for ax in (ax_t, ax_s):
        ax.axhline(-VIOLATION_TOL, color="red", ls="--", lw=0.8, label="−1e-3 /s (threshold at h = 0)")
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_yscale("symlog", linthresh=_LINTHRESH)
        ax.grid(True, alpha=0.3)
    ax_s.set_xscale("symlog", linthresh=_LINTHRESH)
    ax_s.tick_params(axis="x", labelrotation=45)
    ax_t.legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    ax_s.legend(fontsize=7, loc="upper left")  # realized > predicted there is rare: the corner is empty
