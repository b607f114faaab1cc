"""External contacts: point forces on links, their time profiles and schedule (eqs. 18-19).

A :class:`PointForce` acts at a point fixed on a link (or any frame), given
by an offset in the link's axes, with a force expressed in the world frame.
Its joint torque is ``tau_ext = J_p(q)^T F_ext`` (eq. 19) with ``J_p`` the
point's positional Jacobian from Pinocchio. Forces act on the open interval
``start < t < end``, as in the report's model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .._checks import as_torque
from ..errors import ModelError, ParameterError, ScheduleError
from ..model.points import LinkPoint, PointSet
from ..model.robot import ElasticRobot
from .protocols import PlantExternalTorque

__all__ = ["PointForce", "ContactSchedule", "report_contacts"]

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
        labels = contact_labels(items)
        twice = sorted({lab for lab in labels if labels.count(lab) > 1})
        if twice:
            raise ScheduleError(
                f"contact label(s) {', '.join(map(repr, twice))} used more than once: each contact's log "
                "columns and summary are named by its label",
                twice,
            )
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

    Each contact point is a :class:`~elasticjoint.model.points.LinkPoint` of one
    private copy of the Pinocchio model (the link's frame moved by the
    offset), so that its positional Jacobian is one Pinocchio call.
    """

    def __init__(self, schedule: ContactSchedule, robot: ElasticRobot) -> None:
        self.schedule = schedule
        self.robot = robot
        points = PointSet(robot)
        for i, c in enumerate(schedule.contacts):
            try:
                points.add(c.link, c.offset, name=f"contact_{i}_{c.label or c.link}")
            except ModelError as exc:
                raise ScheduleError(f"contact {c.label or c.link!r}: {exc}", c.link) from exc
        self.points = points
        self._items = tuple(
            (c.start, c.end, c.profile == "ramp", np.asarray(c.force), p)
            for c, p in zip(schedule.contacts, points.points, strict=True)
        )
        self._zeros = np.zeros(robot.n)
        self._zeros.setflags(write=False)

    def terms(self) -> tuple[tuple[float, float, bool, np.ndarray, LinkPoint], ...]:
        """Per contact ``(start, end, is_ramp, force [N], point)``."""
        return self._items

    def active_between(self, t0: float, t1: float) -> bool:
        """True if some contact acts at some time in ``[t0, t1)`` (or at ``t0`` when equal)."""
        if t1 <= t0:
            return any(c.active(t0) for c in self.schedule.contacts)
        return any(c.start < t1 and c.end > t0 for c in self.schedule.contacts)

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
        """External joint torque ``sum_i J_i(q)^T F_i(t)`` [Nm] at time ``t``."""
        tau = None
        for start, end, ramp, force, point in self._items:
            if start < t < end:
                f = force * ((t - start) / (end - start)) if ramp else force
                term = f @ point.jacobian(q)
                tau = term if tau is None else tau + term
        return self._zeros if tau is None else tau

    def points_and_forces(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per contact, its world point [m] and force [N] at ``(t, q)``, shapes (m, 3) each.

        A contact that is not acting has zero force (its point is still given).
        """
        points = self.points.positions(q)
        forces = np.array([c.value(t) for c in self.schedule.contacts]).reshape(-1, 3)
        return points, forces


class PointForceTorque:
    """The joint torque of one run's contact schedule, arranged for the plant loop.

    The same numbers as :class:`BoundSchedule` (its points, the same
    operations), arranged so that a plant step pays only for the contacts
    that can act: :meth:`for_period` returns, for a control period, a
    function of ``(t, q)`` over just those contacts, or None when none can act.

    Args:
        schedule: a :class:`BoundSchedule`, or a :class:`ContactSchedule` with ``robot``.
        robot: the robot to bind a schedule to.
    """

    def __init__(self, schedule: BoundSchedule | ContactSchedule, robot: ElasticRobot | None = None) -> None:
        if not isinstance(schedule, BoundSchedule):
            if robot is None:
                raise ParameterError("robot", None, "is needed to bind a ContactSchedule")
            schedule = schedule.bind(robot)
        self.contacts = tuple(schedule.schedule)
        self.model, self.data = schedule.points.model, schedule.points.data
        self.items = tuple((s, e, ramp, f, p.frame_id) for s, e, ramp, f, p in schedule.terms())
        self.zeros = np.zeros(schedule.robot.n)
        self.zeros.setflags(write=False)
        self._functions: dict[tuple[int, ...], Callable[[float, np.ndarray], np.ndarray]] = {}

    def active_between(self, t0: float, t1: float) -> bool:
        """True if some contact acts at some time in ``[t0, t1)`` (or at ``t0`` when equal)."""
        if t1 <= t0:
            return any(start < t0 < end for start, end, *_ in self.items)
        return any(start < t1 and end > t0 for start, end, *_ in self.items)

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
        """External joint torque [Nm] at time ``t`` and link position ``q``."""
        return self._function(tuple(range(len(self.items))))(t, q)

    def for_period(self, t0: float, t1: float) -> Callable[[float, np.ndarray], np.ndarray] | None:
        """``(t, q) -> tau_ext`` over the contacts acting somewhere in ``[t0, t1)``, or None."""
        key = tuple(i for i, it in enumerate(self.items) if it[0] < t1 and it[1] > t0)
        return self._function(key) if key else None

    def periods(self, times: np.ndarray, period: float) -> list[Callable[[float, np.ndarray], np.ndarray] | None]:
        """:meth:`for_period` for every period ``[t_k, t_k + period)`` of the sample times."""
        times = np.asarray(times, dtype=float)
        if not self.items:
            return [None] * times.size
        acting = np.stack([(start < times + period) & (end > times) for start, end, *_ in self.items], axis=1)
        out: list[Callable[[float, np.ndarray], np.ndarray] | None] = []
        for row in acting.tolist():
            key = tuple(i for i, on in enumerate(row) if on)
            out.append(self._function(key) if key else None)
        return out

    def _function(self, key: tuple[int, ...]) -> Callable[[float, np.ndarray], np.ndarray]:
        fn = self._functions.get(key)
        if fn is None:
            fn = self._functions[key] = self._make(tuple(self.items[i] for i in key))
        return fn

    def _make(self, items: tuple) -> Callable[[float, np.ndarray], np.ndarray]:
        model, data, zeros = self.model, self.data, self.zeros
        jacobian, frame = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        if len(items) == 1:
            start, end, ramp, force, fid = items[0]
            if not ramp:

                def constant(t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
                    if start < t < end:
                        return force.dot(jacobian(model, data, q, fid, frame)[:3])
                    return zeros

                return constant
            span = end - start

            def ramped(t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
                if start < t < end:
                    return (force * ((t - start) / span)).dot(jacobian(model, data, q, fid, frame)[:3])
                return zeros

            return ramped

        def several(t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
            tau = None
            for start, end, ramp, force, fid in items:
                if start < t < end:
                    J = jacobian(model, data, q, fid, frame)
                    f = force * ((t - start) / (end - start)) if ramp else force
                    term = f.dot(J[:3])
                    tau = term if tau is None else tau + term
            return zeros if tau is None else tau

        return several


class _PointMassTorque:
    """``J_p(q)^T F`` for a batch of ``q``: the generalized gravity of a unit point mass at ``p``, gravity ``-F``.

    One ``rneaInParallel`` call gives it for every variant (Pinocchio has no batched Jacobian).
    """

    def __init__(self, robot: ElasticRobot, link: str, offset: Sequence[float], force: np.ndarray, threads: int):
        model = robot.model.copy()
        frame = model.frames[robot.frame_id(link)]
        point = frame.placement.act(np.asarray(offset, dtype=float))  # in the parent joint's frame
        for j in range(model.njoints):
            model.inertias[j] = pin.Inertia.Zero()
        model.inertias[frame.parentJoint] = pin.Inertia(1.0, point, np.zeros((3, 3)))
        model.gravity = pin.Motion(-np.asarray(force, dtype=float), np.zeros(3))
        self.pool = pin.ModelPool(model, max(threads, 1))
        self.threads = threads

    def __call__(self, q: np.ndarray, out: np.ndarray, zeros: np.ndarray) -> None:
        """Write ``J^T F`` for the rows of ``q`` (m, n) into ``out`` (m, n), C-contiguous."""
        pin.rneaInParallel(self.threads, self.pool, q.T, zeros.T, zeros.T, out.T)




def resolve_external(external: Any, robot: ElasticRobot) -> tuple[PlantExternalTorque | None, Any]:
    """``simulate``'s ``external`` as (callable ``(t, q, dq) -> tau_ext`` or None, activity test or None).

    A callable ``(t, q) -> tau_ext`` is called with the link position; one with
    the attribute ``uses_velocity = True`` as ``(t, q, dq)``, with the link
    velocity too (a contact with damping, say). A bound schedule is returned as it is.

    Raises:
        ParameterError: a constant that is not ``n`` finite torques.
    """
    if external is None:
        return None, None
    if hasattr(external, "bind"):
        external = external.bind(robot)
    active = getattr(external, "active_between", None)
    if isinstance(external, BoundSchedule):
        return external, active
    if callable(external):
        return _checked(external, robot.n, bool(getattr(external, "uses_velocity", False))), active
    const = np.asarray(external, dtype=float)
    if const.shape != (robot.n,) or not np.all(np.isfinite(const)):
        raise ParameterError("external", external, f"must be a callable or {robot.n} finite torques [Nm]")
    return (lambda t, q, dq: const), None


def _checked(fn: Callable[..., Any], n: int, uses_velocity: bool) -> PlantExternalTorque:
    """``fn`` as ``(t, q, dq) -> tau_ext``, every value checked: n finite torques, else SimulationError."""
    name = getattr(fn, "__qualname__", None) or type(fn).__name__

    def checked(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        value = fn(t, q, dq) if uses_velocity else fn(t, q)
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,):
            if math.isfinite(value.dot(value)):
                return value
        return as_torque(value, n, f"the external torque {name}", t)

    return checked


class ContactTorques:
    """The external joint torques of ``V`` variants, as one stage of the simulation loop.

    Args:
        externals: each variant's ``external`` argument of ``simulate`` (None, a
            constant, a callable ``(t, q) -> tau_ext``, a schedule to bind).
        robots: each variant's robot.
        threads: threads of Pinocchio's parallel RNEA (batches).

    A contact schedule is evaluated for one variant with its points'
    Jacobians (:class:`PointForceTorque`), for several variants sharing a
    schedule with one batched RNEA per acting contact; any other callable is
    called variant by variant, with that variant's ``(n,)`` link position.
    """

    def __init__(self, externals: Sequence[Any], robots: Sequence[ElasticRobot], threads: int = 1) -> None:
        self.V, self.n = len(robots), robots[0].n
        resolved = [resolve_external(e, r) for e, r in zip(externals, robots, strict=True)]
        self.single = self.V == 1
        self.any = any(fn is not None for fn, _ in resolved)
        self._zeros = np.zeros((self.V, self.n))
        self._extra = np.zeros((self.V, self.n))
        self._out = np.zeros((self.V, self.n))
        if self.single:
            fn, active = resolved[0]
            self._fast = PointForceTorque(fn) if isinstance(fn, BoundSchedule) else None
            self._fn, self._active = fn, active
            return
        groups: dict[tuple, list[int]] = {}
        self.generic: list[tuple[int, PlantExternalTorque, Any]] = []
        for i, (fn, active) in enumerate(resolved):
            if fn is None:
                continue
            if isinstance(fn, BoundSchedule):
                groups.setdefault(tuple(fn.schedule.contacts), []).append(i)
            else:
                self.generic.append((i, fn, active))
        cache: dict[tuple, _PointMassTorque] = {}
        self.groups = []
        for contacts, rows in groups.items():
            terms = []
            for c in contacts:
                key = (c.link, c.offset, c.force)
                if key not in cache:
                    cache[key] = _PointMassTorque(robots[rows[0]], c.link, c.offset, np.asarray(c.force), threads)
                terms.append((c.start, c.end, c.profile == "ramp", cache[key]))
            idx = None if len(rows) == self.V else np.array(rows)
            m = len(rows)
            self.groups.append((idx, terms, np.zeros((m, self.n)), np.zeros((m, self.n)), np.zeros((m, self.n))))

    # ----------------------------------------------------------- one variant
    def _single_period(self, t0: float, t1: float) -> PlantExternalTorque | None:
        if self._fast is not None:
            return self._fast.for_period(t0, t1)
        fn, active = self._fn, self._active
        if fn is None or (active is not None and not active(t0, t1)):
            return None
        return fn

    # -------------------------------------------------------------- the stage
    def period(self, t0: float, t1: float) -> PlantExternalTorque | None:
        """``(t, q) -> tau_ext`` over what may act in ``[t0, t1)``, or None when nothing can.

        One variant: ``q`` and the result are (n,); a batch: (V, n).
        """
        if not self.any:
            return None
        if self.single:
            return self._single_period(t0, t1)
        acting = [
            (idx, [tm for tm in terms if tm[0] < t1 and tm[1] > t0], acc, term, zeros)
            for idx, terms, acc, term, zeros in self.groups
        ]
        acting = [g for g in acting if g[1]]
        generic = [(i, fn) for i, fn, active in self.generic if active is None or active(t0, t1)]
        if not acting and not generic:
            return None
        out = self._out
        if len(acting) == 1 and acting[0][0] is None and not generic:  # one schedule for every variant
            only = acting[0][1]
            extra, zeros = self._extra, self._zeros

            def evaluate_only(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
                first = True
                for start, end, ramp, torque in only:
                    if start < t < end:
                        target = out if first else extra
                        torque(q, target, zeros)
                        if ramp:
                            target *= (t - start) / (end - start)
                        if not first:
                            np.add(out, target, out=out)
                        first = False
                if first:
                    out[...] = 0.0
                return out

            return evaluate_only

        def evaluate(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
            out[...] = 0.0
            for idx, terms, acc, term, zeros in acting:
                self._group(t, q, idx, terms, acc, term, zeros, out)
            for i, fn in generic:
                out[i] = fn(t, q[i].copy(), dq[i].copy())
            return out

        return evaluate

    def at_sample(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray | None:
        """The logged ``tau_ext`` at a control instant (a contact acting at ``t`` itself), or None for zero."""
        if not self.any:
            return None
        if self.single:
            if self._fast is not None:
                return self._fast(t, q) if self._fast.active_between(t, t) else None
            fn, active = self._fn, self._active
            return fn(t, q, dq) if active is None or active(t, t) else None
        out = np.zeros((self.V, self.n))
        for idx, terms, acc, term, zeros in self.groups:
            self._group(t, q, idx, terms, acc, term, zeros, out)
        for i, fn, active in self.generic:
            if active is None or active(t, t):
                out[i] = fn(t, q[i].copy(), dq[i].copy())
        return out

    @staticmethod
    def _group(t, q, idx, terms, acc, term, zeros, out) -> None:  # noqa: ANN001
        first = True
        for start, end, ramp, torque in terms:
            if start < t < end:
                torque(q if idx is None else q[idx], term, zeros)
                if ramp:
                    term *= (t - start) / (end - start)
                if first:
                    acc[...] = term
                    first = False
                else:
                    acc += term
        if not first:
            if idx is None:
                out += acc
            else:
                out[idx] += acc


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


def contact_force_series(contact: PointForce, t: np.ndarray) -> np.ndarray:
    """:meth:`PointForce.value` at every time of ``t``: (N, 3) [N], zero where it does not act."""
    t = np.asarray(t, dtype=float)
    active = (contact.start < t) & (t < contact.end)
    scale = active.astype(float)
    if contact.profile == "ramp":
        scale = np.where(active, (t - contact.start) / (contact.end - contact.start), 0.0)
    return scale[:, None] * np.asarray(contact.force)[None, :]


def contact_labels(schedule: Sequence[PointForce] | ContactSchedule) -> list[str]:
    """Each contact's label, or ``c<i>`` (1-based) for one without: the names of its log columns."""
    return [c.label or f"c{i + 1}" for i, c in enumerate(schedule)]

