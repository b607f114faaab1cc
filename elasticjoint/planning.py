"""Scenarios for any serial arm: joint-space and Cartesian trajectories, gains, and a one-call study.

The report's experiment (section 5) runs on the 3R elbow with its closed-form
inverse kinematics (:mod:`elasticjoint.trajectory`). This module gives the same
ingredients for any :class:`~elasticjoint.robot.ElasticRobot`:

* :func:`joint_trajectory`: rest-to-rest polynomial segments through joint
  waypoints (zero velocity and acceleration at every waypoint; ``"quintic"``,
  the minimum-jerk profile, or ``"septic"``, which also has zero jerk there).
* :func:`cartesian_trajectory`: a tool-tip path (e.g. :class:`CartesianWaypointPath`,
  straight segments with the same timing laws) turned into joint motion by
  Pinocchio-based inverse kinematics: :func:`inverse_kinematics` (damped
  least squares Gauss-Newton on the tip frame's position, with a null-space
  posture term for redundant arms) for the start configuration, then
  second-order closed-loop inverse kinematics along the path::

      ddq = J^+ (a - dJ dq + K_D (v - J dq) + K_P (p - x(q))) + N (k_0 (q_0 - q) - d_0 dq)

  with ``J`` the tip's positional Jacobian, ``dJ dq`` its classical
  acceleration at zero joint acceleration (``pin.getFrameClassicalAcceleration``),
  ``J^+`` the damped pseudo-inverse, ``N = I - J^# J`` the projector onto the
  null space of ``J`` (``J^#`` the plain pseudo-inverse) and ``q_0`` the
  posture (default: the start). Along the exact solution the feedback terms
  vanish and this is ``dq = J^+ v + (null space)``, ``ddq = J^+ (a - dJ dq) +
  (null space)``; they keep round-off from drifting. Integrating it from the
  start configuration is the warm start along the path: each sample continues
  from the previous one. RK4 on the control grid makes ``q``, ``dq`` and
  ``ddq`` each other's derivatives (to the integrator's order), which the
  controller's ``feedforward="full"`` needs.
* :func:`motor_pd_gains`: per-joint gains of the report's PD law (eq. 22) for
  a given closed-loop bandwidth.
* :func:`run_study`: plant + :class:`~elasticjoint.control.MotorPDController`
  + :class:`~elasticjoint.monitors.EnergyResidual` + contacts, one call.

Every trajectory is a :class:`PlannedTrajectory`: arrays ``t, q, dq, ddq,
d3q, d4q`` on a uniform grid and ``sample(times)``, like
:class:`elasticjoint.trajectory.JointTrajectory`, so that
:class:`~elasticjoint.control.MotorPDController` takes it for any ``n``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .contacts import ContactSchedule, PointForce, contact_labels
from .control import ControlGains, MotorPDController
from .errors import ParameterError
from .monitors import EnergyResidual, find_events
from .robot import ElasticRobot, State
from .scenarios import add_log_columns
from .sensors import SensorModel
from .simulation import SimulationResult, check_rates, simulate

__all__ = [
    "TIMING_LAWS",
    "PlannedTrajectory",
    "WaypointSpline",
    "CartesianWaypointPath",
    "joint_trajectory",
    "inverse_kinematics",
    "cartesian_trajectory",
    "joint_limit_violations",
    "motor_pd_gains",
    "run_study",
    "contact_detections",
    "quiet_sigma",
    "plot_study",
]

ArrayLike = Any

# Rest-to-rest timing laws s(tau), tau in [0, 1]: power-series coefficients.
_LAW_COEFFS: dict[str, tuple[float, ...]] = {
    # 10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and acceleration at both ends
    "quintic": (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
    # 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: zero velocity, acceleration and jerk
    "septic": (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0),
}
#: The timing laws of :class:`WaypointSpline`.
TIMING_LAWS = tuple(_LAW_COEFFS)
_MAX_ORDER = 4


def _law_derivatives(tau: np.ndarray, law: str, order: int) -> list[np.ndarray]:
    """``[s(tau), s'(tau), ..., s^(order)(tau)]`` (derivatives with respect to tau)."""
    poly = np.polynomial.Polynomial(_LAW_COEFFS[law])
    out = []
    for _ in range(order + 1):
        out.append(poly(tau))
        poly = poly.deriv()
    return out


def _check_order(order: int) -> int:
    if isinstance(order, bool) or order not in range(0, _MAX_ORDER + 1):
        raise ParameterError("order", order, f"must be an integer in 0..{_MAX_ORDER}")
    return int(order)


def _times_1d(times: ArrayLike, name: str = "times") -> np.ndarray:
    arr = np.atleast_1d(np.asarray(times, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, times, "must be a non-empty 1-D array of finite times [s]")
    return arr


def _grid(period: float, duration: float) -> np.ndarray:
    _, periods = check_rates(period, period, duration)
    return np.arange(periods + 1) * float(period)


# --------------------------------------------------------------------- trajectories
@dataclass(frozen=True, eq=False)
class PlannedTrajectory:
    """A joint trajectory on a uniform time grid; arrays read-only, shape (N, n).

    The same fields as :class:`elasticjoint.trajectory.JointTrajectory`, for any
    number of joints, so that :class:`~elasticjoint.control.MotorPDController`
    takes it.

    Attributes:
        t: times [s] (N,): a uniform grid starting at 0 for the controller and
            :func:`run_study` (any times for a :meth:`sample`).
        q, dq, ddq: joint positions [rad or m] and their first two derivatives.
        d3q, d4q: third and fourth derivatives, or None.
        sampler: ``sampler(times, order) -> (q, dq, ..., up to order)`` giving
            the trajectory at arbitrary times (used by :meth:`sample`).
        info: how it was made (kind, waypoints, IK errors...).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    d3q: np.ndarray | None = None
    d4q: np.ndarray | None = None
    sampler: Callable[[np.ndarray, int], tuple[np.ndarray, ...]] | None = field(default=None, repr=False)
    info: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        if t.size < 1 or not np.all(np.isfinite(t)):
            raise ParameterError("t", self.t, "must be a non-empty array of finite times [s]")
        t.setflags(write=False)
        object.__setattr__(self, "t", t)
        q = np.array(self.q, dtype=float)
        if q.ndim != 2 or q.shape[0] != t.size:
            raise ParameterError("q", q.shape, f"expected shape ({t.size}, n)")
        for name in ("q", "dq", "ddq", "d3q", "d4q"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.array(value, dtype=float)
            if arr.shape != q.shape:
                raise ParameterError(name, arr.shape, f"expected shape {q.shape}")
            if not np.all(np.isfinite(arr)):
                raise ParameterError(name, "non-finite values", "must be finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.d4q is not None and self.d3q is None:
            raise ParameterError("d4q", "given", "needs d3q")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def order(self) -> int:
        """Highest derivative stored: 2, 3 or 4."""
        return 2 if self.d3q is None else 3 if self.d4q is None else 4

    @property
    def period(self) -> float:
        """Grid step [s]."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def at(self, t: float) -> tuple[np.ndarray, ...]:
        """Rows (q, dq, ddq[, d3q[, d4q]]) at grid time ``t`` (within 1e-9 s)."""
        t0, n = float(self.t[0]), self.t.size
        dt = self.period or 1.0
        k = round((t - t0) / dt) if math.isfinite(t) else -1
        if not 0 <= k < n or abs(self.t[k] - t) > 1e-9:
            raise ParameterError("t", t, f"not on the grid {t0:g} s + k * {dt:g} s, 0 <= k < {n}")
        fields = (self.q, self.dq, self.ddq, self.d3q, self.d4q)[: self.order + 1]
        return tuple(f[k] for f in fields)

    def sample(self, times: ArrayLike) -> PlannedTrajectory:
        """The trajectory at arbitrary ``times`` [s] (same order), from its sampler."""
        if self.sampler is None:
            raise ParameterError("sampler", None, "this trajectory cannot be resampled")
        tt = _times_1d(times)
        parts = self.sampler(tt, self.order)
        extra = [None] * (_MAX_ORDER - self.order)
        return PlannedTrajectory(tt, *parts, *extra, sampler=self.sampler, info=self.info)


@dataclass(frozen=True, eq=False)
class WaypointSpline:
    """Rest-to-rest polynomial segments through waypoints, in any dimension.

    Segment ``i`` goes from ``points[i]`` at ``times[i]`` to ``points[i+1]`` at
    ``times[i+1]`` as ``points[i] + (points[i+1] - points[i]) s(tau)``,
    ``tau = (t - times[i]) / (times[i+1] - times[i])``, with ``s`` the timing
    law: velocity and acceleration (and for ``"septic"`` the jerk) are zero at
    every waypoint, so the motion is continuous in them. Before ``times[0]``
    and after ``times[-1]`` it rests at the first and last point. A repeated
    point is a pause.

    Args:
        points: (m, d) waypoints.
        times: (m,) strictly increasing arrival times [s].
        law: ``"quintic"`` (minimum jerk; the jerk jumps at waypoints) or
            ``"septic"`` (continuous jerk: use it with ``feedforward="full"``,
            whose ``theta_d''`` differentiates the jerk).
    """

    points: np.ndarray
    times: np.ndarray
    law: str = "quintic"

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=float)
        if pts.ndim == 1:
            pts = pts[:, None]
        tt = np.array(self.times, dtype=float).reshape(-1)
        if pts.ndim != 2 or pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
            raise ParameterError("waypoints", self.points, "must be a finite (m, d) array")
        if tt.shape != (pts.shape[0],) or not np.all(np.isfinite(tt)):
            raise ParameterError("times", self.times, f"must be {pts.shape[0]} finite times, one per waypoint")
        if np.any(np.diff(tt) <= 0.0):
            raise ParameterError("times", self.times, "must be strictly increasing")
        if self.law not in _LAW_COEFFS:
            raise ParameterError("law", self.law, f"must be one of {TIMING_LAWS}")
        for a in (pts, tt):
            a.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "times", tt)

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    def evaluate(self, t: ArrayLike, order: int = 2) -> tuple[np.ndarray, ...]:
        """Position and derivatives up to ``order`` (0..4), each (N, d) (or (d,) for a scalar t)."""
        order = _check_order(order)
        scalar = np.ndim(t) == 0
        tt = _times_1d(t, "t")
        pts, times = self.points, self.times
        out = np.zeros((order + 1, tt.size, self.dim))
        out[0] = pts[0]
        if pts.shape[0] > 1:
            seg = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, times.size - 2)
            T = times[seg + 1] - times[seg]
            tau = np.clip((tt - times[seg]) / T, 0.0, 1.0)
            inside = (tt > times[0]) & (tt < times[-1])
            delta = pts[seg + 1] - pts[seg]
            s = _law_derivatives(tau, self.law, order)
            out[0] = pts[seg] + delta * s[0][:, None]
            for k in range(1, order + 1):
                out[k] = np.where(inside[:, None], delta * (s[k] / T**k)[:, None], 0.0)
        return tuple(o[0] if scalar else o for o in out)


