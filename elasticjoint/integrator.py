"""The plant integrator: fixed-step semi-implicit (symplectic) Euler.

One step of length ``h`` on the state ``(q, dq, theta, dtheta)``::

    tau_J        = K_J (theta - q)                                    (eq. 1)
    q_ddot       = ABA(q, dq, tau_J + tau_ext [+ D_J (dtheta - dq) - tau_Fq(dq)])   (eq. 4)
    theta_ddot   = B^-1 (tau_m - tau_J - tau_F(dtheta) [- D_J (dtheta - dq)])        (eq. 5)
    dq     <- dq     + h q_ddot          velocities first ...
    dtheta <- dtheta + h theta_ddot
    q      <- q      + h dq              ... then positions with the new velocities
    theta  <- theta  + h dtheta

Without dissipation this map is symplectic: the energy ``E_J`` (eq. 8) is not
conserved exactly but oscillates within a band of width O(h) with no secular
drift. The state is kept in one buffer ``[q, theta, dq, dtheta]`` so that the
velocity and position updates are one vector operation each.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import ParameterError
from .friction import ViscousFriction
from .robot import ElasticRobot, State

__all__ = ["SemiImplicitEuler"]


class SemiImplicitEuler:
    """Fixed-step semi-implicit Euler for an :class:`ElasticRobot`.

    Args:
        robot: the robot.
        step: the plant step ``h`` [s], > 0.

    Attributes:
        buffer: ``[q, theta, dq, dtheta]`` (4n,), updated in place by :meth:`step`.
        q, theta, dq, dtheta: views into ``buffer``.
    """

    def __init__(self, robot: ElasticRobot, step: float = 1e-4) -> None:
        h = float(step)
        if not np.isfinite(h) or h <= 0.0:
            raise ParameterError("plant_step", step, "must be a positive number of seconds")
        self.robot = robot
        self.h = h
        n = robot.n
        self.n = n
        self._model = robot.model
        self._data = robot.model.createData()
        self.buffer = np.zeros(4 * n)
        self._pos = self.buffer[: 2 * n]
        self._vel = self.buffer[2 * n :]
        self.q = self.buffer[:n]
        self.theta = self.buffer[n : 2 * n]
        self.dq = self.buffer[2 * n : 3 * n]
        self.dtheta = self.buffer[3 * n :]
        self._acc = np.zeros(2 * n)
        self._ddq = self._acc[:n]
        self._ddtheta = self._acc[n:]
        self._tau_J = np.zeros(n)
        self._dv = np.zeros(2 * n)
        K = robot.joint_stiffness
        # tau_J = K (theta - q) as one product with the position half of the buffer
        self._stiffness_map = np.hstack([-np.diag(K), np.diag(K)])
        self._inv_b = 1.0 / robot.motor_inertia
        self._neg_inv_b = -self._inv_b
        friction = robot.motor_friction
        self._motor_friction = None if friction.is_zero else friction
        # viscous friction is linear: fold D_v / B into one precomputed factor
        self._viscous_over_b = (
            friction.coefficient * self._inv_b
            if isinstance(friction, ViscousFriction) and self._motor_friction is not None
            else None
        )
        self._damping = None if np.all(robot.joint_damping == 0.0) else robot.joint_damping
        self._link_friction = None if robot.link_friction.is_zero else robot.link_friction

    # ---------------------------------------------------------------- state
    def set_state(self, state: State) -> None:
        """Copy ``state`` into the buffer."""
        self.q[:] = state.q
        self.dq[:] = state.dq
        self.theta[:] = state.theta
        self.dtheta[:] = state.dtheta

    def get_state(self) -> State:
        """A copy of the current state."""
        return State(self.q.copy(), self.dq.copy(), self.theta.copy(), self.dtheta.copy())

    def joint_torque(self) -> np.ndarray:
        """``tau_J = K_J (theta - q)`` at the current state (new array) [Nm]."""
        return self._stiffness_map @ self._pos

    # ----------------------------------------------------------------- step
    def step(self, tau_m: np.ndarray, tau_ext: np.ndarray | None = None) -> None:
        """Advance the buffer by one plant step with motor torque ``tau_m`` [Nm].

        Args:
            tau_m: motor torque over the step (n,).
            tau_ext: external joint torque over the step (n,), or None for zero.
        """
        tau_J = self._tau_J
        np.dot(self._stiffness_map, self._pos, out=tau_J)
        if self._damping is None and self._link_friction is None:
            tau_link = tau_J if tau_ext is None else tau_J + tau_ext
            np.multiply(tau_J, self._neg_inv_b, out=self._ddtheta)
            self._ddtheta += tau_m * self._inv_b
        else:
            tau_link = tau_J.copy() if tau_ext is None else tau_J + tau_ext
            motor = tau_m - tau_J
            if self._damping is not None:
                coupling = self._damping * (self.dtheta - self.dq)
                tau_link += coupling
                motor -= coupling
            if self._link_friction is not None:
                tau_link -= self._link_friction.torque(self.dq)
            np.multiply(motor, self._inv_b, out=self._ddtheta)
        if self._motor_friction is not None:
            if self._viscous_over_b is not None:
                self._ddtheta -= self._viscous_over_b * self.dtheta
            else:
                self._ddtheta -= self._motor_friction.torque(self.dtheta) * self._inv_b
        self._ddq[:] = pin.aba(self._model, self._data, self.q, self.dq, tau_link)
        np.multiply(self._acc, self.h, out=self._dv)
        self._vel += self._dv
        np.multiply(self._vel, self.h, out=self._dv)
        self._pos += self._dv
