"""Motor-side PD control with gravity compensation (eq. 22) and a full feedforward option.

The report's law (section 5.1)::

    tau_m = tau_d + K_P (theta_d - theta) - K_D theta_dot
    theta_d = q_d + K_J^-1 g(q_d),    tau_d = g(q_d)                      (eq. 22)

uses only the motor encoders and the desired link positions. The option
``feedforward="full"`` uses the elastic-joint inverse dynamics along the
desired trajectory instead::

    tau_Jd  = M(q_d) q_d'' + C(q_d, q_d') q_d' + g(q_d)            (link side, eq. 4)
    theta_d = q_d + K_J^-1 tau_Jd,   theta_d' = q_d' + K_J^-1 tau_Jd'
    tau_d   = B theta_d'' + tau_Jd                                  (motor side, eq. 5)
    tau_m   = tau_d + K_P (theta_d - theta) + K_D (theta_d' - theta_dot)

``tau_Jd'`` comes from Pinocchio's RNEA derivatives and the trajectory's third
derivative; ``theta_d''`` from a forward difference of ``theta_d'`` along the
trajectory, inside each smooth piece of it. Everything that depends only on time is computed once, for the
whole trajectory, when the controller is built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._checks import as_torque
from ..errors import ParameterError, SimulationError
from ..measurement import Measurement
from ..model.robot import ElasticRobot
from ..trajectories.protocols import LazyTrajectory, Trajectory

__all__ = ["ControlGains", "MotorPDController"]

FEEDFORWARD_MODES = ("gravity", "full")


@dataclass(frozen=True)
class ControlGains:
    """Gains of eq. 22, scalars or one per joint.

    Attributes:
        kp: ``K_P`` [Nm/rad], > 0 (report: 150).
        kd: ``K_D`` [Nms/rad], > 0 (report: 50).
    """

    kp: ArrayLike = 150.0
    kd: ArrayLike = 50.0

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for name in ("kp", "kd"):
            value = getattr(self, name)
            arr = np.atleast_1d(np.asarray(value, dtype=float))
            if arr.size == 1:
                arr = np.full(n, arr[0])
            if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
                raise ParameterError(name, value, f"must be > 0, a scalar or {n} values")
            out.append(arr)
        return out[0], out[1]


class MotorPDController:
    """The motor PD law of eq. 22 on a desired joint trajectory sampled at the control rate.

    Args:
        robot: the controller's model of the robot (gravity, B, K_J).
        trajectory: desired joint trajectory with arrays ``t`` (uniform grid [s]),
            ``q``, ``dq``, ``ddq`` (and ``d3q`` for ``feedforward="full"``), and a
            ``sample(times)`` method (see :mod:`elasticjoint.trajectories`); or a
            lazily sampled one (``lazy = True``, e.g. ``joint_trajectory(...,
            tabulate=False)``), whose desired motor trajectory is computed
            ``chunk`` samples at a time as the run reaches them.
        chunk: samples per computed piece of a lazily sampled trajectory (default 10000).
        gains: :class:`ControlGains`.
        feedforward: ``"gravity"`` (eq. 22, the report's law) or ``"full"``.

    Calling the controller with ``(t, measurement)`` looks the desired values
    up at the grid index of ``t``; ``t`` must lie on the grid.
    """

    def __init__(
        self,
        robot: ElasticRobot,
        trajectory: Trajectory | LazyTrajectory,
        gains: ControlGains | None = None,
        feedforward: str = "gravity",
        *,
        chunk: int = 10000,
    ) -> None:
        if feedforward not in FEEDFORWARD_MODES:
            raise ParameterError("feedforward", feedforward, f"must be one of {FEEDFORWARD_MODES}")
        self.robot = robot
        self.gains = gains or ControlGains()
        self.kp, self.kd = self.gains.arrays(robot.n)
        self.feedforward = feedforward
        self.trajectory = trajectory
        self.lazy = bool(getattr(trajectory, "lazy", False))
        if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
            raise ParameterError("chunk", chunk, "must be a whole number of samples >= 1")
        self.chunk = int(chunk)
        if self.lazy:  # sampled where needed, chunk samples at a time: bounded memory for any duration
            self.t0, self.period, self.t_end = 0.0, float(trajectory.period), float(trajectory.duration)
            self.samples = int(round(self.t_end / self.period)) + 1
            if trajectory.n != robot.n:
                raise ParameterError("trajectory", trajectory.n, f"has {trajectory.n} joints, the robot {robot.n}")
        else:
            t = np.asarray(trajectory.t, dtype=float)
            if t.ndim != 1 or t.size < 2:
                raise ParameterError("trajectory.t", t, "must be a 1-D grid of at least two times")
            qd = np.asarray(trajectory.q, dtype=float)
            if qd.shape != (t.size, robot.n):
                raise ParameterError("trajectory.q", qd.shape, f"must have shape ({t.size}, {robot.n})")
            self.t0 = float(t[0])
            self.period = float(t[1] - t[0])
            self.t_end = float(t[-1])
            self.samples = t.size
        # sampled motor loop: B dtheta_(k+1) = B dtheta_k - K_D T dtheta_k + ...: diverges for K_D T / B >= 2
        ratio = self.kd * self.period / robot.motor_inertia
        if np.any(ratio >= 2.0):
            j = int(np.argmax(ratio))
            raise ParameterError(
                "kd", self.gains.kd,
                f"K_D T / B = {ratio[j]:.3g} >= 2 on joint {robot.joint_names[j]!r} (T = {self.period:g} s): the sampled "
                "motor loop diverges; lower K_D below 2 B / T",
            )
        if feedforward == "full" and (getattr(trajectory, "order", 2) < 3 and getattr(trajectory, "d3q", None) is None):
            raise ParameterError("trajectory", "order < 3", "feedforward='full' needs d3q")
        self._chunk = -1
        self._k0 = 0
        if self.lazy:
            self._load(0)
        else:
            self.theta_d, self.dtheta_d, self.tau_d = self._tables(trajectory)

    def _tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(theta_d, dtheta_d, tau_d) (rows of ``traj``'s samples), read-only."""
        robot = self.robot
        model, data = robot.model, robot.model.createData()
        inv_k = 1.0 / robot.joint_stiffness
        qd = np.asarray(traj.q, dtype=float)
        if self.feedforward == "gravity":
            tau_jd = np.array([pin.computeGeneralizedGravity(model, data, q) for q in qd])
            theta_d = qd + tau_jd * inv_k
            dtheta_d = np.zeros_like(qd)
            tau_d = tau_jd
        else:
            tau_jd, dtau_jd = _link_torque_and_rate(robot, traj)
            theta_d = qd + tau_jd * inv_k
            dtheta_d = np.asarray(traj.dq) + dtau_jd * inv_k
            # forward difference: the trajectory is right-continuous, so t and t + delta lie in
            # the same smooth piece (a central difference would straddle the report's velocity
            # jumps at 10 and 20 s, or a quintic's jerk jumps at its waypoints)
            delta = 1e-4 * self.period
            _, dtau_p = _link_torque_and_rate(robot, traj.sample(np.asarray(traj.t) + delta))
            ddtheta = np.asarray(traj.ddq) + (dtau_p - dtau_jd) / delta * inv_k
            tau_d = robot.motor_inertia * ddtheta + tau_jd
        for arr in (theta_d, dtheta_d, tau_d):
            arr.setflags(write=False)
        return theta_d, dtheta_d, tau_d

    def _load(self, chunk: int) -> None:
        """The tables of samples ``chunk * self.chunk ..`` of a lazily sampled trajectory."""
        k0 = chunk * self.chunk
        k1 = min(self.samples, k0 + self.chunk)
        part = self.trajectory.sample(np.arange(k0, k1) * self.period)
        self.theta_d, self.dtheta_d, self.tau_d = self._tables(part)
        self._chunk, self._k0 = chunk, k0

    def index(self, t: float) -> int:
        """Grid index of time ``t``; ParameterError if ``t`` is off the grid."""
        k = int(round((t - self.t0) / self.period))
        if k < 0 or k >= self.samples or abs(self.t0 + k * self.period - t) > 1e-9:
            raise ParameterError(
                "t", t, f"is not a control instant of the trajectory ({self.t0:g}..{self.t_end:g} s "
                f"every {self.period:g} s)"
            )
        if self.lazy:
            chunk = k // self.chunk
            if chunk != self._chunk:
                self._load(chunk)
            return k - self._k0
        return k

    def __call__(self, t: float, measurement: Measurement) -> np.ndarray:
        """Motor torque ``tau_m`` [Nm] for the measurement at time ``t`` (eq. 22)."""
        k = self.index(t)
        return (
            self.tau_d[k]
            + self.kp * (self.theta_d[k] - measurement.theta)
            + self.kd * (self.dtheta_d[k] - measurement.dtheta)
        )


def _link_torque_and_rate(robot: ElasticRobot, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``tau_Jd = RNEA(q, dq, ddq)`` and its time derivative along the trajectory."""
    model, data = robot.model, robot.model.createData()
    q, dq, ddq, d3q = (np.asarray(a, dtype=float) for a in (traj.q, traj.dq, traj.ddq, traj.d3q))
    tau = np.empty_like(q)
    rate = np.empty_like(q)
    for i in range(q.shape[0]):
        dtau_dq, dtau_dv, M = pin.computeRNEADerivatives(model, data, q[i], dq[i], ddq[i])
        tau[i] = data.tau
        M = np.triu(M) + np.triu(M, 1).T
        rate[i] = dtau_dq @ dq[i] + dtau_dv @ ddq[i] + M @ d3q[i]
    return tau, rate


def _same_pd(a: MotorPDController, b: MotorPDController) -> bool:
    """The same law: the same gains and tables (so the same command for the same measurement)."""
    return a is b or (
        a.t0 == b.t0
        and a.period == b.period
        and np.array_equal(a.kp, b.kp)
        and np.array_equal(a.kd, b.kd)
        and np.array_equal(a.tau_d, b.tau_d)
        and np.array_equal(a.theta_d, b.theta_d)
        and np.array_equal(a.dtheta_d, b.dtheta_d)
    )


class _StackedPD:
    """Several :class:`MotorPDController` laws evaluated together on (m, n) measurements."""

    def __init__(self, controllers: Sequence[MotorPDController]) -> None:
        uniq: list[MotorPDController] = []
        which = []
        for c in controllers:
            for j, u in enumerate(uniq):
                if _same_pd(u, c):
                    which.append(j)
                    break
            else:
                uniq.append(c)
                which.append(len(uniq) - 1)
        self.laws = uniq
        self.which = np.array(which, dtype=int)
        self.kp = np.stack([u.kp for u in uniq])[self.which]
        self.kd = np.stack([u.kd for u in uniq])[self.which]
        self.tau_d = np.stack([u.tau_d for u in uniq])  # (U, T, n)
        self.theta_d = np.stack([u.theta_d for u in uniq])
        self.dtheta_d = np.stack([u.dtheta_d for u in uniq])

    def __call__(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        ks = [u.index(t) for u in self.laws]  # validates t, as each controller would
        if len(ks) == 1:
            k = ks[0]
            tau_d, theta_d, dtheta_d = self.tau_d[0, k], self.theta_d[0, k], self.dtheta_d[0, k]
        else:
            u = np.arange(len(ks))
            tau_d = self.tau_d[u, ks][self.which]
            theta_d = self.theta_d[u, ks][self.which]
            dtheta_d = self.dtheta_d[u, ks][self.which]
        return tau_d + self.kp * (theta_d - theta) + self.kd * (dtheta_d - dtheta)


class ControlStage:
    """The motor commands of ``V`` variants: one stage of the simulation loop.

    Args:
        controllers: per variant, ``controller(t, measurement) -> tau_m`` or None.
        constants: per variant, the constant torque [Nm] (n,) used where there is no controller.
        n: joints.

    One variant's controller is called with its (n,) measurement. In a batch,
    the variants driven by :class:`MotorPDController` laws are evaluated
    together on (m, n) arrays (the same operations, row by row); any other
    controller is called variant by variant with its own row of the measurement.
    Every command is checked: shape (n,) and finite.
    """

    def __init__(self, controllers: Sequence[Any], constants: Sequence[np.ndarray], n: int) -> None:
        self.V, self.n = len(controllers), n
        self.controllers = list(controllers)
        self.constant = np.array([np.zeros(n) if c is None else c for c in constants], dtype=float).reshape(-1, n)
        # the PD law is evaluated together for controllers whose call is MotorPDController's own
        pd_rows = [
            i for i, c in enumerate(controllers)
            if isinstance(c, MotorPDController) and type(c).__call__ is MotorPDController.__call__ and not c.lazy
        ]
        self.pd_rows = np.array(pd_rows, dtype=int)
        self.pd_all = len(pd_rows) == self.V
        self.pd = _StackedPD([controllers[i] for i in pd_rows]) if pd_rows and self.V > 1 else None
        self.generic = [i for i, c in enumerate(controllers) if c is not None and i not in set(pd_rows)]

    def reset(self) -> None:
        """Reset every controller that has a ``reset()`` method."""
        for c in self.controllers:
            reset = getattr(c, "reset", None)
            if callable(reset):
                reset()

    def command(self, t: float, measurement: Measurement) -> np.ndarray:
        """The commands at ``t``: (n,) for one variant, (V, n) for a batch.

        Raises:
            SimulationError: a controller returned something other than n finite torques.
        """
        if self.V == 1:
            c = self.controllers[0]
            if c is None:
                return self.constant[0]
            cmd = c(t, measurement)
            if (
                type(cmd) is not np.ndarray
                or cmd.dtype != np.float64
                or cmd.shape != (self.n,)
                or not math.isfinite(cmd.dot(cmd))
            ):
                cmd = as_torque(cmd, self.n, "the controller", t)
            return cmd
        out = self.constant.copy()
        if self.pd is not None:
            if self.pd_all:
                out = self.pd(t, measurement.theta, measurement.dtheta)
            else:
                r = self.pd_rows
                out[r] = self.pd(t, measurement.theta[r], measurement.dtheta[r])
        for i in self.generic:
            out[i] = as_torque(self.controllers[i](t, measurement.row(i)), self.n, "the controller", t)
        if not math.isfinite(float(np.einsum("ij,ij->", out, out))) and not np.isfinite(out).all():
            bad = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
            raise SimulationError(f"variant {bad}: the controller returned a non-finite torque {out[bad]!r}", t)
        return out


