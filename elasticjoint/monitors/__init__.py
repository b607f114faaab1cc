"""Collision monitors: residual signals computed sample by sample, and detectors."""

from .detector import Event, ThresholdDetector, find_events
from .energy import ELASTIC_SOURCES, FRICTION_SIGNS, EnergyResidual

__all__ = [
    "EnergyResidual",
    "FRICTION_SIGNS",
    "ELASTIC_SOURCES",
    "Event",
    "ThresholdDetector",
    "find_events",
]
