"""Avoidability of a Simulation 2 scene: a witness controller that provably avoids every obstacle.

The arm starts at rest (q̇ = 0). Holding it there, τ = G(q0), is within the effort limits and keeps
q ≡ q0 under the plant's forward dynamics (M q̈ = τ − C q̇ − G = 0 at rest), so if every collision body at
q0 stays clear of every obstacle's whole motion, *some* admissible controller avoids contact and the scene
counts as avoidable. A scene the hold witness does not clear (a cube that runs into the resting arm, or
starts inside it) is reported apart as *not certified*: another manoeuvre might avoid it, but no
controller's result there counts as a success or a failure of the CBF.

Clearance is checked by the independent body referee (:class:`sims.franka.referee.BodyReferee`: coal on
the URDF collision hulls and the block) at samples ``dt_check`` apart; the signed distance is 1-Lipschitz
in the obstacle's translation, so the clearance over continuous time is at least the sampled minimum minus
``speed_max · dt_check / 2``, the bound this module reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from runtime.errors import InvalidParameterError
from sims.franka.referee import BodyReferee
from sims.franka.scenario import Scenario


@dataclass(frozen=True)
class Avoidability:
    """Result of the hold witness.

    Attributes
    ----------
    avoidable : bool
        The lower bound on the hold clearance is > 0.
    clearance : float
        Lower bound on every body's distance to every obstacle over [0, duration] with the arm held at
        q0 [m] (≤ 0: not certified).
    closest_body, closest_obstacle : str
        Where the sampled minimum is.
    """

    avoidable: bool
    clearance: float
    closest_body: str
    closest_obstacle: str

    def as_dict(self) -> dict[str, Any]:
        return {"avoidable": self.avoidable, "hold_clearance": self.clearance,
                "hold_closest": f"{self.closest_body}/{self.closest_obstacle}"}


def check_avoidable(sc: Scenario, dt_check: float = 0.01) -> Avoidability:
    """The hold witness of the module docstring for scenario ``sc``.

    Raises
    ------
    InvalidParameterError
        ``dt_check`` is not a finite number > 0.
    """
    if not (isinstance(dt_check, (int, float)) and np.isfinite(dt_check) and dt_check > 0):
        raise InvalidParameterError("dt_check must be a finite number > 0 [s]", dt_check=dt_check)
    n = int(np.ceil(sc.duration / dt_check)) + 1
    t = np.linspace(0.0, sc.duration, n)
    step = t[1] - t[0] if n > 1 else 0.0
    q = np.repeat(sc.q0[None, :], n, axis=0)
    best = (np.inf, "", "")
    for o in sc.obstacle_list:
        states = [o.state(float(tk)) for tk in t]
        pos = np.array([s.position for s in states])
        speed = max(float(np.linalg.norm(s.velocity)) for s in states)
        d = BodyReferee(sc.block.size, o.size).trajectory(q, pos, np.eye(3))
        k, j = np.unravel_index(int(np.argmin(d.distance)), d.distance.shape)
        bound = float(d.distance[k, j]) - 0.5 * speed * step
        if bound < best[0]:
            best = (bound, d.bodies[j], o.name)
    return Avoidability(bool(best[0] > 0.0), float(best[0]), best[1], best[2])