def joint_trajectory(
    waypoints: ArrayLike,
    times: ArrayLike,
    *,
    period: float = 1e-3,
    duration: float | None = None,
    law: str = "quintic",
    robot: ElasticRobot | None = None,
) -> PlannedTrajectory:
    """A joint trajectory through ``waypoints``, at rest at each, on the grid ``0, period, ...``.

    Args:
        waypoints: (m, n) joint positions [rad or m]; repeat one for a pause.
        times: (m,) arrival times [s], strictly increasing, ``times[0] >= 0``
            (before it the arm rests at the first waypoint).
        period: grid step [s] (the control period).
        duration: grid length [s] (default ``times[-1]``; after the last
            waypoint the arm rests there).
        law: ``"quintic"`` or ``"septic"`` (see :class:`WaypointSpline`).
        robot: if given, the waypoints must have its ``n`` and stay inside its
            URDF position limits (ParameterError naming the joint otherwise).

    Returns:
        A :class:`PlannedTrajectory` with ``d3q`` and ``d4q``; ``sample`` is exact.
    """
    spline = WaypointSpline(waypoints, times, law)
    if spline.times[0] < 0.0:
        raise ParameterError("times", times, "must start at or after t = 0")
    if robot is not None:
        if spline.dim != robot.n:
            raise ParameterError("waypoints", spline.points.shape, f"robot {robot.name!r} has {robot.n} joints")
        _check_limits(robot, spline.points, spline.times, "waypoint at", "or give no robot")
    T = float(spline.times[-1]) if duration is None else float(duration)
    t = _grid(period, T)

    def sampler(tt: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
        return spline.evaluate(tt, order)

    parts = sampler(t, 4)
    return PlannedTrajectory(
        t, *parts, sampler=sampler,
        info={"kind": "joint waypoints", "law": law, "waypoints": spline.points.tolist(),
              "times": spline.times.tolist()},
    )


# ----------------------------------------------------------------- tool-tip paths
@dataclass(frozen=True, eq=False)
class CartesianWaypointPath:
    """A tool-tip path of straight segments through points, at rest at each.

    Implements :class:`elasticjoint.trajectory.CartesianPath`
    (``evaluate(t, order)``), like the report's :class:`~elasticjoint.trajectory.ReportPath`.

    Args:
        points: (m, 3) world positions [m].
        times: (m,) arrival times [s], strictly increasing.
        law: timing law along each segment (see :class:`WaypointSpline`).
    """

    points: np.ndarray
    times: np.ndarray
    law: str = "quintic"

    def __post_init__(self) -> None:
        spline = WaypointSpline(self.points, self.times, self.law)
        if spline.dim != 3:
            raise ParameterError("points", np.shape(self.points), "must be (m, 3) positions [m]")
        object.__setattr__(self, "points", spline.points)
        object.__setattr__(self, "times", spline.times)
        object.__setattr__(self, "_spline", spline)

    @classmethod
    def relative(
        cls, start: ArrayLike, displacements: ArrayLike, times: ArrayLike, law: str = "quintic"
    ) -> CartesianWaypointPath:
        """Points ``start + displacements[i]`` (the first displacement is usually 0)."""
        p0 = np.asarray(start, dtype=float).reshape(3)
        return cls(p0 + np.asarray(displacements, dtype=float).reshape(-1, 3), times, law)

    def evaluate(self, t: ArrayLike, order: int = 2) -> tuple[np.ndarray, ...]:
        """Tool-tip position [m], velocity [m/s], ... up to ``order`` (0..4)."""
        return self._spline.evaluate(t, order)  # type: ignore[attr-defined]


class _TipPoint:
    """A point on a frame (``offset`` in its axes) as an operational frame of a private model."""

    def __init__(self, robot: ElasticRobot, frame: str | None, offset: ArrayLike) -> None:
        name = frame or robot.tip_frame
        fid = robot.frame_id(name)  # ModelError listing the links if absent
        o = np.asarray(offset, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ParameterError("offset", offset, "must be 3 finite numbers [m] in the frame's axes")
        model = robot.model.copy()
        parent = model.frames[fid]
        placement = parent.placement * pin.SE3(np.eye(3), o)
        self.fid = model.addFrame(
            pin.Frame(f"{name}_ik_point", parent.parentJoint, fid, placement, pin.FrameType.OP_FRAME), False
        )
        self.model = model
        self.data = model.createData()
        self.name = name
        self.offset = o
        self.n = robot.n
        self._zero = np.zeros(robot.n)

    def position(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.fid).translation.copy()

    def position_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        return self.data.oMf[self.fid].translation.copy(), J

    def kinematics(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, positional Jacobian (3, n) and ``dJ dq`` (3,) at ``(q, dq)``."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, dq, self._zero)
        x = pin.updateFramePlacement(model, data, self.fid).translation.copy()
        pin.computeJointJacobians(model, data)
        J = pin.getFrameJacobian(model, data, self.fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        drift = pin.getFrameClassicalAcceleration(model, data, self.fid, pin.LOCAL_WORLD_ALIGNED).linear
        return x, J, np.array(drift)


def _inv3(a: float, b: float, c: float, d: float, e: float, f: float, g: float, h: float,
          i: float) -> np.ndarray:
    """Inverse of the 3x3 matrix ``[[a, b, c], [d, e, f], [g, h, i]]`` by cofactors
    (``numpy.linalg`` costs ~20 us per call on such a small matrix)."""
    c00, c01, c02 = e * i - f * h, c * h - b * i, b * f - c * e
    det = a * c00 + d * c01 + g * c02
    return np.array(((c00, c01, c02),
                     (f * g - d * i, a * i - c * g, c * d - a * f),
                     (d * h - e * g, b * g - a * h, a * e - b * d))) / det


def _pinv_and_projector(J: np.ndarray, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """``J^+ = J^T (J J^T + damping^2 I)^-1`` and ``N = I - J^# J``, for a (3, n) ``J``.

    ``N`` uses the (barely regularised) plain pseudo-inverse ``J^#``: it is then
    a projector onto the null space of ``J``, so the posture term does not leak
    into the task (through the damped ``J^+`` it would leak ``damping^2 / s^2``).
    """
    (a, b, c), (d, e, f), (g, h, i) = (J @ J.T).tolist()
    lam = damping * damping
    tiny = 1e-12 * max(1.0, a + e + i)
    Jt = J.T
    Jp = Jt @ _inv3(a + lam, b, c, d, e + lam, f, g, h, i + lam)
    N = -(Jt @ (_inv3(a + tiny, b, c, d, e + tiny, f, g, h, i + tiny) @ J))
    N[np.diag_indices_from(N)] += 1.0
    return Jp, N


def inverse_kinematics(
    robot: ElasticRobot,
    target: ArrayLike,
    q_init: ArrayLike,
    *,
    frame: str | None = None,
    offset: ArrayLike = (0.0, 0.0, 0.0),
    posture: ArrayLike | None = None,
    posture_gain: float = 0.5,
    damping: float = 1e-3,
    tol: float = 1e-10,
    max_iter: int = 500,
) -> np.ndarray:
    """Joint positions that put a point of a frame at ``target``: damped Gauss-Newton.

    Iterates ``q += J^+ (target - x(q)) + N posture_gain (posture - q)`` with
    ``J^+ = J^T (J J^T + damping^2 I)^-1`` and ``N = I - J^# J`` the projector
    onto the null space of ``J`` (``J^#`` the plain pseudo-inverse). For a
    redundant arm (n > 3) the null-space term converges to the configuration
    reaching ``target`` closest to ``posture`` (default ``q_init``); warm-start
    it from a nearby solution along a path.

    Args:
        robot: the robot (its Pinocchio model).
        target: world position [m] (3,).
        q_init: starting guess (n,).
        frame: the frame (default: the robot's tip frame).
        offset: the point in the frame's axes [m].
        posture: preferred configuration (n,) for the null space, or None for
            ``q_init``.
        posture_gain: step of the null-space term per iteration, in (0, 1].
        damping: ``lambda`` of the damped pseudo-inverse [m].
        tol: stop when the position error [m] and the null-space step are below it.
        max_iter: iteration limit.

    Raises:
        ParameterError: the target was not reached to ``1e3 * tol`` (the
            message gives the remaining error: out of reach, or a bad guess).
    """
    point = _TipPoint(robot, frame, offset)
    return _solve_ik(point, np.asarray(target, dtype=float), robot._vector("q_init", q_init).copy(),
                     None if posture is None else robot._vector("posture", posture),
                     posture_gain, damping, tol, max_iter)


def _solve_ik(point: _TipPoint, target: np.ndarray, q: np.ndarray, posture: np.ndarray | None,
              gain: float, damping: float, tol: float, max_iter: int) -> np.ndarray:
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ParameterError("target", target, "must be 3 finite numbers [m]")
    if not 0.0 < gain <= 1.0:
        raise ParameterError("posture_gain", gain, "must be in (0, 1]")
    post = q.copy() if posture is None else posture
    err = np.inf
    for _ in range(max_iter):
        x, J = point.position_jacobian(q)
        e = target - x
        err = float(np.linalg.norm(e))
        Jp, N = _pinv_and_projector(J, damping)
        step = Jp @ e
        null = N @ (gain * (post - q))
        q = q + step + null
        if err < tol and float(np.linalg.norm(null)) < tol:
            break
    err = float(np.linalg.norm(target - point.position(q)))
    if not err < 1e3 * tol:
        raise ParameterError(
            "target", tuple(float(v) for v in target),
            f"inverse kinematics of {point.name!r} did not converge: {err:.3g} m left after "
            f"{max_iter} iterations (out of reach, or start from a better q_init)",
        )
    return q


def cartesian_trajectory(
    robot: ElasticRobot,
    path: Any,
    q_init: ArrayLike,
    *,
    duration: float | None = None,
    period: float = 1e-3,
    frame: str | None = None,
    offset: ArrayLike = (0.0, 0.0, 0.0),
    posture: ArrayLike | None = None,
    task_bandwidth: float = 30.0,
    posture_stiffness: float = 4.0,
    damping: float = 1e-3,
    check_limits: bool = True,
) -> PlannedTrajectory:
    """Joint motion that moves a point of a frame along a Cartesian ``path``.

    The start configuration is :func:`inverse_kinematics` of ``path`` at t = 0
    from ``q_init``; then second-order closed-loop inverse kinematics (module
    docstring) is integrated with RK4 on the grid ``0, period, ..., duration``.
    The path's velocity should be continuous (e.g. :class:`CartesianWaypointPath`
    or a path at rest at t = 0); a velocity jump is followed through the
    feedback gains.

    Args:
        robot: the robot.
        path: an object with ``evaluate(t, order)`` returning position,
            velocity and acceleration [m, m/s, m/s^2] ((N, 3) each), e.g.
            :class:`CartesianWaypointPath`.
        q_init: a configuration near the start of the path (n,); also the
            default posture.
        duration: [s] (default: the path's last waypoint time, if it has one).
        period: grid step [s] (the control period).
        frame: the frame moved (default: the robot's tip frame).
        offset: the point in the frame's axes [m].
        posture: preferred configuration for the null space (default: the start
            configuration).
        task_bandwidth: ``omega`` [1/s] of the task-error feedback
            (``K_P = omega^2``, ``K_D = 2 omega``).
        posture_stiffness: ``k_0`` [1/s^2] of the null-space posture term
            (``d_0 = 2 sqrt(k_0)``).
        damping: ``lambda`` of the damped pseudo-inverse [m].
        check_limits: raise if the joint motion leaves the URDF position limits.

    Returns:
        A :class:`PlannedTrajectory` with ``d3q``, ``d4q`` (central differences
        of ``ddq`` on the grid); ``sample`` interpolates it (quintic Hermite in
        ``q, dq, ddq``; cubic Hermite in ``d3q``). ``info["tip_error_max"]`` is
        the largest distance [m] between the point and the path on the grid.

    Raises:
        ParameterError: unreachable start, bad arguments, joint limits.
        ModelError: unknown frame.
    """
    point = _TipPoint(robot, frame, offset)
    if duration is None:
        times = getattr(path, "times", None)
        if times is None:
            raise ParameterError("duration", None, "give the duration: the path has no waypoint times")
        duration = float(np.asarray(times)[-1])
    t = _grid(period, float(duration))
    h = float(period)
    q0 = _solve_ik(point, np.asarray(path.evaluate(t[:1], 0)[0][0], dtype=float),
                   robot._vector("q_init", q_init).copy(), None, 0.5, damping, 1e-12, 1000)
    post = q0.copy() if posture is None else robot._vector("posture", posture).copy()
    kp, kd = task_bandwidth**2, 2.0 * task_bandwidth
    k0, d0 = float(posture_stiffness), 2.0 * math.sqrt(float(posture_stiffness))

    # the path at the nodes and at the midpoints (RK4's intermediate stages)
    t_all = np.concatenate([t, t[:-1] + 0.5 * h])
    p_all, v_all, a_all = (np.asarray(x) for x in path.evaluate(t_all, 2))
    N = t.size

    def accel(i: int, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, float]:
        x, J, drift = point.kinematics(q, dq)
        Jp, N = _pinv_and_projector(J, damping)
        task = a_all[i] - drift + kd * (v_all[i] - J @ dq) + kp * (p_all[i] - x)
        null = N @ (k0 * (post - q) - d0 * dq)
        return Jp @ task + null, float(np.linalg.norm(p_all[i] - x))

    q = np.empty((N, robot.n))
    dq = np.empty((N, robot.n))
    ddq = np.empty((N, robot.n))
    err = np.empty(N)
    q[0] = q0
    x0, J0 = point.position_jacobian(q0)
    dq[0] = _pinv_and_projector(J0, damping)[0] @ v_all[0]
    for k in range(N):
        a1, err[k] = accel(k, q[k], dq[k])
        ddq[k] = a1
        if k == N - 1:
            break
        mid = N + k
        qk, vk = q[k], dq[k]
        a2, _ = accel(mid, qk + 0.5 * h * vk, vk + 0.5 * h * a1)
        v2 = vk + 0.5 * h * a1
        a3, _ = accel(mid, qk + 0.5 * h * v2, vk + 0.5 * h * a2)
        v3 = vk + 0.5 * h * a2
        v4 = vk + h * a3
        a4, _ = accel(k + 1, qk + h * v3, v4)
        q[k + 1] = qk + h / 6.0 * (vk + 2.0 * v2 + 2.0 * v3 + v4)
        dq[k + 1] = vk + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not np.all(np.isfinite(q[k + 1])):
            raise ParameterError("path", float(t[k + 1]), "inverse kinematics diverged (a singularity?)")
    if N > 2:
        d3q = np.gradient(ddq, h, axis=0, edge_order=2)
        d4q = np.gradient(d3q, h, axis=0, edge_order=2)
    else:
        d3q = np.zeros_like(ddq)
        d4q = np.zeros_like(ddq)
    if check_limits:
        _check_limits(robot, q, t, "at t =", "or check_limits=False")
    sampler = _hermite_sampler(t, q, dq, ddq, d3q, d4q)
    info = {
        "kind": "cartesian",
        "frame": point.name,
        "offset": point.offset.tolist(),
        "q_start": q0.tolist(),
        "posture": post.tolist(),
        "tip_error_max": float(err.max()),
        "task_bandwidth": task_bandwidth,
        "posture_stiffness": posture_stiffness,
    }
    if hasattr(path, "points"):
        info["points"] = np.asarray(path.points).tolist()
        info["times"] = np.asarray(path.times).tolist()
    return PlannedTrajectory(t, q, dq, ddq, d3q, d4q, sampler=sampler, info=info)


def _hermite_sampler(t: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                     d3q: np.ndarray, d4q: np.ndarray) -> Callable[[np.ndarray, int], tuple[np.ndarray, ...]]:
    """Interpolation of grid values: quintic Hermite in (q, dq, ddq), cubic Hermite in (d3q, d4q)."""
    t = t.copy()

    def sampler(tt: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
        if t.size == 1:
            rows = (q, dq, ddq, d3q, d4q)[: order + 1]
            return tuple(np.repeat(r[:1], tt.size, axis=0) for r in rows)
        k = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.size - 2)
        h = (t[k + 1] - t[k])[:, None]
        s = ((tt - t[k])[:, None]) / h  # may leave [0, 1] slightly outside the grid
        p0, v0, a0 = q[k], dq[k] * h, ddq[k] * h**2
        p1, v1, a1 = q[k + 1], dq[k + 1] * h, ddq[k + 1] * h**2
        dp = p1 - p0
        c = [p0, v0, 0.5 * a0,
             10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
             -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
             6 * dp - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1]
        out = []
        coeffs = c
        for m in range(min(order, 2) + 1):
            val = np.zeros_like(p0)
            for i in reversed(range(len(coeffs))):
                val = val * s + coeffs[i]
            out.append(val / h**m)
            coeffs = [i * coeffs[i] for i in range(1, len(coeffs))]
        if order >= 3:
            j0, g0 = d3q[k], d4q[k] * h
            j1, g1 = d3q[k + 1], d4q[k + 1] * h
            dj = j1 - j0
            b = [j0, g0, 3 * dj - 2 * g0 - g1, -2 * dj + g0 + g1]
            out.append(((b[3] * s + b[2]) * s + b[1]) * s + b[0])
            if order >= 4:
                out.append(((3 * b[3] * s + 2 * b[2]) * s + b[1]) / h)
        return tuple(out)

    return sampler


def joint_limit_violations(robot: ElasticRobot, trajectory: Any) -> list[dict[str, Any]]:
    """Where a trajectory leaves the URDF position limits: one dict per joint that does.

    Keys ``joint``, ``lower``, ``upper``, ``min``, ``max``, ``first_time``.
    Joints without limits in the URDF (or read as unbounded) are skipped.
    """
    return _limit_violations(robot, np.asarray(trajectory.q, dtype=float), np.asarray(trajectory.t, dtype=float))


def _limit_violations(robot: ElasticRobot, q: np.ndarray, t: np.ndarray) -> list[dict[str, Any]]:
    lo, hi = np.asarray(robot.model.lowerPositionLimit), np.asarray(robot.model.upperPositionLimit)
    out = []
    for i, name in enumerate(robot.joint_names):
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or lo[i] >= hi[i]:
            continue  # no limits in the URDF
        bad = (q[:, i] < lo[i] - 1e-9) | (q[:, i] > hi[i] + 1e-9)
        if bad.any():
            out.append({"joint": name, "lower": float(lo[i]), "upper": float(hi[i]),
                        "min": float(q[:, i].min()), "max": float(q[:, i].max()),
                        "first_time": float(t[np.argmax(bad)])})
    return out


def _check_limits(robot: ElasticRobot, q: np.ndarray, t: np.ndarray, where: str, hint: str) -> None:
    bad = _limit_violations(robot, q, t)
    if bad:
        b = bad[0]
        raise ParameterError(
            b["joint"], (b["min"], b["max"]),
            f"leaves its position limits [{b['lower']:.4g}, {b['upper']:.4g}] rad ({where} "
            f"{b['first_time']:g} s); choose other waypoints ({hint})",
        )


# ------------------------------------------------------------------------ control
def motor_pd_gains(
    robot: ElasticRobot,
    q: ArrayLike,
    *,
    bandwidth: float = 20.0,
    damping_ratio: float = 1.0,
    control_period: float = 1e-3,
) -> ControlGains:
    """Per-joint gains of the motor PD law (eq. 22) for a closed-loop bandwidth.

    Below the joint's elastic resonance the motor and its link move together,
    an inertia ``m_i = B_i + M_ii(q)``; the PD on the motor position then gives
    ``m_i s^2 + K_D,i s + K_P,i``, so::

        K_P,i = m_i omega^2,    K_D,i = 2 zeta omega m_i

    With gravity feedforward only (eq. 22, no velocity reference) a joint
    moving at ``dq`` lags by about ``K_D / K_P * dq = 2 zeta / omega * dq``.

    Args:
        robot: the robot (``B`` and ``M(q)``).
        q: the configuration whose ``M_ii`` is used (e.g. the trajectory's start).
        bandwidth: ``omega`` [rad/s], well below the elastic resonances
            ``sqrt(K_J / B)`` (the Panda's: 140-220 rad/s) and the control rate.
        damping_ratio: ``zeta``.
        control_period: [s]; ParameterError if ``K_D T / B_i >= 1`` (the
            sampled motor velocity loop would ring or go unstable).
    """
    w, z = float(bandwidth), float(damping_ratio)
    if not (math.isfinite(w) and w > 0 and math.isfinite(z) and z > 0):
        raise ParameterError("bandwidth", (bandwidth, damping_ratio), "bandwidth and damping_ratio must be > 0")
    m = robot.motor_inertia + np.diag(robot.mass_matrix(q))
    kp, kd = m * w**2, 2.0 * z * w * m
    ratio = kd * float(control_period) / robot.motor_inertia
    if np.any(ratio >= 1.0):
        i = int(np.argmax(ratio))
        raise ParameterError(
            "bandwidth", bandwidth,
            f"K_D T / B = {ratio[i]:.2f} >= 1 on joint {robot.joint_names[i]!r}: lower the bandwidth "
            "or the control period",
        )
    return ControlGains(kp=kp, kd=kd)


# -------------------------------------------------------------------------- study
def run_study(
    robot: ElasticRobot,
    trajectory: Any,
    contacts: ContactSchedule | Iterable[PointForce] = (),
    *,
    gains: ControlGains | None = None,
    feedforward: str = "gravity",
    monitor_gain: float = 900.0,
    monitor_friction: Any = "plant",
    threshold: float = 2.0,
    sensors: SensorModel | None = None,
    plant_step: float = 1e-4,
    initial_state: State | None = None,
    progress: bool = False,
    name: str = "study",
    metadata: Mapping[str, Any] | None = None,
) -> SimulationResult:
    """The report's collision study on any robot: PD control along a trajectory, contacts, energy residual.

    The robot starts in static equilibrium at ``trajectory.q[0]`` and is
    driven by :class:`~elasticjoint.control.MotorPDController` (eq. 22 with
    ``feedforward="gravity"``) at the trajectory's grid rate, while the
    contacts push; :class:`~elasticjoint.monitors.EnergyResidual` (eq. 13)
    watches, with the plant's own motor friction model by default.

    Args:
        robot: the plant (and the controller's and monitor's model).
        trajectory: e.g. :func:`joint_trajectory` or :func:`cartesian_trajectory`
            (grid from t = 0; its step is the control period, its span the duration).
        contacts: point forces on any link or frame of ``robot``.
        gains: default :func:`motor_pd_gains` at ``trajectory.q[0]``.
        feedforward: ``"gravity"`` (eq. 22) or ``"full"``.
        monitor_gain: ``k_sigma`` [1/s].
        monitor_friction: ``"plant"`` (the robot's motor friction), None (no
            friction term, eq. 26), or a friction model / viscous coefficient.
        threshold: ``eps_sigma`` [W] of the detector.
        sensors: measurement model (default ideal).
        plant_step: integrator step [s].
        initial_state: default the equilibrium at ``trajectory.q[0]``.
        progress: show a progress bar.
        name: recorded in the metadata.
        metadata: more metadata.

    Returns:
        The :class:`~elasticjoint.simulation.SimulationResult`, with the signal
        ``sigma``, the columns of :func:`elasticjoint.scenarios.run_scenario`
        (``tip_*``, ``tip_d_*``, ``tip_v_*``, ``tip_vd_*``,
        ``contact_<label>_p*``/``_f*``, ``collision``) and in ``metadata``:
        ``threshold``, ``monitor_gain``, ``events`` (list of dicts),
        ``detections`` (:func:`contact_detections`), ``gains``, ``contacts``.
    """
    t = np.asarray(trajectory.t, dtype=float)
    if t.size < 2 or abs(t[0]) > 1e-12:
        raise ParameterError("trajectory.t", t[:2], "must be a grid of at least two times starting at 0")
    period = float(t[1] - t[0])
    duration = float(t[-1])
    info = getattr(trajectory, "info", None) or {}
    if feedforward == "full" and info.get("kind") == "joint waypoints" and info.get("law") == "quintic":
        raise ParameterError(
            "feedforward", feedforward,
            "needs a trajectory with continuous jerk (theta_d'' differentiates it): build it with "
            "joint_trajectory(..., law='septic'); a quintic's jerk jumps at every waypoint",
        )
    schedule = contacts if isinstance(contacts, ContactSchedule) else ContactSchedule(contacts)
    q_start = np.asarray(trajectory.q[0], dtype=float)
    if gains is None:
        gains = motor_pd_gains(robot, q_start, control_period=period)
    if monitor_friction == "plant":
        friction = robot.motor_friction
    else:
        friction = monitor_friction
    monitor = EnergyResidual(robot, monitor_gain, friction, name="sigma")
    bound = schedule.bind(robot)
    controller = MotorPDController(robot, trajectory, gains, feedforward)
    violations = joint_limit_violations(robot, trajectory)
    if violations:
        warnings.warn(f"the trajectory leaves joint limits: {violations}", stacklevel=2)
    kp, kd = gains.arrays(robot.n)
    meta = {
        "study": name,
        "robot": robot.name,
        "threshold": float(threshold),
        "monitor_gain": float(monitor_gain),
        "feedforward": feedforward,
        "gains": {"kp": kp.tolist(), "kd": kd.tolist()},
        "contacts": [asdict(c) for c in schedule],
        "trajectory": dict(getattr(trajectory, "info", {}) or {}),
        **dict(metadata or {}),
    }
    result = simulate(
        robot,
        duration,
        initial_state if initial_state is not None else robot.equilibrium_state(q_start),
        controller=controller,
        external=bound,
        sensors=sensors,
        monitors=[monitor],
        plant_step=plant_step,
        control_period=period,
        progress=progress,
        metadata=meta,
    )
    add_log_columns(result, robot, trajectory, bound, threshold)
    events = find_events(result.t, result.signals["sigma"], threshold, "sigma")
    result.metadata["events"] = [e.to_dict() for e in events]
    result.metadata["detections"] = contact_detections(result, schedule, threshold, 5.0 / monitor_gain)
    return result


def contact_detections(
    result: SimulationResult,
    contacts: ContactSchedule | Iterable[PointForce],
    threshold: float = 2.0,
    settling: float = 5.0 / 900.0,
    signal: str = "sigma",
) -> list[dict[str, Any]]:
    """Per contact: was ``|sigma| > threshold`` while it acted (or within ``settling`` after)?

    Keys: ``label``, ``link``, ``start``, ``end``, ``detected``,
    ``first_detection`` [s], ``delay`` [s] after ``start``, ``peak`` [W]
    (largest ``|sigma|`` in the window), ``external_power_peak`` [W]
    (largest ``|dq^T tau_ext|``, what sigma estimates).
    """
    schedule = contacts if isinstance(contacts, ContactSchedule) else ContactSchedule(contacts)
    t = result.t
    sigma = np.asarray(result.signals[signal])
    power = np.einsum("ij,ij->i", result.dq, result.tau_ext)
    out = []
    for lab, c in zip(contact_labels(schedule), schedule, strict=True):
        window = (t > c.start) & (t <= c.end + settling)
        hits = np.flatnonzero(window & (np.abs(sigma) > threshold))
        out.append({
            "label": lab,
            "link": c.link,
            "start": c.start,
            "end": c.end,
            "detected": bool(hits.size),
            "first_detection": float(t[hits[0]]) if hits.size else None,
            "delay": float(t[hits[0]] - c.start) if hits.size else None,
            "peak": float(np.max(np.abs(sigma[window]))) if window.any() else 0.0,
            "external_power_peak": float(np.max(np.abs(power[window]))) if window.any() else 0.0,
        })
    return out


def quiet_sigma(
    result: SimulationResult,
    contacts: ContactSchedule | Iterable[PointForce] = (),
    settling: float = 5.0 / 900.0,
    signal: str = "sigma",
) -> float:
    """Largest ``|sigma|`` [W] while no contact acts and none ended within ``settling``."""
    schedule = contacts if isinstance(contacts, ContactSchedule) else ContactSchedule(contacts)
    t = result.t
    quiet = np.ones(t.size, dtype=bool)
    for c in schedule:
        quiet &= ~((t > c.start) & (t <= c.end + settling))
    v = np.abs(np.asarray(result.signals[signal]))[quiet]
    return float(v.max()) if v.size else 0.0


def plot_study(
    result: SimulationResult,
    *,
    threshold: float | None = None,
    title: str | None = None,
) -> Any:
    """A :class:`matplotlib.figure.Figure` of a :func:`run_study` result (no pyplot state).

    Three panels over time: the tool tip (desired dashed, actual solid); the
    energy residual ``sigma`` with the true external power ``dq^T tau_ext``
    it estimates, the threshold and the detections; the contact forces.
    Contact intervals are shaded. Save it with ``fig.savefig(path)``.
    """
    from matplotlib.figure import Figure

    meta = result.metadata
    eps = float(meta.get("threshold", 2.0) if threshold is None else threshold)
    contacts = [PointForce(**{**c, "force": tuple(c["force"]), "offset": tuple(c["offset"])})
                for c in meta.get("contacts", [])]
    labels = contact_labels(contacts)
    t = result.t
    cols = result.columns
    fig = Figure(figsize=(10, 8), layout="constrained")
    ax_tip, ax_sig, ax_f = fig.subplots(3, 1, sharex=True, height_ratios=(1.0, 1.4, 0.8))
    for ax_name, color in zip("xyz", ("C0", "C1", "C2"), strict=True):
        if f"tip_{ax_name}" in cols:
            ax_tip.plot(t, cols[f"tip_d_{ax_name}"], "--", color=color, lw=1.0)
            ax_tip.plot(t, cols[f"tip_{ax_name}"], color=color, lw=1.2, label=ax_name)
    ax_tip.set_ylabel("tool tip [m]")
    ax_tip.legend(loc="best", ncols=3, fontsize=8, title="actual (solid), desired (dashed)",
                  title_fontsize=8)
    power = np.einsum("ij,ij->i", result.dq, result.tau_ext)
    sigma = result.signals["sigma"]
    ax_sig.plot(t, power, color="0.6", lw=2.5, label=r"true $\dot q^T \tau_{ext}$")
    ax_sig.plot(t, sigma, color="C0", lw=1.0, label=r"energy residual $\sigma$ (eq. 13)")
    for level in (eps, -eps):
        ax_sig.axhline(level, color="C3", ls=":", lw=1.0)
    ax_sig.text(t[0], eps, f" threshold ±{eps:g} W", color="C3", va="bottom", fontsize=8)
    above = np.abs(sigma) > eps
    if above.any():
        ax_sig.fill_between(t, 0, 0.04, where=above, transform=ax_sig.get_xaxis_transform(),
                            color="C3", alpha=0.7, lw=0, label="|σ| > threshold: collision")
    ax_sig.set_ylabel("power [W]")
    for lab, c in zip(labels, contacts, strict=True):
        f = np.linalg.norm(np.stack([cols[f"contact_{lab}_f{a}"] for a in "xyz"], axis=1), axis=1)
        ax_f.plot(t, f, lw=1.2, label=f"{lab} ({c.link})")
        for ax in (ax_tip, ax_sig, ax_f):
            ax.axvspan(c.start, c.end, color="0.85", alpha=0.5, lw=0)
        ax_sig.text(0.5 * (c.start + c.end), 0.97, lab, transform=ax_sig.get_xaxis_transform(),
                    ha="center", va="top", fontsize=8)
    first = [(d["first_detection"], sigma[int(round((d["first_detection"] - t[0]) / result.control_period))])
             for d in meta.get("detections", []) if d["detected"]]
    if first:
        ax_sig.plot(*zip(*first, strict=True), "v", color="C3", ms=6, ls="none", label="first detection")
    ax_sig.legend(loc="lower left", fontsize=8)
    ax_f.set_ylabel("|F_ext| [N]")
    ax_f.set_xlabel("t [s]")
    if contacts:
        ax_f.legend(loc="upper right", fontsize=8)
    for ax in (ax_tip, ax_sig, ax_f):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or f"{result.robot_name}: energy-residual collision detection")
    return fig
