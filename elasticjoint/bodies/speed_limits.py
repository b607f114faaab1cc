"""Permissible speeds by power and force limiting (ISO/TS 15066 Annex A) from the robot's reflected mass.

A robot point moving at speed ``v`` that strikes a free body region behaves,
along the contact direction ``u``, like two masses and a spring: the robot's
reflected mass ``m_R``, the region's effective mass ``m_H`` and its effective
spring constant ``k`` (``regions.toml``, Table A.3). With the reduced mass
``mu = (1/m_R + 1/m_H)^-1`` the energy balance of the undamped contact,
``F^2 / (2 k) = mu v^2 / 2``, gives the transient peak force ``F = v sqrt(mu k)``
and the largest relative speed whose peak stays within the permissible force
(ISO/TS 15066:2016, eq. A.6)::

    v_max = F_max / sqrt(mu k)

with ``F_max`` the region's transient permissible force where the standard
permits transient contact, the quasi-static one where it does not (skull and
forehead, face).

The robot's reflected mass at a point ``p`` fixed to a link, along a unit
direction ``u`` of the world, is Khatib's effective mass::

    m_R = 1 / (u^T J_p M(q)^-1 J_p^T u)

with ``J_p`` the point's positional Jacobian (world axes) and ``M(q)`` the
joint-space inertia (Pinocchio's CRBA), computed by a Cholesky solve. It is
``1 / (u^T Lambda^-1 u)``, not ``u^T Lambda u``, with ``Lambda = (J_p M^-1
J_p^T)^-1`` the operational-space inertia: a frictionless impact pushes along
``u`` only and leaves the point free in the other directions (the two agree
along the eigenvectors of ``Lambda``). A direction the robot cannot move the
point in (``J_p^T u = 0``) has an infinite reflected mass: the region's own
mass is then the reduced mass.

Which inertia the contact sees on an elastic-joint robot: the links', ``M(q)``
(the default). The first transient peak comes about a quarter period of the
link inertia against the body's stiffness, ``pi/2 sqrt(mu/k)``, after the onset
(a few milliseconds; docs/BODY_CONTACT.md), while the joint springs decouple
the motors from the links: the motors' momentum reaches the contact only
through the joint deflection, the less of it the softer the joints are against
the contact. ``include_motors=True`` adds the reflected motor inertias ``B`` to
the diagonal of ``M(q)``: the same robot with rigid joints, whose reflected
mass is never smaller (a lower, conservative speed limit).

Measured with the project's elastic-joint simulation (tests/bodies/test_speed_limits.py:
the tool moving at 0.3 m/s into an undamped sphere with a forehead's stiffness),
the peak force exceeds the link-side value ``v sqrt(mu k)`` by 0.3 % on the 3R
against a free head (1.7 % clamped), where the rigid-joint value is 4.6 % (13 %)
above it; on the Panda (joint stiffnesses 1e4 and 5e3 Nm/rad), its hand against
a free head, by 8.5 %, where the rigid-joint value is 39 % above. The link-side
value is the closer estimate, not an upper bound: the stiffer the joints
against the contact, the more of the motors' inertia the peak sees (on a link
and a motor joined by a joint spring, with the motor's inertia at the point
0.27 of the link's, the first peak is 1 % above the link-side value for a joint
spring at the point of 0.15 times the contact stiffness, 7 % for an equal one,
and tends to the rigid-joint value as the joint stiffens).

Over the robot's whole collision geometry, :class:`SurfaceSpeedLimits` (along
a trajectory) and :func:`link_speed_limits` (one pose) give per link the point
closest to its limit, with its actual speed ``|J_p dq|``, its permissible speed
and their ratio. The points are those of the URDF's collision surfaces: drawn
uniformly by area (:class:`~elasticjoint.campaigns.surfaces.LinkSurfaces`)
and, where the geometry has vertices (meshes as their convex hulls, boxes),
the vertices of the hulls of :func:`~elasticjoint.bodies.contact.collision_model`,
where a link's largest point speed is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg import solve_triangular

from ..errors import ModelError, ParameterError
from ..model.robot import ElasticRobot
from ..model.sidecar import Payload
from .body_contact import collision_model
from .regions import BodyRegion, body_region

__all__ = [
    "reflected_mass",
    "permissible_speed",
    "LinkSpeedLimit",
    "SurfaceSpeedLimits",
    "link_speed_limits",
]

#: A point slower than this [m/s] is at rest: its direction is the one of its largest reflected mass.
REST_SPEED = 1e-12

#: An inverse reflected mass below this fraction of ``tr(J_p M^-1 J_p^T)`` is rounding: an infinite mass.
IMMOVABLE = 1e-20


# ------------------------------------------------------------------ checks
def _configuration(robot: ElasticRobot, q: ArrayLike, name: str = "q") -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (robot.n,) or not np.all(np.isfinite(arr)):
        raise ParameterError(name, q, f"must be {robot.n} finite numbers (one per joint of {robot.name!r})")
    return arr


def _direction(direction: ArrayLike) -> np.ndarray:
    """The unit vector along ``direction`` (3 finite numbers, not zero)."""
    try:
        u = np.asarray(direction, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("direction", direction, "must be 3 finite numbers in world axes") from None
    if u.shape != (3,) or not np.all(np.isfinite(u)):
        raise ParameterError("direction", direction, "must be 3 finite numbers in world axes")
    norm = float(np.linalg.norm(u))
    if not norm > 1e-12:
        raise ParameterError("direction", direction, "must not be zero: a contact direction is a unit vector")
    return u / norm


def _point(point: ArrayLike) -> np.ndarray:
    try:
        p = np.asarray(point, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("point", point, "must be 3 finite numbers [m] in the frame's axes") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError("point", point, "must be 3 finite numbers [m] in the frame's axes")
    return p


def _inertia_model(robot: ElasticRobot, payload: Payload | None) -> pin.Model:
    """The robot's model, or a copy with ``payload`` added to the inertia of the joint that carries it."""
    if payload is None:
        return robot.model
    if not isinstance(payload, Payload):
        raise ParameterError("payload", payload, "must be an elasticjoint.sidecar.Payload(frame, mass, com) or None")
    mass = payload.mass
    if not (isinstance(mass, (int, float)) and math.isfinite(mass) and mass >= 0.0):
        raise ParameterError("payload.mass", mass, "must be a finite mass >= 0 [kg]")
    com = np.asarray(payload.com, dtype=float)
    if com.shape != (3,) or not np.all(np.isfinite(com)):
        raise ParameterError("payload.com", payload.com, "must be 3 finite numbers [m] in the frame's axes")
    frame = robot.model.frames[robot.frame_id(payload.frame)]
    model = pin.Model(robot.model)  # a copy: the robot's own model is never changed
    if mass > 0.0:
        point = pin.Inertia(float(mass), com, np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(point)
    return model


def _cholesky(robot: ElasticRobot, model: pin.Model, data: pin.Data, q: np.ndarray,
              include_motors: bool) -> np.ndarray:
    """The lower Cholesky factor of ``M(q)`` (plus ``diag(B)`` with ``include_motors``)."""
    M = np.triu(pin.crba(model, data, q))
    M = M + np.triu(M, 1).T
    if include_motors:
        M[np.diag_indices_from(M)] += robot.motor_inertia
    try:
        return np.linalg.cholesky(M)
    except np.linalg.LinAlgError as exc:
        raise ModelError(f"the joint-space inertia of {robot.name!r} is not positive definite at q = {q}",
                         robot.name) from exc


def _inverse_mass(Z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``u^T J_p M^-1 J_p^T u = |Z u|^2`` [1/kg] per point, from ``Z = L^-1 J_p^T`` (k, n, 3) and ``u`` (k, 3).

    0 where it is rounding, below :data:`IMMOVABLE` times ``tr(Z^T Z)``: a
    direction the robot cannot move a point in gives ``J_p^T u = 0`` only to
    rounding, a ratio of ~1e-32 to the trace; a real direction gives at least
    the ratio of the robot's lightest to its heaviest mode.
    """
    y = np.einsum("kni,ki->kn", Z, u)
    inverse = np.einsum("kn,kn->k", y, y)
    return np.where(inverse <= IMMOVABLE * np.einsum("kni,kni->k", Z, Z), 0.0, inverse)


def _mass_of(inverse: float) -> float:
    return math.inf if inverse <= 0.0 else 1.0 / inverse


def _speed_limit(inverse_mass: np.ndarray | float, region: BodyRegion) -> np.ndarray:
    """``F_max / sqrt(mu k)`` [m/s] for robot inverse masses ``1/m_R`` [1/kg] (0: an infinite mass)."""
    mu = 1.0 / (np.maximum(inverse_mass, 0.0) + 1.0 / region.effective_mass)
    return region.permissible_force("transient") / np.sqrt(mu * region.stiffness)


# ----------------------------------------------------------------- one point
def reflected_mass(
    robot: ElasticRobot,
    q: ArrayLike,
    frame: str,
    point: ArrayLike,
    direction: ArrayLike,
    payload: Payload | None = None,
    *,
    include_motors: bool = False,
) -> float:
    """The robot's mass reflected at a point of a link along a direction [kg].

    ``m_R = 1 / (u^T J_p M(q)^-1 J_p^T u)``, by a Cholesky solve with
    Pinocchio's CRBA inertia ``M(q)`` and the point's positional Jacobian
    ``J_p`` (world axes). The links' inertia only by default: on an
    elastic-joint robot the joint springs decouple the motors during the
    first transient peak, which it estimates closely but does not bound (in
    the project's simulation the peak is 0.3 % to 8.5 % above ``v sqrt(mu k)``
    with it, and the rigid-joint value 4 % to 28 % above the peak; see the
    module's docstring).

    Args:
        robot: the robot.
        q: link positions (n,) [rad or m].
        frame: the link or frame the point is fixed to.
        point: the point in the frame's axes [m] (3,).
        direction: the contact direction in world axes (3,), normalised here;
            not zero, finite.
        payload: a point mass on a frame (:class:`~elasticjoint.sidecar.Payload`:
            frame, mass [kg] >= 0, centre of mass in the frame's axes [m]),
            added to a copy of the model's inertias (the robot is not changed;
            a payload of the robot's sidecar is already in its model).
        include_motors: add the reflected motor inertias ``B`` to the diagonal
            of ``M(q)`` (the same robot with rigid joints).

    Returns:
        The reflected mass [kg]; ``inf`` where the robot cannot move the point
        along ``direction`` (``J_p^T u = 0``, to rounding: :data:`IMMOVABLE`).

    Raises:
        ParameterError: ``q``, ``point``, ``direction`` or ``payload`` is malformed
            (the message names the value).
        ModelError: the robot has no such frame (the message lists its links).
    """
    q = _configuration(robot, q)
    u = _direction(direction)
    p = _point(point)
    robot.frame_id(frame)  # a name is required (no default frame): ModelError naming it
    J = np.reshape(robot.point_jacobian(q, frame, p), (3, robot.n))  # (3,) from Pinocchio when n = 1
    model = _inertia_model(robot, payload)
    data = robot.data if model is robot.model else model.createData()
    L = _cholesky(robot, model, data, q, include_motors)
    Z = solve_triangular(L, J.T, lower=True, check_finite=False)  # L^-1 J_p^T (n, 3)
    return _mass_of(float(_inverse_mass(Z[None], u[None])[0]))


def permissible_speed(
    robot: ElasticRobot,
    q: ArrayLike,
    frame: str,
    point: ArrayLike,
    direction: ArrayLike,
    region: str | BodyRegion,
    payload: Payload | None = None,
    *,
    include_motors: bool = False,
) -> float:
    """The largest speed [m/s] of a robot point towards a body region that keeps the contact force permissible.

    ISO/TS 15066 Annex A (eq. A.6): ``v_max = F_max / sqrt(mu k)`` with the
    reduced mass ``mu = (1/m_R + 1/m_H)^-1`` of the robot's reflected mass
    ``m_R`` (:func:`reflected_mass`) and the region's effective mass ``m_H``,
    the region's effective spring constant ``k``, and ``F_max`` its transient
    permissible force, or the quasi-static one where transient contact is not
    permitted (skull and forehead, face). The speed is the relative speed of
    the point and the body along ``direction`` at the onset.

    Args:
        robot: the robot.
        q: link positions (n,) [rad or m].
        frame: the link or frame the point is fixed to.
        point: the point in the frame's axes [m] (3,).
        direction: the contact direction in world axes (3,), not zero, finite.
        region: a region name of ``regions.toml`` (``"hand"``,
            ``"skull_forehead"``, ...) or a :class:`~elasticjoint.bodies.regions.BodyRegion`.
        payload: a point mass on a frame, as for :func:`reflected_mass`.
        include_motors: as for :func:`reflected_mass`.

    Returns:
        The permissible speed [m/s].

    Raises:
        ParameterError: an unknown region (the message lists the names), or a
            malformed ``q``, ``point``, ``direction`` or ``payload``.
        ModelError: the robot has no such frame.
    """
    body = body_region(region)
    m_r = reflected_mass(robot, q, frame, point, direction, payload, include_motors=include_motors)
    return float(_speed_limit(0.0 if math.isinf(m_r) else 1.0 / m_r, body))


# ------------------------------------------------------- the whole geometry
@dataclass(frozen=True)
class LinkSpeedLimit:
    """A link's point closest to its permissible speed, at one pose and joint velocity.

    Attributes:
        link: the link frame.
        point: that point, in the link frame's axes [m].
        direction: the contact direction there, world axes (unit): the given
            one, or the point's velocity direction, or at rest the direction of
            its largest reflected mass.
        speed: the point's speed ``|J_p dq|`` [m/s].
        limit: its permissible speed along ``direction`` [m/s].
        ratio: ``speed / limit`` (the largest over the link's points; > 1: too fast).
        reflected_mass: the robot's reflected mass there [kg] (may be ``inf``).
        min_limit: the smallest permissible speed over the link's points [m/s].
        max_speed: the largest speed over the link's points [m/s].
    """

    link: str
    point: tuple[float, float, float]
    direction: tuple[float, float, float]
    speed: float
    limit: float
    ratio: float
    reflected_mass: float
    min_limit: float
    max_speed: float

    @property
    def within(self) -> bool:
        """Whether every point of the link moves within its permissible speed."""
        return self.ratio <= 1.0


def _hull_points(geometry: object) -> np.ndarray:
    """The vertices of a convex or box geometry, in its own axes (0, 3) for smooth shapes."""
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float).reshape(-1, 3)
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, dtype=float)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return signs * h
    return np.zeros((0, 3))


class SurfaceSpeedLimits:
    """Permissible speeds over the points of a robot's collision surfaces, against one body region.

    Built once (the points are drawn at construction), called at every pose
    of a trajectory: ``limits(q, dq)`` gives one :class:`LinkSpeedLimit` per
    link that carries collision geometry, in the order of the URDF.

    For each link the points are ``samples`` points drawn uniformly by area on
    its collision surfaces (seeded) and the vertices of its convex hulls and
    boxes. At each point the direction is ``direction`` if one is given, else
    the point's own velocity direction ``J_p dq / |J_p dq|`` (at rest: the
    direction of its largest reflected mass, the smallest eigenvalue of
    ``J_p M^-1 J_p^T``); its speed is ``|J_p dq|`` (the whole speed, also when
    a direction is given: an upper bound on the approach speed along it). The
    link's entry is its point of largest ``speed / limit`` (at rest, of
    smallest limit).

    Args:
        robot: a robot with a URDF and collision geometry on its moving links.
        region: the body region the robot may meet (name or :class:`BodyRegion`).
        payload: a point mass on a frame, added to a copy of the model.
        include_motors: add the motor inertias ``B`` (the rigid-joint robot).
        samples: the points drawn per link (>= 1).
        seed: the seed of the draw.

    Raises:
        ModelError: the robot has no URDF or no collision geometry on a moving link.
        ParameterError: an unknown region, a malformed payload, ``samples < 1``.
    """

    def __init__(
        self,
        robot: ElasticRobot,
        region: str | BodyRegion,
        *,
        payload: Payload | None = None,
        include_motors: bool = False,
        samples: int = 200,
        seed: int = 0,
    ) -> None:
        from ..campaigns.surfaces import LinkSurfaces  # the campaigns' sampler; imported here, not at load

        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
            raise ParameterError("samples", samples, "must be an integer >= 1 (points drawn per link)")
        self.robot = robot
        self.region = body_region(region)
        self.include_motors = bool(include_motors)
        self._model = _inertia_model(robot, payload)
        self._data = self._model.createData()
        surfaces = LinkSurfaces(robot)
        rng = np.random.default_rng(seed)
        points: dict[str, list[np.ndarray]] = {
            link: [np.array([surfaces.draw(rng, link).offset for _ in range(int(samples))])]
            for link in surfaces.links
        }
        model = robot.model
        for g in collision_model(robot).geometryObjects:
            frame = model.frames[g.parentFrame]
            if g.parentJoint == 0 or frame.name not in points:
                continue
            vertices = _hull_points(g.geometry)
            if vertices.size:
                to_frame = frame.placement.inverse() * g.placement  # geometry -> link frame
                points[frame.name].append(vertices @ to_frame.rotation.T + to_frame.translation)
        self.links: tuple[str, ...] = surfaces.links
        self._frames = {link: robot.frame_id(link) for link in self.links}
        self._joints = tuple(sorted({int(model.frames[f].parentJoint) for f in self._frames.values()}))
        self._points: Mapping[str, np.ndarray] = MappingProxyType(
            {link: _readonly(np.unique(np.vstack(parts), axis=0)) for link, parts in points.items()}
        )

    def points(self, link: str) -> np.ndarray:
        """The points of a link, in its frame's axes [m] (k, 3), read-only."""
        try:
            return self._points[link]
        except KeyError:
            raise ParameterError("link", link, f"carries no collision geometry; links: {list(self.links)}") from None

    def limits(self, q: ArrayLike, dq: ArrayLike, direction: ArrayLike | None = None) -> tuple[LinkSpeedLimit, ...]:
        """Per link, the point closest to its permissible speed at ``(q, dq)``.

        Args:
            q: link positions (n,) [rad or m].
            dq: link velocities (n,) [rad/s or m/s].
            direction: a contact direction in world axes for every point, or
                None for each point's own velocity direction.

        Raises:
            ParameterError: malformed ``q``, ``dq`` or ``direction``.
        """
        q = _configuration(self.robot, q)
        dq = _configuration(self.robot, dq, "dq")
        u = None if direction is None else _direction(direction)
        model, data = self._model, self._data
        L = _cholesky(self.robot, model, data, q, self.include_motors)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        # each moving joint's twist Jacobian J6 (6, n) and L^-1 J6^T: one Cholesky solve per pose for
        # every joint that carries geometry
        J6 = {j: np.reshape(pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
              for j in self._joints}
        Z = solve_triangular(L, np.vstack(list(J6.values())).T, lower=True, check_finite=False)
        Z6 = {j: Z[:, 6 * i:6 * i + 6] for i, j in enumerate(J6)}
        return tuple(self._link(link, data, J6, Z6, dq, u) for link in self.links)

    __call__ = limits

    def _link(self, link: str, data: pin.Data, J6: Mapping[int, np.ndarray], Z6: Mapping[int, np.ndarray],
              dq: np.ndarray, u: np.ndarray | None) -> LinkSpeedLimit:
        fid = self._frames[link]
        jid = self._model.frames[fid].parentJoint
        oMf = data.oMf[fid]
        offsets = self._points[link]
        r = (offsets @ oMf.rotation.T + oMf.translation) - data.oMi[jid].translation  # from the joint (k, 3)
        # v_p = v_o + w x r = S(r) J6 dq with S(r) = [I, -[r]x]: J_p = S(r) J6 and L^-1 J_p^T = Z6 S(r)^T
        k = offsets.shape[0]
        S = np.zeros((k, 3, 6))
        S[:, [0, 1, 2], [0, 1, 2]] = 1.0
        S[:, 0, 4], S[:, 0, 5] = r[:, 2], -r[:, 1]
        S[:, 1, 3], S[:, 1, 5] = -r[:, 2], r[:, 0]
        S[:, 2, 3], S[:, 2, 4] = r[:, 1], -r[:, 0]
        Z = np.einsum("na,kia->kni", Z6[jid], S)  # (k, n, 3)
        v = S @ (J6[jid] @ dq)  # (k, 3)
        speed = np.linalg.norm(v, axis=1)
        if u is not None:
            dirs = np.broadcast_to(u, (k, 3))
        else:
            moving = speed > REST_SPEED
            dirs = np.empty((k, 3))
            dirs[moving] = v[moving] / speed[moving, None]
            if not np.all(moving):
                A = np.einsum("kni,knj->kij", Z[~moving], Z[~moving])  # J_p M^-1 J_p^T (3, 3) per point
                _, vectors = np.linalg.eigh(A)
                dirs[~moving] = vectors[:, :, 0]  # the smallest 1/m: the largest reflected mass
        inverse = _inverse_mass(Z, dirs)
        limit = _speed_limit(inverse, self.region)
        ratio = speed / limit
        worst = int(np.lexsort((limit, -ratio))[0])  # the largest ratio; among equals, the smallest limit
        return LinkSpeedLimit(
            link=link,
            point=_triple(offsets[worst]),
            direction=_triple(dirs[worst]),
            speed=float(speed[worst]),
            limit=float(limit[worst]),
            ratio=float(ratio[worst]),
            reflected_mass=_mass_of(float(inverse[worst])),
            min_limit=float(limit.min()),
            max_speed=float(speed.max()),
        )


def link_speed_limits(
    robot: ElasticRobot,
    q: ArrayLike,
    dq: ArrayLike,
    region: str | BodyRegion,
    direction: ArrayLike | None = None,
    *,
    payload: Payload | None = None,
    include_motors: bool = False,
    samples: int = 200,
    seed: int = 0,
) -> tuple[LinkSpeedLimit, ...]:
    """Per link, the collision-surface point closest to its permissible speed at one pose.

    ``SurfaceSpeedLimits(robot, region, ...).limits(q, dq, direction)``: see
    :class:`SurfaceSpeedLimits` (build it once to evaluate a trajectory).

    Args:
        robot: a robot with a URDF and collision geometry.
        q: link positions (n,) [rad or m].
        dq: link velocities (n,) [rad/s or m/s].
        region: a region name of ``regions.toml`` or a :class:`BodyRegion`.
        direction: a contact direction in world axes, or None for each point's
            velocity direction.
        payload: a point mass on a frame, added to a copy of the model.
        include_motors: add the motor inertias ``B`` (the rigid-joint robot).
        samples: points drawn per link.
        seed: the seed of the draw.

    Returns:
        One :class:`LinkSpeedLimit` per link with collision geometry.
    """
    limits = SurfaceSpeedLimits(robot, region, payload=payload, include_motors=include_motors,
                                samples=samples, seed=seed)
    return limits.limits(q, dq, direction)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


def _triple(a: Any) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))
