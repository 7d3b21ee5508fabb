"""α* of the 3D barrier across face-parallel relative velocities (issue 9, evidence), for both paddings.

A sweep turns the relative velocity v_rel through the plane of one face of the block (A, 0.16 × 0.08 ×
0.06 m, Simulation 2) or of the cube (B, edge 0.12 m): v_rel(θ) = −(cos θ t + sin θ n) with n the face's
world normal and t a unit vector in the face, θ ∈ [−2e-3, 2e-3] rad in 401 samples. At θ = 0 the
projected outline of that body changes its vertex set (two corners merge into one).

Step ratio: the largest |α_{k+1} − α_k| over the median of the 40 neighbouring steps (the local slope step,
a step of the same sweep where α* is smooth). A continuous α* with a kink gives a ratio of order
slope ratio; a jump gives (jump size)/(slope step), the 2,538 of issue 9 for the paper's padding.

``python -m bench.face_parallel`` writes ``out/hull3d/alpha_face_parallel.png`` (both paddings, the four
sweeps) and prints the step ratios (also at Simulation 2's hull_tol 5e-3). :func:`sweep` is also the
evidence test's (``tests/test_face_parallel.py``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from runtime.barriers.cbf import DirectionalProjectionCbf
from runtime.geometry.polytope import ConvexPolytope
from runtime.geometry.rotation import exp_so3

Array = NDArray[np.float64]
BLOCK = ConvexPolytope.box(0.16, 0.08, 0.06)
CUBE = ConvexPolytope.box(0.12, 0.12, 0.12)
#: Half-width [rad] and sample count of a sweep (issue 9).
HALF_WIDTH, SAMPLES = 2e-3, 401
#: Neighbouring steps on each side whose median is the local slope step.
WINDOW = 20
OUT = Path("out/hull3d/alpha_face_parallel.png")


@dataclass(frozen=True)
class Case:
    """One sweep: A's orientation, the face whose plane v_rel crosses (body, face index), B's offset."""

    name: str
    rot_a: Array
    body: str  # "a" or "b": whose face
    face: int
    offset: Array  # pos_b − pos_a [m]


def cases() -> list[Case]:
    """Axis-aligned and rotated block, sweeping through a block face and through a cube face."""
    rot = exp_so3(np.array([0.3, -0.2, 0.5]))
    off = np.array([0.36, 0.05, 0.03])
    return [
        Case("aligned, block face", np.eye(3), "a", 4, off),
        Case("aligned, cube face", np.eye(3), "b", 2, off),
        Case("rotated, block face", rot, "a", 4, off),
        Case("rotated, cube face", rot, "b", 2, off),
    ]


def direction(case: Case, theta: float) -> Array:
    """Unit v_rel at angle θ out of the face plane, pointing from B towards A (approaching)."""
    shape, rot = (BLOCK, case.rot_a) if case.body == "a" else (CUBE, np.eye(3))
    n = rot @ shape.normals[case.face]
    d = -case.offset / np.linalg.norm(case.offset)
    t = d - (d @ n) * n  # the approach direction, projected into the face plane
    t /= np.linalg.norm(t)
    v: Array = np.cos(theta) * t + np.sin(theta) * n
    return v


def barrier(padding: str, kappa: float = 100.0, hull_tol: float = 1e-8) -> DirectionalProjectionCbf:
    return DirectionalProjectionCbf(BLOCK, CUBE, kappa=kappa, tau=10.0, gradients="always", padding=padding,
                                    hull_tol=hull_tol, warm_start=False, tol=1e-13)


def state(case: Case, theta: float) -> dict[str, Array]:
    """evaluate() keywords: A at the origin moving along −v_rel, B at rest (v_rel = v_B − v_A)."""
    return {"pos_a": np.zeros(3), "rot_a": case.rot_a, "vel_a": -direction(case, theta),
            "pos_b": case.offset, "rot_b": np.eye(3), "vel_b": np.zeros(3)}


def sweep(cbf: DirectionalProjectionCbf, case: Case) -> tuple[Array, Array, Array]:
    """θ samples [rad], α* and ∂α*/∂v_A (3 per sample) along the sweep."""
    thetas = np.linspace(-HALF_WIDTH, HALF_WIDTH, SAMPLES)
    alpha, grad = np.zeros(SAMPLES), np.zeros((SAMPLES, 3))
    for k, th in enumerate(thetas):
        ev = cbf.evaluate(**state(case, float(th)))
        alpha[k], grad[k] = ev.alpha, ev.grad_a.velocity
    return thetas, alpha, grad


def step_ratio(alpha: Array) -> float:
    """Largest step over the median of its 2·WINDOW neighbouring steps (module docstring)."""
    d = np.abs(np.diff(alpha))
    worst = 0.0
    for k in range(d.size):
        nb = np.r_[d[max(0, k - WINDOW):k], d[k + 1:k + 1 + WINDOW]]
        worst = max(worst, float(d[k] / max(np.median(nb), 1e-300)))
    return worst


def main(argv: list[str]) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(argv[0]) if argv else OUT
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, case in zip(axes.ravel(), cases(), strict=True):
        for padding, style in (("uniform", "C3-"), ("weighted", "C0-")):
            th, alpha, _ = sweep(barrier(padding), case)
            ratio = step_ratio(alpha)
            print(f"{case.name:22s} {padding:9s} step ratio {ratio:9.1f}  α* ∈ [{alpha.min():.5f}, "
                  f"{alpha.max():.5f}]")
            coarse = step_ratio(sweep(barrier(padding, hull_tol=5e-3), case)[1])
            print(f"{'':22s} {padding:9s} step ratio {coarse:9.1f}  (hull_tol 5e-3)")
            ax.plot(th * 1e3, alpha, style, lw=1.2, label=f"{padding} (step ratio {ratio:.0f})")
        ax.set_title(case.name)
        ax.set_ylabel("α*")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("θ: v_rel out of the face plane [mrad]")
    fig.suptitle("3D DP-CBF α* across face-parallel directions (κ = 100, hull_tol 1e-8, block 0.16×0.08×0.06 "
                 "vs cube 0.12)")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
