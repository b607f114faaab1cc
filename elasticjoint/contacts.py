"""External contacts: point forces on links, their time profiles and schedule (eqs. 18-19).

A :class:`PointForce` acts at a point fixed on a link (or any frame), given
by an offset in the link's axes, with a force expressed in the world frame.
Its joint torque is ``tau_ext = J_p(q)^T F_ext`` (eq. 19) with ``J_p`` the
point's positional Jacobian from Pinocchio. Forces act on the open interval
``start < t < end``, as in the report's model.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .errors import ModelError, ScheduleError
from .robot import ElasticRobot

__all__ = ["PointForce", "ContactSchedule", "BoundSchedule", "PROFILES", "report_contacts", "contact_labels"]

#: Time profiles of a point force.
PROFILES = ("constant", "ramp")


@dataclass(frozen=True)
class PointForce:
    """A force on a point of a link, active for ``start < t < end``.

    Args:
        link: the link or frame the point is fixed to.
        force: the force in world axes [N]. For ``profile="ramp"`` the force
            grows linearly from zero at ``start`` to ``force`` at ``end``.
        start, end: the interval [s].
        offset: the point in the link's axes, from the link frame's origin [m].
        profile: ``"constant"`` or ``"ramp"``.
        label: a name for plots and summaries (the report's phase letter).
    """

    link: str
    force: tuple[float, float, float]
    start: float
    end: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    profile: str = "constant"
    label: str = ""

    def __post_init__(self) -> None:
        f = np.asarray(self.force, dtype=float)
        o = np.asarray(self.offset, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ScheduleError(f"force {self.force!r}: must be 3 finite numbers [N]", self.force)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ScheduleError(f"offset {self.offset!r}: must be 3 finite numbers [m]", self.offset)
        if not (np.isfinite(self.start) and np.isfinite(self.end)) or self.end <= self.start:
            raise ScheduleError(
                f"interval ({self.start!r}, {self.end!r}) of contact {self.label or self.link!r}: "
                "needs finite start < end",
                (self.start, self.end),
            )
        if self.profile not in PROFILES:
            raise ScheduleError(f"profile {self.profile!r}: must be one of {PROFILES}", self.profile)
        object.__setattr__(self, "force", tuple(float(x) for x in f))
        object.__setattr__(self, "offset", tuple(float(x) for x in o))
        object.__setattr__(self, "start", float(self.start))
        object.__setattr__(self, "end", float(self.end))

    def active(self, t: float) -> bool:
        """True on the open interval ``start < t < end``."""
        return self.start < t < self.end

    def value(self, t: float) -> np.ndarray:
        """The force at time ``t`` [N] (zero outside the interval)."""
        if not self.active(t):
            return np.zeros(3)
        f = np.asarray(self.force)
        if self.profile == "ramp":
            return f * ((t - self.start) / (self.end - self.start))
        return f.copy()


@dataclass(frozen=True)
class ContactSchedule:
    """A list of point forces; ``bind(robot)`` checks the links and returns the torque map."""

    contacts: tuple[PointForce, ...] = field(default_factory=tuple)

    def __init__(self, contacts: Iterable[PointForce] = ()) -> None:
        items = tuple(contacts)
        for c in items:
            if not isinstance(c, PointForce):
                raise ScheduleError(f"{c!r} is not a PointForce", c)
        object.__setattr__(self, "contacts", items)

    def __len__(self) -> int:
        return len(self.contacts)

    def __iter__(self) -> Iterator[PointForce]:
        return iter(self.contacts)

    def bind(self, robot: ElasticRobot) -> BoundSchedule:
        """Check every link name against ``robot`` and return the (t, q) -> tau_ext map.

        Raises:
            ScheduleError: a contact names a link or frame the robot lacks.
        """
        return BoundSchedule(self, robot)

    def intervals(self) -> list[tuple[float, float]]:
        return [(c.start, c.end) for c in self.contacts]


class BoundSchedule:
    """A schedule checked against one robot: ``(t, q) -> tau_ext`` (eq. 19).

    Each contact point becomes an operational frame of a private copy of the
    Pinocchio model (the link's frame moved by the offset), so that its
    positional Jacobian is one Pinocchio call.
    """

    def __init__(self, schedule: ContactSchedule, robot: ElasticRobot) -> None:
        self.schedule = schedule
        self.robot = robot
        model = robot.model.copy()
        ids = []
        for i, c in enumerate(schedule.contacts):
            try:
                link_id = robot.frame_id(c.link)
            except ModelError as exc:
                raise ScheduleError(f"contact {c.label or c.link!r}: {exc}", c.link) from exc
            link = model.frames[link_id]
            placement = link.placement * pin.SE3(np.eye(3), np.asarray(c.offset))
            frame = pin.Frame(
                f"contact_{i}_{c.label or c.link}", link.parentJoint, link_id, placement, pin.FrameType.OP_FRAME
            )
            ids.append(model.addFrame(frame, False))
        self._model = model
        self._data = model.createData()
        self._items = tuple(
            (c.start, c.end, c.profile == "ramp", np.asarray(c.force), fid)
            for c, fid in zip(schedule.contacts, ids, strict=True)
        )
        self._zeros = np.zeros(robot.n)
        self._zeros.setflags(write=False)

    def active_between(self, t0: float, t1: float) -> bool:
        """True if some contact acts at some time in ``[t0, t1)`` (or at ``t0`` when equal)."""
        if t1 <= t0:
            return any(c.active(t0) for c in self.schedule.contacts)
        return any(c.start < t1 and c.end > t0 for c in self.schedule.contacts)

    def __call__(self, t: float, q: np.ndarray) -> np.ndarray:
        """External joint torque ``sum_i J_i(q)^T F_i(t)`` [Nm] at time ``t``."""
        tau = None
        for start, end, ramp, force, fid in self._items:
            if start < t < end:
                J = pin.computeFrameJacobian(self._model, self._data, q, fid, pin.LOCAL_WORLD_ALIGNED)
                f = force * ((t - start) / (end - start)) if ramp else force
                term = f @ J[:3]
                tau = term if tau is None else tau + term
        return self._zeros if tau is None else tau

    def points_and_forces(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per contact, its world point [m] and force [N] at ``(t, q)``, shapes (m, 3) each.

        A contact that is not acting has zero force (its point is still given).
        """
        pin.framesForwardKinematics(self._model, self._data, q)
        points = np.array([self._data.oMf[item[4]].translation for item in self._items]).reshape(-1, 3)
        forces = np.array([c.value(t) for c in self.schedule.contacts]).reshape(-1, 3)
        return points, forces


def report_contacts(link3: str = "link3", link2: str = "link2", tip: str = "tool_tip") -> ContactSchedule:
    """The report's four contacts (eq. 18, with the signs of PARAMETERS.md).

    * B: [-30, -20, 0] N at the tool tip, 3-6 s;
    * D: [0, 0, -15] N on link 3, 0.2 m from joint 3, 12-16 s (the report's text
      says +15; its model applies -15);
    * F: 0.5 [10, -20, 0] (t - 18) N at the tool tip, 18-23 s (a ramp to [25, -50, 0] N);
    * G: [0, 0, -35] N on link 2, 0.35 m from joint 2, 26-29 s.
    """
    return ContactSchedule(
        [
            PointForce(tip, (-30.0, -20.0, 0.0), 3.0, 6.0, label="B"),
            PointForce(link3, (0.0, 0.0, -15.0), 12.0, 16.0, offset=(0.2, 0.0, 0.0), label="D"),
            PointForce(tip, (25.0, -50.0, 0.0), 18.0, 23.0, profile="ramp", label="F"),
            PointForce(link2, (0.0, 0.0, -35.0), 26.0, 29.0, offset=(0.35, 0.0, 0.0), label="G"),
        ]
    )


def contact_labels(schedule: Sequence[PointForce] | ContactSchedule) -> list[str]:
    """Each contact's label, or ``c<i>`` (1-based) for one without: the names of its log columns."""
    return [c.label or f"c{i + 1}" for i, c in enumerate(schedule)]

