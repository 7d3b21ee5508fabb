"""Control: the CBF-QP safety filter (eqs. 6–7, 40–41) solved with OSQP, with its fallback chain.

Modules, each one concern: :mod:`~runtime.control.records` (inputs, step and solution records, statuses),
:mod:`~runtime.control.class_k` (Γ), :mod:`~runtime.control.problem` (the CBF rows of one step as a QP),
:mod:`~runtime.control.osqp_backend` (OSQP set up once, re-solved per step), :mod:`~runtime.control.refine`
(exact active-set solution), :mod:`~runtime.control.chain` (the fallback chain),
:mod:`~runtime.control.controller` (:class:`CbfQpController`).
"""

from runtime.control.chain import ChainStats, FallbackChain
from runtime.control.class_k import GammaFn, check_gamma, linear_gamma
from runtime.control.controller import CbfQpController
from runtime.control.osqp_backend import DEFAULT_OSQP_SETTINGS, OsqpBackend, OsqpResult
from runtime.control.problem import BOUND_LIMIT, CbfProblem
from runtime.control.records import (
    STATUS_BRAKE,
    STATUS_INEXACT,
    STATUS_OPTIMAL,
    STATUS_REFERENCE,
    STATUS_RELAXED,
    STATUSES,
    Barrier,
    BodyState,
    ObstacleTerm,
    QpSolution,
    Status,
    StepRecord,
)

__all__ = [
    "BOUND_LIMIT",
    "DEFAULT_OSQP_SETTINGS",
    "STATUSES",
    "STATUS_BRAKE",
    "STATUS_INEXACT",
    "STATUS_OPTIMAL",
    "STATUS_REFERENCE",
    "STATUS_RELAXED",
    "Barrier",
    "BodyState",
    "CbfProblem",
    "CbfQpController",
    "ChainStats",
    "FallbackChain",
    "GammaFn",
    "ObstacleTerm",
    "OsqpBackend",
    "OsqpResult",
    "QpSolution",
    "Status",
    "StepRecord",
    "check_gamma",
    "linear_gamma",
]
