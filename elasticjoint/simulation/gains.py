"""Gain design for the motor PD law (eq. 22) on any robot."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..model.robot import ElasticRobot
from .control import ControlGains

__all__ = ["motor_pd_gains"]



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
