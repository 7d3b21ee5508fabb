"""One-sided gradients of the 3D barrier at its kinks (issue 9 item 3).

The silhouette of a polytope seen along v_rel changes its vertex set exactly where v_rel is parallel to
one of its faces (n·v_rel = 0 for a face normal n, in W). α* of the projected outlines is continuous there
with the edge-length-weighted padding, but its slope changes: the gradient the QP linearises is that of
the side v_rel is on now (:mod:`runtime.barriers.cbf3d`), and a step that crosses the switching direction
follows the other side's slope: the realized CBF condition then falls short of the QP's prediction
(measured in Simulation 2 and the closed-loop effect of these rows: README, "Kink rows").

For a piecewise-smooth barrier, the CBF condition holds along every motion if it holds for every element of
the generalized gradient (Glotfelter, Cortés, Egerstedt, "Nonsmooth barrier functions with applications to
multi-robot systems", IEEE L-CSS 2017); the elements at a kink are the convex hull of the one-sided
gradients, and the condition is linear in the gradient, so imposing one row per side suffices. Within a
window of ``angle`` radians of a switching direction, the barrier evaluates α*'s gradient at the two
directions tilted to exactly ``angle`` on either side of the switching plane (same |v_rel|, the rest of the
state unchanged), and the QP imposes each as its own row with the barrier's h and α̇0.

Two facts bound what this covers: the one-sided gradient is taken ``angle`` away from the switch (an
O(angle) error in the gradient, not in h), and the window must cover the direction change of one control
step, |Δφ| ≈ |v̇_rel| dt / |v_rel| (a step that crosses from outside the window is not covered). With the
paper's uniform padding α* also jumps at the switch; one-sided gradients do not address a jump.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from runtime.barriers.barrier import Array

#: Largest window accepted [rad] (beyond it the tilted directions are no longer "one side of a kink").
MAX_ANGLE = 0.2
#: Switching planes handled at once (2^m one-sided directions): two meet along an edge direction.
MAX_PLANES = 2


def switching_normals(
    v: Array, rot_a: Array, normals_a: Array, rot_b: Array, normals_b: Array, sin_window: float
) -> list[Array]:
    """World face normals of either body within the window of v_rel, distinct planes, closest first.

    Parameters
    ----------
    v : (3,) v_rel in W [m/s], nonzero
    rot_a, rot_b : (3, 3) ᵂR of each body
    normals_a, normals_b : (F, 3) outward face normals in each body frame
    sin_window : float
        sin of the window angle; faces with |n̂·v̂| < sin_window are candidates.

    Returns
    -------
    list of (3,) unit normals in W: at most :data:`MAX_PLANES`; a face whose plane is within 4× the window
    angle of one already taken (the opposite face of a box, the same plane on the other body) counts as
    that switching plane and is skipped (this also keeps :func:`tilted_velocities` well posed).
    """
    speed = math.sqrt(float(v @ v))
    same = math.cos(4.0 * math.asin(min(sin_window, 1.0)))  # |n̂₁·n̂₂| at or above this: one plane
    world = np.vstack((normals_a @ rot_a.T, normals_b @ rot_b.T))  # (F_A + F_B, 3): R n for each face
    c = np.abs(world @ v) / speed
    out: list[Array] = []
    for i in np.argsort(c):
        if c[i] >= sin_window or len(out) == MAX_PLANES:
            break
        if all(abs(float(world[i] @ n)) < min(same, 1.0 - 1e-6) for n in out):
            out.append(world[i])
    return out


def tilted_velocities(v: Array, normals: list[Array], angle: float) -> list[Array]:
    """v_rel turned to ``angle`` [rad] off each switching plane n_i·x = 0, on every combination of sides.

    For signs s ∈ {±1}^m: d = t + Σ c_i n_i with t the part of v orthogonal to every n_i, and c such that
    n̂_j·d/|d| = s_j sin(angle) for every j: with G the Gram matrix of the normals, c = G⁻¹ s sin(angle) |d|
    and |d|² = |t|² / (1 − sin²(angle) sᵀG⁻¹s). Then v_s = |v| d/|d|. Returns 2^m vectors
    (m = len(normals) ≤ :data:`MAX_PLANES`, planes more than 4·angle apart, as
    :func:`switching_normals` returns them: then sin²(angle) sᵀG⁻¹s ≤ 1/4).
    """
    speed = math.sqrt(float(v @ v))
    n = np.array(normals)  # (m, 3)
    gram = n @ n.T
    t = v - n.T @ np.linalg.solve(gram, n @ v)
    tn, sa = math.sqrt(float(t @ t)), math.sin(angle)
    out = []
    for signs in itertools.product((1.0, -1.0), repeat=len(normals)):
        s = np.array(signs)
        g_inv_s = np.linalg.solve(gram, s)
        d_norm = tn / math.sqrt(1.0 - sa * sa * float(s @ g_inv_s))
        d = t + n.T @ (g_inv_s * (sa * d_norm))
        out.append(d * (speed / d_norm))
    return out
