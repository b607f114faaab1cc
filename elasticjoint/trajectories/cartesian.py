"""Tool-tip paths and their joint motion: Cartesian waypoints and Pinocchio-based inverse kinematics.

* :class:`CartesianWaypointPath`: straight tool-tip segments through points,
  with the timing laws of :class:`~elasticjoint.trajectories.joint.WaypointSpline`.
* :func:`inverse_kinematics`: damped least squares Gauss-Newton on a frame's
  position, with a null-space posture term for redundant arms.
* :func:`cartesian_trajectory`: a tool-tip path turned into joint motion: the
  start from :func:`inverse_kinematics`, then second-order closed-loop inverse
  kinematics along the path::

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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..model.robot import ElasticRobot
from .joint import PlannedTrajectory, WaypointSpline, control_grid, refuse_limit_violations
from .protocols import CartesianPath

__all__ = ["CartesianWaypointPath", "TipWaypoints", "inverse_kinematics", "cartesian_trajectory"]



@dataclass(frozen=True, eq=False)
class CartesianWaypointPath:
    """A tool-tip path of straight segments through points, at rest at each.

    Implements :class:`elasticjoint.trajectories.protocols.CartesianPath`
    (``evaluate(t, order)``), like the report's :class:`~elasticjoint.trajectories.report_path.ReportPath`.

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
    path: CartesianPath,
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
    t = control_grid(period, float(duration))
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
        refuse_limit_violations(robot, q, t, "at t =", "or check_limits=False")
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


@dataclass(frozen=True)
class TipWaypoints:
    """A tool-tip task as data, planned for a robot when a run is prepared.

    The tip rests at the first point until its time, moves through the
    points along straight segments (:class:`CartesianWaypointPath`) and rests
    at the last one until the end of the run; :meth:`plan` solves the inverse
    kinematics from ``q_init`` (:func:`cartesian_trajectory`).

    Attributes:
        points: the tool tip's positions in the world [m], ``(m, 3)``.
        times: the arrival times [s], strictly increasing.
        q_init: a configuration near the first point, where the inverse kinematics starts [rad or m].
    """

    points: tuple[tuple[float, float, float], ...]
    times: tuple[float, ...]
    q_init: tuple[float, ...]

    def plan(self, robot: ElasticRobot, duration: float, period: float) -> PlannedTrajectory:
        """The joint trajectory of ``robot`` on the control grid of ``period`` [s] over ``duration`` [s]."""
        pts = np.asarray(self.points, dtype=float)
        tw = np.asarray(self.times, dtype=float)
        # at rest at the first point before its time, and after the last one
        pts = np.vstack([pts[:1], pts, pts[-1:]])
        tw = np.concatenate([[0.0], tw, [max(duration, tw[-1] + period)]])
        if tw[1] <= 0.0:
            pts, tw = pts[1:], tw[1:]
        return cartesian_trajectory(robot, CartesianWaypointPath(pts, tw), np.asarray(self.q_init, dtype=float),
                                    duration=duration, period=period)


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
