"""The scenario sections both simulations share: CBF, QP and trigger configs, and the scenario base class.

One set of defaults for both sims lives here (the field defaults); a value a shipped scenario needs other
than the default is written in its JSON file. Field meanings, units and paper equations are in the class
docstrings (the JSON files carry data only).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar

from runtime.barriers.barrier import Alpha0Schedule
from runtime.barriers.cbf2d import DEFAULT_SMOOTHING
from runtime.barriers.kinks import MAX_ANGLE as MAX_KINK_ANGLE
from runtime.barriers.trigger import TRIGGERS
from runtime.geometry.hull import DEFAULT_REL_TOL
from runtime.solver.min_scaling import PADDINGS, lse_offset
from sims.config.files import merge, read_scenario
from sims.config.validate import ScenarioError, Vector, build, choice, number, vector

S = TypeVar("S", bound="ScenarioBase")


@dataclass(frozen=True, kw_only=True)
class TriggerConfig:
    """Where the DP-CBF constraint is imposed (:mod:`runtime.barriers.trigger`), JSON section ``trigger``.

    Attributes
    ----------
    mode : {"centroid", "latched"}
        ``"centroid"``: eq. 36 as printed, imposed while the centroids approach. ``"latched"`` (deviation):
        also imposed while d_min decreases, and kept until the obstacle is left behind in both senses.
    release_cosine : float
        The latch releases only where cos(x_rel, v_rel) > this value (dimensionless, in [−1, 1]).
    release_speed : float
        ... and where d_min grows faster than this [m/s] (≥ 0).
    """

    mode: str = choice(TRIGGERS, default="centroid")
    release_cosine: float = number(0.3, ge=-1.0, le=1.0)
    release_speed: float = number(0.01, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class CbfConfig:
    """Options of the DP-CBF h = α* − α0 common to 2D and 3D, JSON section ``cbf``.

    Attributes
    ----------
    tau : float
        Decay τ [1/m] of α0 = exp(−τ d_min) + δ (eq. 37), > 0.
    delta : float or None
        Offset δ ≥ 0 of eq. 37 (dimensionless). None: the LogSumExp containment offset of the barrier
        (ln(N)/κ, eq. 22, in 3D; 0 in 2D, where the projections are exact segments, eq. 42).
    v_floor : float
        Speed floor [m/s] on |v_rel| below which the trigger of eq. 36 is off (no default: the 2D and 3D
        barriers have different ones).
    alpha0_rate : {"analytic", "finite_difference"}
        α̇0 from the chain rule of eq. 37, or by the finite difference of eq. 38.
    gradients : {"auto", "when_active", "always"}
        When the barrier computes ∂α*/∂x: ``"auto"`` is ``"always"`` with the latched trigger (which
        imposes h where eq. 36 is off) and ``"when_active"`` otherwise.
    """

    tau: float = number(gt=0.0)
    delta: float | None = number(None, ge=0.0)
    v_floor: float = number(gt=0.0)
    alpha0_rate: Literal["analytic", "finite_difference"] = "analytic"
    gradients: Literal["auto", "when_active", "always"] = "auto"

    def gradient_mode(self, trigger: TriggerConfig) -> Literal["when_active", "always"]:
        """The runtime's ``gradients`` option for this trigger (``"auto"`` resolved)."""
        if self.gradients == "auto":
            return "always" if trigger.mode == "latched" else "when_active"
        return self.gradients

    def _schedule(self, lse_delta: float) -> Alpha0Schedule:
        return Alpha0Schedule(tau=self.tau, delta=lse_delta if self.delta is None else self.delta)


@dataclass(frozen=True, kw_only=True)
class PlanarCbfConfig(CbfConfig):
    """2D DP-CBF options (eq. 42, ``runtime.barriers.cbf2d``); the fields of :class:`CbfConfig` and:

    Attributes
    ----------
    smoothing : float
        ε [m] of the smoothed centre distance in eq. 42, > 0. There is no κ: the 2D projections are
        segments and eq. 42 is exact.
    couple_heading_rate : bool
        α̇0 taken at the commanded heading rate (its ω_A term moved into L_g h) rather than at the previous
        command (eq. 40 as printed; default false). A departure: ``runtime.barriers.cbf2d``.
    """

    smoothing: float = number(DEFAULT_SMOOTHING, gt=0.0)
    couple_heading_rate: bool = False

    @property
    def alpha0(self) -> Alpha0Schedule:
        """α0 schedule of eq. 37; δ defaults to 0 (exact segments, no LogSumExp offset)."""
        return self._schedule(0.0)


