"""Figures of Simulation 1 in the style of the paper's Figs. 3 and 4, and an optional GIF (headless, Agg).

World frame W, metres, seconds. The robot is red, obstacles take their scenario colour; the reference line
is dashed black and the robot's actual path solid red, as in Fig. 3.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from runtime.geometry.polygon2d import world_vertices  # noqa: E402
from sims.mobile.scenario import Scenario  # noqa: E402
from sims.mobile.simulate import SimResult  # noqa: E402

ROBOT_COLOR = "tab:red"


def snapshot_indices(r: SimResult) -> list[int]:
    """Sample indices of the four panels: t = 0, the closest approach to (up to) two obstacles, the end;
    filled with evenly spaced instants when these coincide."""
    n = r.t.size - 1
    picks = {0, n, *(int(np.argmin(r.d_min[:, j])) for j in range(min(2, r.d_min.shape[1])))}
    for frac in (0.5, 0.25, 0.75):
        if len(picks) >= 4:
            break
        picks.add(int(frac * n))
    return sorted(picks)[:4]


def _limits(sc: Scenario, r: SimResult) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = np.concatenate([r.state[:, :2], r.obstacles[:, :, :2].reshape(-1, 2)])
    lo, hi = pts.min(0) - 2.5, pts.max(0) + 2.5
    return (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))


def draw_scene(ax: Axes, sc: Scenario, r: SimResult, i: int, xlim: tuple[float, float],
               ylim: tuple[float, float]) -> None:
    """One Fig. 3 panel: reference line, path so far, robot and obstacles at sample i."""
    tr = sc.task.tracker
    span = np.array([-100.0, 100.0])
    ax.plot(tr.origin[0] + span * np.cos(tr.line_heading), tr.origin[1] + span * np.sin(tr.line_heading),
            "k--", lw=1.0, label="reference")
    ax.plot(r.state[: i + 1, 0], r.state[: i + 1, 1], "-", color=ROBOT_COLOR, lw=1.5, label="actual")
    for j, o in enumerate(sc.obstacles):
        ax.plot(r.obstacles[: i + 1, j, 0], r.obstacles[: i + 1, j, 1], ":", color=o.color, lw=1.0)
        verts = world_vertices(o.shape, r.obstacles[i, j, :2], float(r.obstacles[i, j, 2]))
        ax.add_patch(Polygon(verts, closed=True, fc=o.color, ec=o.color, alpha=0.45, label=o.name))
    verts = world_vertices(sc.robot.shape, r.state[i, :2], float(r.state[i, 2]))
    ax.add_patch(Polygon(verts, closed=True, fc=ROBOT_COLOR, ec=ROBOT_COLOR, alpha=0.55, label="robot"))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"t = {r.t[i]:.1f} s")
    ax.grid(alpha=0.3)


def figure_scene(sc: Scenario, r: SimResult, path: Path) -> Path:
    """Fig. 3 analogue: the scene at t = 0 and three later instants."""
    xlim, ylim = _limits(sc, r)
    fig, axes = plt.subplots(2, 2, figsize=(10, 9.5), constrained_layout=True)
    for ax, i, tag in zip(axes.flat, snapshot_indices(r), "abcd", strict=False):
        draw_scene(ax, sc, r, i, xlim, ylim)
        ax.set_title(f"({tag}) t = {r.t[i]:.1f} s")
    axes.flat[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("Simulation 1: " + ("with DP-CBF" if r.use_cbf else "nominal controller, no CBF"))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_barrier(sc: Scenario, r: SimResult, path: Path) -> Path:
    """Fig. 4 analogue: (a) h per obstacle, solid where its constraint is active; (b) d_min per obstacle."""
    fig, (ax_h, ax_d) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    t = r.t[:-1]
    for j, o in enumerate(sc.obstacles):
        h = r.h[:, j]
        ax_h.plot(t, h, color=o.color, lw=0.8, alpha=0.35)
        ax_h.plot(t, np.where(r.active[:, j], h, np.nan), color=o.color, lw=1.8,
                  label=f"h ({o.name}), active")
        ax_d.plot(r.t, r.d_min[:, j], color=o.color, lw=1.8, label=f"$d_{{{j + 1},min}}$ ({o.name})")
    ax_h.axhline(0.0, color="k", lw=0.8)
    ax_h.set_ylabel("h = α − α0")
    ax_h.set_title("(a) CBF h (faint: constraint inactive)")
    ax_h.legend(fontsize=8)
    ax_h.grid(alpha=0.3)
    ax_d.axhline(0.0, color="k", lw=0.8)
    ax_d.set_ylabel("minimum distance [m]")
    ax_d.set_xlabel("t [s]")
    ax_d.set_title("(b) minimum distance between robot and obstacles")
    ax_d.legend(fontsize=8)
    ax_d.grid(alpha=0.3)
    label = "with DP-CBF" if r.use_cbf else "nominal controller, no CBF (h logged only)"
    fig.suptitle("Simulation 1: " + label)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def animation_gif(sc: Scenario, r: SimResult, path: Path, fps: int = 8, speedup: float = 3.0) -> Path:
    """GIF of the scene, ``speedup`` × real time at ``fps`` frames per second.

    The artists are drawn once and only their data is updated per frame (redrawing the axes every frame
    made a 30 s run take ~20 s to render).
    """
    xlim, ylim = _limits(sc, r)
    stride = max(1, int(round(speedup / (fps * sc.dt))))
    frames = list(range(0, r.t.size, stride))
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_scene(ax, sc, r, 0, xlim, ylim)
    fig.tight_layout()  # once: a constrained layout would be solved again for every frame
    path_line = ax.lines[1]  # the robot's path (after the reference line)
    trails = ax.lines[2:]
    patches = list(ax.patches)  # obstacles, then the robot

    def update(i: int) -> None:
        path_line.set_data(r.state[: i + 1, 0], r.state[: i + 1, 1])
        for j, o in enumerate(sc.obstacles):
            trails[j].set_data(r.obstacles[: i + 1, j, 0], r.obstacles[: i + 1, j, 1])
            patches[j].set_xy(world_vertices(o.shape, r.obstacles[i, j, :2], float(r.obstacles[i, j, 2])))
        patches[-1].set_xy(world_vertices(sc.robot.shape, r.state[i, :2], float(r.state[i, 2])))
        ax.set_title(f"t = {r.t[i]:.1f} s")

    anim = FuncAnimation(fig, update, frames=frames)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=72)
    plt.close(fig)
    return path
