"""Figures of Simulation 2 in the layout of the paper's Figs. 5 and 6 (matplotlib, headless Agg backend).

``figure_scene``: (a) arm, block and cube at t = 0 (3D), (b) the same at ``snapshot_time`` (paper: 1.2 s),
(c) top view of the block-centre path with the cube and the block outline at a few instants, (d) the
nominal arc (the tracking reference) over the cube. ``figure_barrier``: (a) h over time where the
constraint is imposed (with α* and α0), (b) the referee's distance d_min over time. ``figure_bodies``:
every body's signed distance to the nearest obstacle over time (the body referee, every sample).
Obstacles are drawn at their logged centres (``SimResult.obstacle_pos``), so moving ones are where the
referee saw them; in the top views each leaves its path and its outline at t = 0 and at the end.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from runtime.geometry.polytope import ConvexPolytope  # noqa: E402
from sims.franka.scenario import Scenario  # noqa: E402
from sims.franka.simulate import SimResult  # noqa: E402
from sims.franka.world import PandaPlant  # noqa: E402

BLOCK, CUBE, PATH, REF = "tab:green", "tab:red", "tab:blue", "k"


def _box_faces(shape: ConvexPolytope, pos: np.ndarray, rot: np.ndarray) -> list[np.ndarray]:
    w = shape.world_vertices(pos, rot)
    return [w[f] for f in shape.faces]


def _scene3d(ax, sc: Scenario, r: SimResult, plant: PandaPlant, k: int, title: str) -> None:
    joints = plant.joint_positions(r.q[k])
    ax.plot(*np.vstack([[0, 0, 0], joints]).T, "-o", color="0.3", lw=3, ms=3)
    block = ConvexPolytope.box(*sc.block.size)
    ax.add_collection3d(Poly3DCollection(_box_faces(block, r.block_pos[k], r.block_rot[k]), facecolor=BLOCK,
                                         edgecolor="k", alpha=0.8, lw=0.5))
    for j, o in enumerate(sc.obstacle_list):
        ax.add_collection3d(Poly3DCollection(_box_faces(ConvexPolytope.box(*o.size), r.obstacle_pos[k, j],
                                                        np.eye(3)), facecolor=CUBE, edgecolor="k", alpha=0.6,
                                             lw=0.5))
    ax.plot(*r.block_pos[: k + 1].T, color=PATH, lw=1)
    ax.set(xlim=(-0.1, 0.5), ylim=(-0.2, 0.4), zlim=(0.0, 0.8), xlabel="x [m]", ylabel="y [m]",
           zlabel="z [m]", title=f"{title}  t = {r.t[k]:.2f} s")
    ax.set_box_aspect((0.6, 0.6, 0.8))


def _top_rect(ax, size: np.ndarray, pos: np.ndarray, rot: np.ndarray, **kw) -> None:
    c = np.array([[sx, sy, 0.0] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]) * size / 2
    w = pos + c @ rot.T
    ax.plot(w[:, 0], w[:, 1], **kw)


def figure_scene(sc: Scenario, r: SimResult, path: Path, snapshot_time: float = 1.2) -> Path:
    """Fig. 5 layout (module docstring); returns ``path``."""
    plant = PandaPlant(sc.q0)
    k_snap = int(min(round(snapshot_time / sc.dt), len(r.t) - 1))
    fig = plt.figure(figsize=(13, 10))
    _scene3d(fig.add_subplot(2, 2, 1, projection="3d"), sc, r, plant, 0, "(a) initial")
    _scene3d(fig.add_subplot(2, 2, 2, projection="3d"), sc, r, plant, k_snap, "(b)")
    for idx, (label, xy) in enumerate((("(c) actual block-centre path (top view)", r.block_pos),
                                       (f"(d) tracking reference: arc r = {sc.task.radius:.2f} m", r.x_ref))):
        ax = fig.add_subplot(2, 2, 3 + idx)
        for j, o in enumerate(sc.obstacle_list):
            start, end = r.obstacle_pos[0, j], r.obstacle_pos[-1, j]
            _top_rect(ax, o.size, start, np.eye(3), color=CUBE, lw=2)
            ax.fill(*(start[:2] + np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * o.size[:2] / 2).T,
                    color=CUBE, alpha=0.3)
            if np.any(end != start):  # a moving obstacle: its path and its outline at the end
                ax.plot(*r.obstacle_pos[:, j, :2].T, ":", color=CUBE, lw=1)
                _top_rect(ax, o.size, end, np.eye(3), color=CUBE, lw=1, ls="--")
        if idx == 0:
            for k in np.linspace(0, len(r.t) - 1, 9).astype(int):
                _top_rect(ax, sc.block.size, r.block_pos[k], r.block_rot[k], color=BLOCK, lw=0.8)
            ax.plot(*r.x_ref[:, :2].T, "--", color=REF, lw=1, label="reference arc")
            ax.plot(*xy[:, :2].T, color=PATH, lw=1.5, label="block centre")
        else:
            for k in np.linspace(0, len(r.t) - 1, 9).astype(int):
                _top_rect(ax, sc.block.size, r.x_ref[k], r.block_rot[0], color=BLOCK, lw=0.8)
            ax.plot(*xy[:, :2].T, "--", color=REF, lw=1.5, label="reference arc")
        ax.set(xlabel="x [m]", ylabel="y [m]", title=label, aspect="equal")
        ax.legend(loc="lower left", fontsize=8)
        ax.grid(alpha=0.3)
    mode = "with" if r.use_cbf else "without"
    fig.suptitle(f"Simulation 2 ({mode} CBF): Franka end-effector obstacle avoidance")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_barrier(sc: Scenario, r: SimResult, path: Path) -> Path:
    """Fig. 6 layout (module docstring), one curve per body–obstacle pair that was ever imposed, and (b) the
    body referee's distance of every body that comes within 0.1 m; returns ``path``."""
    n = len(r.h)
    t = r.t[:n]
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 8), sharex=True)
    colors = plt.get_cmap("tab10")
    for p, name in enumerate(r.pairs):
        if not r.active[:, p].any():
            continue
        c = colors(p % 10)
        a.plot(t, np.where(r.active[:, p], r.h[:, p], np.nan), color=c, lw=1.2, label=f"h {name} (imposed)")
        a.plot(t, np.where(np.isfinite(r.h[:, p]) & ~r.active[:, p], r.h[:, p], np.nan), color=c, lw=0.5,
               alpha=0.4)
    a.axhline(0.0, color="k", lw=0.6)
    a.set(ylabel="h = α* − α0", title="(a) CBF h per pair (faint: not imposed)", ylim=(-0.6, 1.6))
    a.legend(fontsize=7, loc="upper right", ncol=2)
    a.grid(alpha=0.3)
    for i, body in enumerate(r.bodies.bodies):
        d = r.bodies.distance[:, i]
        if d.min() < 0.1:
            b.plot(r.t, d, lw=1.2, label=body)
    b.axhline(0.0, color="k", lw=0.6)
    b.set(xlabel="t [s]", ylabel="distance [m]", title="(b) signed distance of each body to the obstacles "
          "(body referee)")
    b.legend(fontsize=7, ncol=2)
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_bodies(r: SimResult, path: Path) -> Path:
    """Signed distance of every body of the body referee (URDF collision bodies and the block) to the
    nearest obstacle at every sample [m], with each body's minimum marked; returns ``path``."""
    fig, ax = plt.subplots(figsize=(10, 6))
    colors = plt.get_cmap("tab20")
    for i, body in enumerate(r.bodies.bodies):
        d = r.bodies.distance[:, i]
        k = int(d.argmin())
        (line,) = ax.plot(r.t, d, lw=1.1, color=colors(i % 20), label=f"{body} (min {100 * d[k]:+.2f} cm)")
        ax.plot(r.t[k], d[k], "o", ms=4, color=line.get_color())
    ax.axhline(0.0, color="k", lw=0.8)
    top = float(np.percentile(r.bodies.distance, 90))
    ax.set(xlabel="t [s]", ylabel="signed distance to the nearest obstacle [m]",
           ylim=(min(-0.02, float(r.bodies.distance.min()) - 0.01), max(0.1, min(top, 0.4))),
           title=f"Every body's distance (body referee, coal on the URDF hulls; "
                 f"{'with' if r.use_cbf else 'without'} CBF)")
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