@dataclass(frozen=True, kw_only=True)
class SpatialCbfConfig(CbfConfig):
    """3D DP-CBF options (eqs. 33–36, ``runtime.barriers.cbf3d``); the fields of :class:`CbfConfig` and:

    Attributes
    ----------
    kappa : float
        LogSumExp sharpness κ of the projected polygons (eq. 23) [1/m after normalisation], > 0.
    hull_tol : float
        Merge tolerance of the projected outlines (``runtime.geometry.hull.outline``), > 0.
    padding : {"uniform", "weighted"}
        LogSumExp padding of the projected outlines (``runtime.barriers.cbf3d``): the paper's eq. 23, or
        edge-length-weighted (containment offset 0, α* continuous through outline vertex changes).
    h_margin : float
        Tightening ε ≥ 0 of the CBF-QP row: the condition of eq. 41 is imposed on h − ε (deviation).
    kink_angle : float
        Window [rad] around a switching direction (v_rel parallel to a face) in which each one-sided
        gradient of α* gets a CBF-QP row of its own (``runtime.barriers.kinks``); 0 = off (the paper).
    """

    kappa: float = number(gt=0.0)
    hull_tol: float = number(DEFAULT_REL_TOL, gt=0.0)
    padding: str = choice(PADDINGS, default="uniform")
    h_margin: float = number(0.0, ge=0.0)
    kink_angle: float = number(0.0, ge=0.0, le=MAX_KINK_ANGLE)

    def alpha0(self, n_vertices: int) -> Alpha0Schedule:
        """α0 schedule of eq. 37; δ defaults to lse_offset(n_vertices, κ, padding): ln(N)/κ (eq. 22), or 0.

        ``n_vertices`` is the vertex count of the largest projected hull (6 for a box).
        """
        return self._schedule(lse_offset(n_vertices, self.kappa, self.padding))


@dataclass(frozen=True, kw_only=True)
class QpConfig:
    """CBF-QP options common to both sims (eqs. 40–41, ``runtime.control``), JSON section ``qp``.

    Attributes
    ----------
    gamma : float
        Γ(h) = γ h [1/s] of the CBF condition ḣ ≥ −Γ(h) (eqs. 3, 41), > 0.
    weights : (m,) array
        Diagonal of W in ‖u − u_ref‖²_W (dimensionless, > 0); m = number of inputs.
    slack_linear, slack_quadratic : float
        ρ1, ρ2 > 0 of the relaxed QP's cost ρ1 Σs + ρ2 Σs².
    """

    gamma: float = number(gt=0.0)
    weights: Vector = vector(None, gt=0.0)
    slack_linear: float = number(gt=0.0)
    slack_quadratic: float = number(gt=0.0)


@dataclass(frozen=True, kw_only=True)
class ScenarioBase:
    """Top level of a scenario file; each sim adds its robot, task and obstacle sections.

    Attributes
    ----------
    description : str
        What the scenario shows (free text).
    dt : float
        Fixed control and integration step [s], > 0.
    duration : float
        Length of the run [s], > 0.
    cbf : CbfConfig
    qp : QpConfig
    trigger : TriggerConfig
        Optional; the defaults are eq. 36 (``"centroid"``).
    """

    description: str = ""
    dt: float = number(gt=0.0)
    duration: float = number(gt=0.0)
    cbf: CbfConfig
    qp: QpConfig
    trigger: TriggerConfig = dataclasses.field(default_factory=TriggerConfig)

    @property
    def steps(self) -> int:
        """Number of control steps, duration / dt rounded."""
        return int(round(self.duration / self.dt))

    @property
    def gradients(self) -> Literal["when_active", "always"]:
        """The barrier's ``gradients`` option (see :attr:`CbfConfig.gradients`)."""
        return self.cbf.gradient_mode(self.trigger)

    def check(self, path: str) -> None:
        """Rules across sections: the latched trigger needs the gradients where eq. 36 is off."""
        if self.trigger.mode == "latched" and self.cbf.gradients == "when_active":
            where = f"{path}.cbf.gradients" if path else "cbf.gradients"
            raise ScenarioError(where, "must be 'always' or 'auto' with trigger.mode 'latched'",
                                self.cbf.gradients)

    @classmethod
    def load(cls: type[S], path: Path | str, *, duration: float | None = None) -> S:
        """Read (``extends`` resolved, :mod:`sims.config.files`) and validate a scenario file.

        ``duration`` [s] overrides the file's value (validated like it).
        """
        data: dict[str, Any] = read_scenario(path)
        if duration is not None:
            data = merge(data, {"duration": duration})
        return build(cls, data, file=str(path))
