"""A point fixed on a link: its world position and positional Jacobian, from Pinocchio.

Contacts (eq. 19, ``tau_ext = J_p(q)^T F``), the contact columns of a log and
the tool tip all need the same thing: a point at an offset, in a link's (or
frame's) axes, from that frame's origin. :class:`LinkPoint` makes it an
operational frame of a model, so that its position is one forward-kinematics
call and its Jacobian one ``computeFrameJacobian`` call, in world-aligned axes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .robot import ElasticRobot

__all__ = ["LinkPoint", "PointSet"]


class PointSet:
    """Points on the links of one robot, as operational frames of one private copy of its model.

    Args:
        robot: the robot.

    :meth:`add` returns a :class:`LinkPoint`; all points of a set share one
    model copy and one Pinocchio data (one forward-kinematics pass serves them all).
    """

    def __init__(self, robot: ElasticRobot) -> None:
        self.robot = robot
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self.points: list[LinkPoint] = []

    def add(self, link: str, offset: Sequence[float] = (0.0, 0.0, 0.0), name: str = "") -> LinkPoint:
        """A point at ``offset`` [m] in the axes of the link or frame ``link``.

        Raises:
            ModelError: the robot has no link or frame of that name.
        """
        link_id = self.robot.frame_id(link)  # ModelError naming the link
        offset_arr = np.asarray(offset, dtype=float)
        if offset_arr.shape != (3,) or not np.all(np.isfinite(offset_arr)):
            raise ModelError(f"offset {offset!r} of a point on {link!r}: must be 3 finite numbers [m]", offset)
        frame = self.model.frames[link_id]
        placement = frame.placement * pin.SE3(np.eye(3), offset_arr)
        label = name or f"point_{len(self.points)}_{link}"
        fid = self.model.addFrame(pin.Frame(label, frame.parentJoint, link_id, placement, pin.FrameType.OP_FRAME), False)
        self.data = self.model.createData()  # sized for the new frame
        point = LinkPoint(self, link, tuple(float(x) for x in offset_arr), fid)
        self.points.append(point)
        return point

    def positions(self, q: np.ndarray) -> np.ndarray:
        """World positions [m] of every point of the set at ``q``, (m, 3)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMf[p.frame_id].translation for p in self.points]).reshape(-1, 3)


class LinkPoint:
    """A point fixed on a link (made by :meth:`PointSet.add`, or :meth:`on`).

    Attributes:
        link: the link or frame it is fixed to.
        offset: its position in that frame's axes [m].
        frame_id: its operational frame in the set's model.
    """

    def __init__(self, owner: PointSet, link: str, offset: tuple[float, float, float], frame_id: int) -> None:
        self.owner = owner
        self.link = link
        self.offset = offset
        self.frame_id = frame_id

    @classmethod
    def on(cls, robot: ElasticRobot, link: str, offset: Sequence[float] = (0.0, 0.0, 0.0)) -> LinkPoint:
        """A point with a point set of its own."""
        return PointSet(robot).add(link, offset)

    def position(self, q: np.ndarray) -> np.ndarray:
        """World position [m] at link position ``q``."""
        s = self.owner
        pin.framesForwardKinematics(s.model, s.data, q)
        return s.data.oMf[self.frame_id].translation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Positional Jacobian (3, n) in world axes: the point's velocity is ``J dq``."""
        s = self.owner
        return pin.computeFrameJacobian(s.model, s.data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]

    def position_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position [m], Jacobian (3, n)) with one kinematics pass."""
        J = self.jacobian(q)
        return self.owner.data.oMf[self.frame_id].translation.copy(), J

    def torque(self, q: np.ndarray, force: np.ndarray) -> np.ndarray:
        """The joint torque ``J(q)^T F`` [Nm] of a world force ``F`` [N] at the point (eq. 19)."""
        return np.asarray(force, dtype=float).dot(self.jacobian(q))
