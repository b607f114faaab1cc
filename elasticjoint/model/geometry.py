"""The robot's URDF geometry: the one loader of its collision and visual shapes (Pinocchio's GeometryModel).

The dynamics need no geometry; the contacts with bodies, the campaigns'
contact points, the speed limits, the figures and the 3-D views do. They all
read it here, so that every consumer sees the same shapes and the same errors.
"""

from __future__ import annotations

import pinocchio as pin

from ..errors import ModelError, ParameterError
from .robot import ElasticRobot

__all__ = ["geometry_model"]

#: The URDF elements a geometry model is built from: ``<visual>`` or ``<collision>``.
GEOMETRY_KINDS = ("visual", "collision")


def geometry_model(robot: ElasticRobot, kind: str = "collision") -> pin.GeometryModel:
    """The robot's ``<collision>`` (or ``<visual>``) shapes as a Pinocchio GeometryModel on its model.

    Meshes are resolved through ``robot.package_dirs``.

    Raises:
        ParameterError: ``kind`` is neither ``"visual"`` nor ``"collision"``.
        ModelError: the robot has no URDF file, or its geometry cannot be loaded (the message names
            the file and the package directories).
    """
    if kind not in GEOMETRY_KINDS:
        raise ParameterError("kind", kind, f"must be one of {GEOMETRY_KINDS}")
    if robot.urdf_path is None:
        raise ModelError(f"robot {robot.name!r} has no URDF file to read its {kind} geometry from", robot.name)
    gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
    try:
        return pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), gtype,
                                     package_dirs=list(robot.package_dirs) or None)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(
            f"cannot load the {kind} geometry of robot {robot.name!r} from {str(robot.urdf_path)!r} "
            f"(package_dirs {list(robot.package_dirs)}): {exc}",
            robot.name,
        ) from exc
