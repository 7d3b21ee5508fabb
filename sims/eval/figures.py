"""The report's figures (matplotlib, Agg): collision rate against noise per method, safety against
conservatism, controller cost per step per method. Each function writes one PNG and returns its name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def collision_vs_noise(report: dict[str, Any], out: Path) -> str:
    plt = _plt()
    mob = report["suites"]["mobile"]
    levels = mob["levels"]
    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(levels))
    for i, (m, s) in enumerate(mob["methods"].items()):
        pts = [(k, s["noise"][n]) for k, n in enumerate(levels)
               if n in s["noise"] and s["noise"][n]["collision_rate"] is not None]
        if not pts:
            continue
        xs = np.array([k for k, _ in pts]) + 0.03 * (i - 3)
        y = np.array([100 * p["collision_rate"] for _, p in pts])
        lo = np.array([100 * p["collision_ci95"][0] for _, p in pts])
        hi = np.array([100 * p["collision_ci95"][1] for _, p in pts])
        ax.errorbar(xs, y, yerr=[y - lo, hi - y], marker="o", capsize=3, label=m)
    ax.set_xticks(x, levels)
    ax.set_xlabel("velocity noise level (σ / |v_rel|, or bias)")
    ax.set_ylabel("collision rate, avoidable scenes [%]")
    ax.set_title("Collision rate vs velocity noise (Wilson 95 %)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, out, "collision_vs_noise.png")


def safety_vs_conservatism(report: dict[str, Any], out: Path) -> str:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for m, s in report["suites"]["mobile"]["methods"].items():
        if s["collision_rate"] is None or s["progress_ratio"] is None:
            continue
        ax.scatter(s["progress_ratio"], 100 * s["collision_rate"], s=40)
        ax.annotate(m, (s["progress_ratio"], 100 * s["collision_rate"]), fontsize=8,
                    xytext=(4, 4), textcoords="offset points")
    ax.set_xlabel("median progress / nominal (collision-free runs)")
    ax.set_ylabel("collision rate [%]")
    ax.set_title("Safety vs conservatism (no noise)")
    ax.grid(alpha=0.3)
    return _save(plt, fig, out, "safety_vs_conservatism.png")


def cost_per_step(report: dict[str, Any], out: Path) -> str:
    plt = _plt()
    ms = {m: s for m, s in report["suites"]["mobile"]["methods"].items() if s["step_us_median"] is not None}
    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(ms))
    ax.bar(x - 0.2, [s["step_us_median"] for s in ms.values()], 0.4, label="median")
    ax.bar(x + 0.2, [s["step_us_p99"] for s in ms.values()], 0.4, label="p99")
    ax.set_xticks(x, list(ms), rotation=20, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("controller time per step [µs]")
    ax.set_title("Cost per step (barriers + QP + backup), no noise")
    ax.legend()
    ax.grid(alpha=0.3, axis="y")
    return _save(plt, fig, out, "cost_per_step.png")


def _save(plt: Any, fig: Any, out: Path, name: str) -> str:
    """Write ``fig`` as ``out/name`` (120 dpi), close it, and return the file name."""
    fig.tight_layout()
    fig.savefig(out / name, dpi=120)
    plt.close(fig)
    return name


def all_figures(report: dict[str, Any], out: Path) -> list[str]:
    return [f(report, out) for f in (collision_vs_noise, safety_vs_conservatism, cost_per_step)]
