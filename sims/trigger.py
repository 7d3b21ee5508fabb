"""Compatibility alias: the latched trigger lives in :mod:`runtime.barriers.trigger` (public runtime API)."""

from runtime.barriers.trigger import (
    TRIGGERS,
    LatchedBarrier,
    centroid_cosine,
    distance_rate,
    extended_trigger,
)

__all__ = ["TRIGGERS", "LatchedBarrier", "centroid_cosine", "distance_rate", "extended_trigger"]
