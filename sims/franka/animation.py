"""3D animation of a Simulation 2 run (``python -m sims.franka --gif``): the arm, the block, the hand and
finger boxes and every obstacle, as a GIF (matplotlib ``PillowWriter``, headless Agg backend).

The arm is drawn as line segments between the joint origins of joints 1–7 and the TCP, from Pinocchio's
forward kinematics of the logged q (:meth:`sims.franka.world.PandaPlant.joint_positions`); the block, the
hand and the fingers as their boxes (the hand's and fingers' are the barrier boxes of
:mod:`sims.franka.bodies`, which contain the URDF collision meshes), posed from the logged TCP pose; each
obstacle as its box at its logged centre (``SimResult.obstacle_pos``, the pose the referee used). The run
is subsampled to ``frames`` evenly spaced samples, first and last included. Units: m, s; frame W.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from runtime.errors import InvalidParameterError  # noqa: E402
from runtime.geometry.polytope import ConvexPolytope  # noqa: E402
from sims.franka.bodies import ArmBodies  # noqa: E402
from sims.franka.scenario import Scenario  # noqa: E402
from sims.franka.simulate import SimResult  # noqa: E402
from sims.franka.world import PandaPlant  # noqa: E402

#: Boxes drawn with the arm (rigid to the TCP, so posed from the logged TCP pose), and their colours.
DRAWN = {"block": "tab:green", "panda_hand": "0.55", "panda_leftfinger": "0.4", "panda_rightfinger": "0.4"}
OBSTACLE = "tab:red"


def frame_indices(n_samples: int, frames: int) -> np.ndarray:
    """``frames`` evenly spaced sample indices in [0, n_samples − 1], first and last included."""
    if frames < 2 or n_samples < 2:
        raise InvalidParameterError("an animation needs at least 2 frames of at least 2 samples",
                                    frames=frames, n_samples=n_samples)
    out: np.ndarray = np.unique(np.linspace(0, n_samples - 1, min(frames, n_samples)).round().astype(int))
    return out


def _faces(shape: ConvexPolytope, pos: np.ndarray, rot: np.ndarray) -> list[np.ndarray]:
    w = shape.world_vertices(pos, rot)
    return [w[f] for f in shape.faces]


def _limits(r: SimResult, joints: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis limits that hold the arm over the whole run and every obstacle, with equal scale."""
    pts = np.vstack([joints.reshape(-1, 3), [[0.0, 0.0, 0.0]], (r.obstacle_pos + 0.5 * sizes).reshape(-1, 3),
                     (r.obstacle_pos - 0.5 * sizes).reshape(-1, 3)])
    lo, hi = pts.min(axis=0) - 0.05, pts.max(axis=0) + 0.05
    lo[2] = 0.0
    half = 0.5 * float((hi - lo).max())
    mid = 0.5 * (lo + hi)
    mid[2] = max(mid[2], half)
    return mid - half, mid + half


def animation_gif(sc: Scenario, r: SimResult, path: Path, frames: int = 40, fps: int = 10) -> Path:
    """Write the GIF of the module docstring to ``path`` and return it (``frames`` ≥ 2 frames at ``fps``)."""
    idx = frame_indices(len(r.t), frames)
    plant = PandaPlant(sc.q0)
    joints = np.array([np.vstack([[0.0, 0.0, 0.0], plant.joint_positions(r.q[k])]) for k in idx])
    arm = ArmBodies(tuple(DRAWN), sc.block.size)
    obstacles = sc.obstacle_list
    sizes = np.array([o.size for o in obstacles])
    obs_shapes = [ConvexPolytope.box(*o.size) for o in obstacles]
    lo, hi = _limits(r, joints, sizes)

    def body_faces(k: int) -> list[list[np.ndarray]]:
        p, rot = r.block_pos[k], r.block_rot[k]
        return [_faces(b.shape, p + rot @ b.ee_pos, rot @ b.ee_rot) for b in arm.bodies]

    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), xlabel="x [m]", ylabel="y [m]",
           zlabel="z [m]")
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=25, azim=-60)
    (links,) = ax.plot(*joints[0].T, "-o", color="0.25", lw=3, ms=3)
    (trail,) = ax.plot([], [], [], color="tab:blue", lw=1)
    ax.plot(*r.x_ref[:, :3].T, "--", color="k", lw=0.8)  # the reference arc
    bodies = [Poly3DCollection(f, facecolor=DRAWN[b.name], edgecolor="k", alpha=0.7, lw=0.3)
              for b, f in zip(arm.bodies, body_faces(int(idx[0])), strict=True)]
    obs = [Poly3DCollection(_faces(s, r.obstacle_pos[idx[0], j], np.eye(3)), facecolor=OBSTACLE,
                            edgecolor="k", alpha=0.45, lw=0.3) for j, s in enumerate(obs_shapes)]
    for c in bodies + obs:
        ax.add_collection3d(c)
    mode = "with CBF" if r.use_cbf else "without CBF"
    title = fig.suptitle("")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))  # once, not per frame

    def update(i: int) -> None:
        k = int(idx[i])
        links.set_data_3d(*joints[i].T)
        trail.set_data_3d(*r.block_pos[: k + 1].T)
        for c, f in zip(bodies, body_faces(k), strict=True):
            c.set_verts(f)
        for j, (c, s) in enumerate(zip(obs, obs_shapes, strict=True)):
            c.set_verts(_faces(s, r.obstacle_pos[k, j], np.eye(3)))
        title.set_text(f"Simulation 2 ({mode})  t = {r.t[k]:.2f} s")

    anim = FuncAnimation(fig, update, frames=len(idx))
    anim.save(path, writer=PillowWriter(fps=fps), dpi=72)
    plt.close(fig)
    return path
