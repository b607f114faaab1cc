"""Human-body contacts as compliant bodies, the reactions they call for, and their classification.

The collision event pipeline after identification: the struck body pushes
back (:mod:`~elasticjoint.bodies.body_contact`, with the ISO/TS 15066 body model
of :mod:`~elasticjoint.bodies.regions` and the shapes of
:mod:`~elasticjoint.bodies.obstacle`), the robot reacts
(:mod:`~elasticjoint.bodies.reactions`), the event is classified
(:mod:`~elasticjoint.bodies.classification`). Before the contact:
permissible speeds by power and force limiting from the robot's reflected
mass (:mod:`~elasticjoint.bodies.speed_limits`).
"""

from __future__ import annotations

from .body_contact import BodyContact, ContactLog, ContactStats, collision_model
from .obstacle import Box, Capsule, Obstacle, Sphere
from .regions import BODY_REGIONS, CONTACT_KINDS, BodyRegion, body_region, load_regions
from .speed_limits import (
    LinkSpeedLimit,
    SurfaceSpeedLimits,
    link_speed_limits,
    permissible_speed,
    reflected_mass,
)

__all__ = [
    "BODY_REGIONS",
    "CONTACT_KINDS",
    "BodyRegion",
    "body_region",
    "load_regions",
    "Sphere",
    "Capsule",
    "Box",
    "Obstacle",
    "BodyContact",
    "ContactLog",
    "ContactStats",
    "collision_model",
    "reflected_mass",
    "permissible_speed",
    "LinkSpeedLimit",
    "SurfaceSpeedLimits",
    "link_speed_limits",
]
