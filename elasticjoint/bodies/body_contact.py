"""Contact forces between the robot's collision geometry and compliant bodies (an external torque).

:class:`BodyContact` is an ``external`` of :func:`~elasticjoint.simulation.simulate`
with ``uses_velocity = True``: at every plant step it places the robot's
collision geometry (Pinocchio's ``GeometryModel`` from the URDF, coal shapes;
meshes as their convex hulls) and each :class:`~elasticjoint.bodies.obstacle.Obstacle`,
and for every pair that overlaps takes coal's signed distance ``-delta``, the
witness point ``p`` on the robot and the unit normal ``n`` from the robot to
the body. The normal force is a spring-damper that never pulls::

    F_n = max(0, k delta + d delta'),   delta' = n . (J_p(q) q' - v_body)
    F_robot = -F_n n,                    tau_ext = J_p(q)^T F_robot        (eq. 19)

with ``J_p`` the positional Jacobian of the robot's point ``p`` (Pinocchio's
joint Jacobian moved to ``p``). A free (transient) body of mass ``m`` moves
under the opposite force, ``m x'' = F_n n``, by the plant's own scheme
(semi-implicit Euler, advanced only when ``t`` increases, so a repeated ``t``
gives the same torque); a clamped body stays on its prescribed motion.

Far from every body the contact costs little: bounding spheres give a lower
bound on each pair's distance, and :meth:`BodyContact.active_between` tells
the simulation loop that nothing can touch during a control period when the
gap exceeds twice the distance the fastest robot point and body can cover in
it (the loop then steps without calling the contact).

The step check: the spring against the effective mass along the normal,
``m_eff = (1/m_R + 1/m_body)^-1`` (clamped: ``m_R``), with the robot's reflected
link inertia ``m_R = 1 / lambda_max(J_p M^-1 J_p^T)`` (the lightest direction),
oscillates at ``w = sqrt(k / m_eff)``. Semi-implicit Euler is stable for
``h < 2 / w``; for accuracy the step must satisfy ``h <= accuracy / w``
(default 0.2, about 30 steps per period). :meth:`BodyContact.check_step`
refuses a larger step with a ParameterError naming the largest admissible one;
it runs at construction when ``plant_step`` is given, and again at the onset
of each contact with the actual contact point and step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..model.geometry import geometry_model
from ..model.robot import ElasticRobot
from .obstacle import Obstacle

__all__ = ["BodyContact", "ContactLog", "ContactStats", "collision_model"]

#: The fields :meth:`BodyContact.sample` logs per obstacle.
SAMPLE_FIELDS = ("force", "fx", "fy", "fz", "px", "py", "pz", "bx", "by", "bz", "delta")


def sample_names(obstacle: str) -> tuple[str, ...]:
    """The log columns of one obstacle: ``<obstacle>_force``, ``<obstacle>_fx``, ..."""
    return tuple(f"{obstacle}_{f}" for f in SAMPLE_FIELDS)


def collision_model(robot: ElasticRobot) -> pin.GeometryModel:
    """The robot's collision geometry from its URDF, meshes replaced by their convex hulls.

    The hull gives a signed penetration depth (coal's GJK/EPA); a triangle
    soup would give the distance to the nearest triangle instead.

    Raises:
        ModelError: the robot has no URDF, or its collision geometry cannot be loaded.
    """
    gm = geometry_model(robot, "collision")
    for g in gm.geometryObjects:
        geom = g.geometry
        if isinstance(geom, coal.BVHModelBase):
            geom.buildConvexHull(True, "Qt")
            g.geometry = geom.convex
        g.geometry.computeLocalAABB()
    return gm


@dataclass
class ContactStats:
    """What one obstacle's contact did over a run (plant-step resolution).

    Attributes:
        peak_force: the largest normal force [N].
        peak_time: when it occurred [s].
        first_contact: the first time the force was > 0 [s] (None: never).
        last_contact: the last time it was > 0 [s].
        duration: total time with a force > 0 [s].
        work: the running work of the robot on the body, ``int F_n n . v_p dt`` [J].
        peak_work: its largest value [J], the energy transferred (at most the
            kinetic energy the contact takes from the robot: ``F^2 / (2 k)`` at the
            peak of an undamped clamped impact).
        episodes: separate intervals of contact.
    """

    peak_force: float = 0.0
    peak_time: float | None = None
    first_contact: float | None = None
    last_contact: float | None = None
    duration: float = 0.0
    work: float = 0.0
    peak_work: float = 0.0
    episodes: int = 0


class BodyContact:
    """The contact torque of compliant bodies on the robot: an ``external`` of ``simulate``.

    Args:
        robot: the plant robot (its URDF's collision geometry is used).
        obstacles: the bodies and objects in the world.
        links: restrict the robot's geometry to these links (default: every
            link that moves; geometry fixed to the world gives no torque).
        plant_step: if given, :meth:`check_step` at ``q0`` at construction.
        q0: the configuration of that check (default: the neutral one).
        accuracy: the step rule ``h <= accuracy / w`` (default 0.2).
        geometry: a collision model to use instead of the URDF's (for tests).

    Call it as ``contact(t, q, dq) -> tau_ext`` (n,). It keeps the free bodies'
    state and the statistics of each obstacle (:attr:`stats`); it starts
    afresh when ``t`` goes back (a new run) or on :meth:`reset`.
    """

    uses_velocity = True

    def __init__(
        self,
        robot: ElasticRobot,
        obstacles: Sequence[Obstacle],
        *,
        links: Sequence[str] | None = None,
        plant_step: float | None = None,
        q0: Any = None,
        accuracy: float = 0.2,
        geometry: pin.GeometryModel | None = None,
    ) -> None:
        self.robot = robot
        self.obstacles = tuple(obstacles)
        if not self.obstacles:
            raise ParameterError("obstacles", obstacles, "give at least one obstacle")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ParameterError("obstacles", names, "obstacle names must be distinct")
        if not (math.isfinite(accuracy) and 0.0 < accuracy < 2.0):
            raise ParameterError("accuracy", accuracy, "must lie in (0, 2) (2: the stability limit)")
        self.accuracy = float(accuracy)
        self.model = robot.model
        self.data = robot.model.createData()
        self.geometry = geometry if geometry is not None else collision_model(robot)
        self.gdata = self.geometry.createData()
        wanted = None if links is None else set(links)
        if wanted is not None:
            known = {self.model.frames[g.parentFrame].name for g in self.geometry.geometryObjects}
            missing = wanted - known
            if missing:
                raise ParameterError("links", sorted(missing), f"have no collision geometry; links with one: {sorted(known)}")
        self.pairs_robot: list[int] = []
        for i, g in enumerate(self.geometry.geometryObjects):
            if g.parentJoint == 0:
                continue
            if wanted is not None and self.model.frames[g.parentFrame].name not in wanted:
                continue
            self.pairs_robot.append(i)
        if not self.pairs_robot:
            raise ParameterError("links", links, "no moving collision geometry left to test")
        geoms = self.geometry.geometryObjects
        self._centers = [np.array(geoms[i].geometry.aabb_center) for i in self.pairs_robot]
        self._radii = np.array([geoms[i].geometry.aabb_radius for i in self.pairs_robot])
        self._joints = [geoms[i].parentJoint for i in self.pairs_robot]
        self._labels = [self.model.frames[geoms[i].parentFrame].name for i in self.pairs_robot]
        # a bound on the distance from any joint origin to any point of the robot's geometry
        reach = sum(float(np.linalg.norm(p.translation)) for p in self.model.jointPlacements[1:])
        self.reach = reach + max(
            float(np.linalg.norm(geoms[i].placement.translation)) + float(np.linalg.norm(c)) + r
            for i, c, r in zip(self.pairs_robot, self._centers, self._radii, strict=True)
        )
        self._shapes = [o.shape.geometry() for o in self.obstacles]
        self._k = np.array([o.contact_stiffness for o in self.obstacles])
        self._d = np.array([o.contact_damping for o in self.obstacles])
        self._mass = [o.body_mass if o.free else None for o in self.obstacles]
        self._static_tf = [
            None if (o.free or any(o.velocity)) else pin.SE3(o.rotation, np.asarray(o.position)) for o in self.obstacles
        ]
        self._any_free = any(o.free for o in self.obstacles)
        self._support_speed = max(float(np.abs(o.velocity).sum()) for o in self.obstacles if not o.free) if any(
            not o.free for o in self.obstacles) else 0.0
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()
        self.margin = 1e-3  # [m] pairs closer than this (lower bound) get an exact distance
        self.reset()
        if plant_step is not None:
            self.check_step(plant_step, pin.neutral(self.model) if q0 is None else np.asarray(q0, dtype=float))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to t = 0: bodies at their initial placement, statistics cleared."""
        m = len(self.obstacles)
        self._t: float | None = None
        self._x = np.array([o.position for o in self.obstacles], dtype=float)  # body origins [m]
        self._v = np.array([o.velocity for o in self.obstacles], dtype=float)
        self._f_body = np.zeros((m, 3))  # the force on each body at the last evaluation [N]
        self._power = np.zeros(m)  # the robot's power into each body at the last evaluation [W]
        self._fn = np.zeros(m)
        self._sample = np.zeros((m, len(SAMPLE_FIELDS)))
        self._sample[:, 7:10] = self._x
        self._in_contact = np.zeros(m, dtype=bool)
        self.stats = [ContactStats() for _ in range(m)]
        #: per obstacle, the first contact's onset: time [s], normal approach speed [m/s],
        #: effective mass along the normal [kg], the robot link (None: no contact yet)
        self.onset: list[dict[str, Any] | None] = [None] * m
        self._last_step: float | None = None
        self._pair_gap = np.zeros((m, len(self.pairs_robot)))  # exact gaps [m] and when they were taken
        self._pair_t = np.zeros((m, len(self.pairs_robot)))  # the travel bound when the gap was taken [m]
        self._travel = 0.0
        self._gap_t: float | None = None
        self._gap = 0.0
        self._speed = 0.0

    def _advance_bodies(self, t: float) -> None:
        """Move the free bodies and the statistics from the last evaluation to ``t`` (semi-implicit Euler)."""
        if self._t is None:
            self._t = t
            return
        h = t - self._t
        self._last_step = h
        self._travel += 2.0 * self._speed * h
        for j, mass in enumerate(self._mass):
            if mass is not None:
                self._v[j] += (h / mass) * self._f_body[j]
                self._x[j] += h * self._v[j]
            else:
                self._x[j] = self.obstacles[j].position_at(t)
            st = self.stats[j]
            if self._fn[j] > 0.0:
                st.duration += h
            st.work += h * self._power[j]
            st.peak_work = max(st.peak_work, st.work)
        self._t = t

    # ----------------------------------------------------------- the torque
    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The external joint torque [Nm] (n,) of every body's contact at ``t``."""
        t = float(t)
        if self._t is not None and t < self._t:
            self.reset()
        if self._t is None or t > self._t:
            self._advance_bodies(t)
        model, data, gm, gd = self.model, self.data, self.geometry, self.gdata
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gm, gd)
        tau = np.zeros(model.nv)
        gap = math.inf
        jacobians_ready = False
        res, req, margin = self._res, self._req, self.margin
        # a pair whose exact gap, less what the fastest points can have closed since (twice the
        # travel at the speed bound of each evaluation), exceeds the margin cannot touch yet
        travel = self._travel
        pair_gap, pair_t = self._pair_gap, self._pair_t
        for j, obs in enumerate(self.obstacles):
            x = self._x[j]
            body_tf = self._static_tf[j] if self._static_tf[j] is not None else pin.SE3(obs.rotation, x)
            r_body = obs.shape.bounding_radius
            f_robot = None
            fn_total = 0.0
            deepest = None
            power = 0.0
            for a, gid in enumerate(self.pairs_robot):
                bound = pair_gap[j, a] - (travel - pair_t[j, a])
                if bound > margin:
                    gap = min(gap, bound)
                    continue
                oMg = gd.oMg[gid]
                c = oMg.act(self._centers[a]) - x
                lower = math.sqrt(c.dot(c)) - self._radii[a] - r_body
                if lower > margin:
                    gap = min(gap, lower)
                    continue
                res.clear()
                dist = coal.distance(gm.geometryObjects[gid].geometry, oMg, self._shapes[j], body_tf, req, res)
                pair_gap[j, a], pair_t[j, a] = dist, travel
                gap = min(gap, dist)
                if dist >= 0.0:
                    continue
                delta = -dist
                p = np.array(res.getNearestPoint1())
                n = np.array(res.normal)
                if not jacobians_ready:
                    pin.computeJointJacobians(model, data, q)
                    jacobians_ready = True
                J = self._point_jacobian(self._joints[a], p)
                v_point = J @ dq
                rate = float(n @ (v_point - self._v[j]))
                fn = max(0.0, self._k[j] * delta + self._d[j] * rate)
                if fn == 0.0:
                    continue
                if not self._in_contact[j]:
                    self._onset_check(j, a, p, n, q, t, rate)
                force = -fn * n
                tau += force @ J
                f_robot = force if f_robot is None else f_robot + force
                fn_total += fn
                power -= float(force @ v_point)
                if deepest is None or delta > deepest[0]:
                    deepest = (delta, p)
            self._record(j, t, f_robot, fn_total, power, deepest)
        self._gap_t, self._gap = t, gap
        speed = self.reach * float(np.abs(dq).sum())
        if self._any_free:
            speed += float(np.max(np.abs(self._v).sum(axis=1)))
        self._speed = speed + self._support_speed
        return tau

    def _point_jacobian(self, joint: int, p: np.ndarray) -> np.ndarray:
        """Positional Jacobian (3, n) of the world point ``p`` moving with ``joint`` (joint Jacobians computed)."""
        J6 = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED).reshape(6, self.model.nv)
        rx, ry, rz = p - self.data.oMi[joint].translation
        lin, ang = J6[:3], J6[3:]
        # v_p = v_o + w x r = J_lin q' - [r]x J_ang q'
        out = lin.copy()
        out[0] -= ry * ang[2] - rz * ang[1]
        out[1] -= rz * ang[0] - rx * ang[2]
        out[2] -= rx * ang[1] - ry * ang[0]
        return out

    def _record(self, j: int, t: float, f_robot: np.ndarray | None, fn: float, power: float, deepest: Any) -> None:
        s = self._sample[j]
        if f_robot is None and not self._in_contact[j]:  # nothing changed but the body's place
            s[7:10] = self._x[j]
            return
        if f_robot is None:
            f_robot = np.zeros(3)
        self._f_body[j] = -f_robot
        self._power[j] = power
        st = self.stats[j]
        if fn > 0.0:
            if not self._in_contact[j]:
                st.episodes += 1
            if st.first_contact is None:
                st.first_contact = t
            st.last_contact = t
            if fn > st.peak_force:
                st.peak_force, st.peak_time = fn, t
        self._in_contact[j] = fn > 0.0
        self._fn[j] = fn
        s[0] = float(np.linalg.norm(f_robot))
        s[1:4] = f_robot
        if deepest is not None:
            s[4:7] = deepest[1]
            s[10] = deepest[0]
        else:
            s[10] = 0.0
        s[7:10] = self._x[j]

    # ---------------------------------------------------- the loop's hooks
    def active_between(self, t0: float, t1: float) -> bool:
        """False when no contact can start during ``[t0, t1)``: the loop may step without this torque.

        Decided from the evaluation at ``t0`` (the loop logs ``tau_ext`` at each
        control instant before stepping): the smallest gap (a lower bound) must
        exceed ``margin`` plus twice the distance a robot point (speed at most
        ``reach * sum |q'_j|``) and the fastest body can close in ``t1 - t0``.
        Anything else answers True.
        """
        if t1 <= t0 or self._gap_t != t0 or bool(self._in_contact.any()):
            return True
        return not (self._gap > self.margin + 2.0 * self._speed * (t1 - t0))

    def sample(self) -> np.ndarray:
        """The last evaluation per obstacle, (m, 11): |F| [N], F on the robot [N], the robot's
        contact point [m], the body's origin [m], the penetration [m] (see :data:`SAMPLE_FIELDS`)."""
        return self._sample.copy()

    # ------------------------------------------------------------ step check
    def max_plant_step(self, q: Any) -> float:
        """The largest plant step [s] that resolves every contact near configuration ``q``.

        For each robot geometry and obstacle, the witness point of their
        closest approach at ``q`` gives the robot's reflected mass; the
        smallest effective mass over pairs sets ``w = sqrt(k / m_eff)``.
        """
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.gdata)
        minv = pin.computeMinverse(self.model, self.data, q).reshape(self.model.nv, self.model.nv)
        minv = np.triu(minv) + np.triu(minv, 1).T
        best = math.inf
        for j, obs in enumerate(self.obstacles):
            tf = pin.SE3(obs.rotation, np.asarray(obs.position))
            for a, gid in enumerate(self.pairs_robot):
                self._res.clear()
                coal.distance(self.geometry.geometryObjects[gid].geometry, self.gdata.oMg[gid], self._shapes[j], tf,
                              self._req, self._res)
                p = np.array(self._res.getNearestPoint1())
                best = min(best, self._step_limit(j, self._point_jacobian(self._joints[a], p), minv))
        return best

    def _step_limit(self, j: int, J: np.ndarray, minv: np.ndarray) -> float:
        lam = float(np.linalg.eigvalsh(J @ minv @ J.T)[-1])  # 1 / the lightest reflected mass [1/kg]
        if lam <= 0.0:
            return math.inf
        inv_mass = lam + (0.0 if self._mass[j] is None else 1.0 / self._mass[j])
        w = math.sqrt(self._k[j] * inv_mass)
        return self.accuracy / w

    def check_step(self, plant_step: float, q: Any) -> None:
        """Refuse a plant step that cannot resolve the contact stiffness near ``q``.

        Raises:
            ParameterError: ``plant_step`` exceeds :meth:`max_plant_step`; the message names the largest step.
        """
        limit = self.max_plant_step(q)
        if plant_step > limit:
            raise ParameterError(
                "plant_step",
                plant_step,
                f"too large for the contact stiffness (h <= {self.accuracy:g} / sqrt(k / m_eff)); "
                f"the largest admissible plant step is {limit:.3g} s",
            )

    def _onset_check(self, j: int, a: int, p: np.ndarray, n: np.ndarray, q: np.ndarray, t: float,
                     rate: float) -> None:
        """At the onset of a contact: record it, and check the step rule at the actual point and step."""
        minv = pin.computeMinverse(self.model, self.data, q).reshape(self.model.nv, self.model.nv)
        minv = np.triu(minv) + np.triu(minv, 1).T
        J = self._point_jacobian(self._joints[a], p)
        if self.onset[j] is None:
            inv_mass = float(n @ J @ minv @ J.T @ n) + (0.0 if self._mass[j] is None else 1.0 / self._mass[j])
            self.onset[j] = {"time": t, "speed": rate, "mass": 1.0 / inv_mass, "link": self._labels[a]}
        h = self._last_step
        if h is None or h <= 0.0:
            return
        limit = self._step_limit(j, J, minv)
        if h > limit * (1.0 + 1e-9):
            raise ParameterError(
                "plant_step",
                h,
                f"at t = {t:.6g} s the contact of {self._labels[a]!r} with {self.obstacles[j].name!r} needs "
                f"h <= {self.accuracy:g} / sqrt(k / m_eff); the largest admissible plant step is {limit:.3g} s",
            )


class ContactLog:
    """A monitor that logs a :class:`BodyContact`'s last evaluation: ``simulate`` stores it under ``name``.

    Its ``update`` returns :meth:`BodyContact.sample` flattened, (m * 11,): per
    obstacle |F|, F, the robot's contact point, the body's origin, the
    penetration. The values are those of the contact's last evaluation, the
    plant step just before the control instant.
    """

    def __init__(self, contact: BodyContact, name: str = "body") -> None:
        self.contact = contact
        self.name = name

    def update(self, t: float, measurement: Any, tau_m: np.ndarray) -> np.ndarray:
        """The contact's last sample, flattened."""
        return self.contact.sample().ravel()

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of the flattened sample."""
        return tuple(c for o in self.contact.obstacles for c in sample_names(o.name))
