"""Collision monitors: residual signals computed sample by sample, and detectors."""

from .detector import Event, ThresholdDetector, find_events
from .energy import ELASTIC_SOURCES, FRICTION_SIGNS, EnergyResidual
from .momentum import (
    DEFAULT_MOMENTUM_GAIN,
    MOMENTUM_VARIANTS,
    MomentumResidual,
    isolate,
    isolate_series,
    signal_names,
)
from .rules import (
    AllOf,
    AnyOf,
    Rule,
    RuleDetector,
    RuleEvent,
    RuleResult,
    Threshold,
    all_of,
    any_of,
    detect,
    energy_rule,
    expand_signals,
    momentum_rule,
)
from .torque_level import TorqueLevel

__all__ = [
    "EnergyResidual",
    "FRICTION_SIGNS",
    "ELASTIC_SOURCES",
    "Event",
    "ThresholdDetector",
    "find_events",
    "MomentumResidual",
    "TorqueLevel",
    "MOMENTUM_VARIANTS",
    "DEFAULT_MOMENTUM_GAIN",
    "signal_names",
    "isolate",
    "isolate_series",
    "Rule",
    "Threshold",
    "AnyOf",
    "AllOf",
    "any_of",
    "all_of",
    "energy_rule",
    "momentum_rule",
    "RuleEvent",
    "RuleResult",
    "RuleDetector",
    "detect",
    "expand_signals",
]
