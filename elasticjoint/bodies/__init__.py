"""Human-body contacts as compliant bodies, the reactions they call for, and their classification.

The collision event pipeline after identification: the struck body pushes
back (:mod:`~elasticjoint.bodies.body_contact`, with the ISO/TS 15066 body model
of :mod:`~elasticjoint.bodies.regions` and the shapes of
:mod:`~elasticjoint.bodies.obstacle`), the robot reacts
(:mod:`~elasticjoint.bodies.reactions`), the event is classified
(:mod:`~elasticjoint.bodies.classification`). Before the contact:
permissible speeds by power and force limiting from the robot's reflected
mass (:mod:`~elasticjoint.bodies.speed_limits`). The experiments are scenarios
(:mod:`~elasticjoint.bodies.scenarios`) run by the one runner; :mod:`~elasticjoint.bodies.outcome`
summarises them and :mod:`~elasticjoint.bodies.outputs` writes their figures and replays.
"""

from __future__ import annotations

from .body_contact import BodyContact
from .classification import Classification, ClassificationRules
from .obstacle import Box, Capsule, Obstacle, Sphere
from .outcome import BodyOutcome, body_contact_row
from .reactions import REACTIONS, ReactionController
from .regions import BODY_REGIONS, BodyRegion, body_region
from .scenarios import BODY_SCENARIO_NAMES, body_scenario, body_scenarios, run_body_scenarios
from .speed_limits import (
    LinkSpeedLimit,
    SurfaceSpeedLimits,
    link_speed_limits,
    permissible_speed,
    reflected_mass,
)

__all__ = [
    "BODY_REGIONS",
    "BodyRegion",
    "body_region",
    "Obstacle",
    "Sphere",
    "Capsule",
    "Box",
    "BodyContact",
    "REACTIONS",
    "ReactionController",
    "Classification",
    "ClassificationRules",
    "body_scenario",
    "body_scenarios",
    "BODY_SCENARIO_NAMES",
    "run_body_scenarios",
    "BodyOutcome",
    "body_contact_row",
    "reflected_mass",
    "permissible_speed",
    "link_speed_limits",
    "LinkSpeedLimit",
    "SurfaceSpeedLimits",
]
