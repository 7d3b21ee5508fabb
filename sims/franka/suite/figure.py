"""Figure of the Simulation 2 suite: the distribution of each variant's closest approach (any body)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def write_figure(records: Sequence[dict[str, Any]], variants: Sequence[str], out: Path) -> Path:
    """``min_distance.png`` in ``out``: per variant, the empirical CDF of the runs' minimum distance of any
    body to any obstacle [cm] over the avoidable scenes (left of 0: contact), n and collision rate in the
    legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for v in variants:
        d = np.sort([100 * r["min_distance"] for r in records
                     if r["variant"] == v and "error" not in r and r["avoidable"]])
        if d.size == 0:
            continue
        k = int(np.sum(d <= 0))
        ax.step(d, np.arange(1, d.size + 1) / d.size, where="post",
                label=f"{v}: {k}/{d.size} touch ({100 * k / d.size:.0f} %)")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("closest approach of any body to any obstacle [cm] (< 0: penetration depth)")
    ax.set_ylabel("fraction of avoidable scenes")
    ax.set_title("Simulation 2 random suite: every body refereed (coal on the URDF hulls)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path = out / "min_distance.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
