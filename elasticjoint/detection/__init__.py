"""From residuals to decisions: events, rules, thresholds, which link was hit and with what force.

* :mod:`~elasticjoint.detection.events`: threshold crossings merged into events (the one event merger).
* :mod:`~elasticjoint.detection.rules`: detectors as rules over several signals (any-of, all-of).
* :mod:`~elasticjoint.detection.thresholds`: thresholds for a false-alarm rate by extreme-value fits.
* :mod:`~elasticjoint.detection.isolation`: the struck link from the momentum residual.
* :mod:`~elasticjoint.detection.identification`: the contact force and point.
"""

from __future__ import annotations

from .events import Event, ThresholdDetector, episodes, find_events, quiet_mask
from .identification import ContactEstimate, contact_force, locate_contact
from .isolation import isolate, isolate_series
from .rules import RuleDetector, Threshold, all_of, any_of, detect, energy_rule, momentum_rule
from .thresholds import ThresholdFit, block_maxima, fit_threshold, window_maxima

__all__ = [
    "Event",
    "ThresholdDetector",
    "find_events",
    "episodes",
    "quiet_mask",
    "Threshold",
    "any_of",
    "all_of",
    "energy_rule",
    "momentum_rule",
    "detect",
    "RuleDetector",
    "isolate",
    "isolate_series",
    "contact_force",
    "locate_contact",
    "ContactEstimate",
    "ThresholdFit",
    "fit_threshold",
    "window_maxima",
    "block_maxima",
]
