"""One validated scenario schema for both simulations (``sims.mobile``, ``sims.franka``).

* :mod:`sims.config.validate`: typed validation of parsed JSON against frozen config dataclasses;
  :class:`ScenarioError` names the key path and the value (``cbf.kappa: must be > 0, got -1``).
* :mod:`sims.config.files`: reading a file with its ``extends`` chain (variants of a base scenario).
* :mod:`sims.config.sections`: the shared sections (``cbf``, ``qp``, ``trigger``) with the one set of
  defaults, and :class:`ScenarioBase` (``dt``, ``duration``, ``load``).

Each sim's ``scenario`` module adds its own robot, task and obstacle sections.
"""

from sims.config.files import merge, read_scenario
from sims.config.sections import (
    CbfConfig,
    PlanarCbfConfig,
    QpConfig,
    ScenarioBase,
    SpatialCbfConfig,
    TriggerConfig,
)
from sims.config.validate import ScenarioError, Vector, build, choice, number, vector

__all__ = [
    "CbfConfig", "PlanarCbfConfig", "QpConfig", "ScenarioBase", "ScenarioError", "SpatialCbfConfig",
    "TriggerConfig", "Vector", "build", "choice", "merge", "number", "read_scenario", "vector",
]
