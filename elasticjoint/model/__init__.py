"""The robot: a Pinocchio model of the links plus the motor layer of the elastic joints.

* :mod:`~elasticjoint.model.robot`: :class:`ElasticRobot` (M, C, g, Jacobians and
  energies from Pinocchio; motor inertia B, stiffness K_J, damping D_J and
  friction on top), :class:`State`.
* :mod:`~elasticjoint.model.loading`: :func:`load_robot` by catalogue name or file.
* :mod:`~elasticjoint.model.catalog`: the robots shipped with the package.
* :mod:`~elasticjoint.model.sidecar`: a URDF's elastic parameters in a TOML file.
* :mod:`~elasticjoint.model.urdf_checks`: what a URDF must hold for the model.
* :mod:`~elasticjoint.model.friction`: friction laws.
* :mod:`~elasticjoint.model.energy`: mechanical energies along a log (eq. 8).
* :mod:`~elasticjoint.model.points`: points fixed on links, their positions and Jacobians.
* :mod:`~elasticjoint.model.geometry`: the URDF's collision and visual geometry.
"""

from __future__ import annotations

from .catalog import available_robots, describe_robot
from .friction import CoulombViscousFriction, FrictionModel, NoFriction, ViscousFriction
from .geometry import geometry_model
from .loading import load_robot
from .robot import ElasticRobot, PowerTerms, State
from .sidecar import Payload, Sidecar, load_sidecar

__all__ = [
    "ElasticRobot",
    "State",
    "PowerTerms",
    "load_robot",
    "available_robots",
    "describe_robot",
    "FrictionModel",
    "NoFriction",
    "ViscousFriction",
    "CoulombViscousFriction",
    "Sidecar",
    "load_sidecar",
    "Payload",
    "geometry_model",
]
