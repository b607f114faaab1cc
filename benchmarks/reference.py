"""A fine reference trajectory of the elastic-joint model: classical RK4 with a small step.

The model is the project's (eqs. 1, 4, 5 and 19): the motor torque of the
controller held over each control period, the contact torques ``J^T F(t)``
evaluated at every RK4 stage, link accelerations from Pinocchio's ABA. A
contact acts on the open interval ``start < t < end``; the report's contacts
start and stop at control instants, which are step boundaries here, so the
stages at a step's ends are evaluated just inside the step (``t + eps``,
``t + h - eps``): each step then sees the force that acts during it and RK4
keeps its fourth order across the switches. Used by the work-precision
benchmark as the exact solution.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from elasticjoint import ElasticRobot, Measurement
from elasticjoint.simulation.point_forces import PointForceTorque


def rk4_reference(
    robot: ElasticRobot,
    duration: float,
    state: Any,
    controller: Any,
    schedule: Any = (),
    control_period: float = 1e-3,
    step: float = 1e-5,
) -> tuple[np.ndarray, np.ndarray, float]:
    """RK4 run; returns (t, q at the control instants, wall time [s]).

    Only viscous motor friction is modelled (the report's plants).
    """
    model, data = robot.model, robot.model.createData()
    n = robot.n
    K, inv_b = robot.joint_stiffness, 1.0 / robot.motor_inertia
    dv = np.broadcast_to(getattr(robot.motor_friction, "coefficient", np.zeros(n)), (n,))
    contacts = PointForceTorque(schedule, robot) if len(schedule) else None
    substeps = int(round(control_period / step))
    periods = int(round(duration / control_period))

    def f(t: float, x: np.ndarray, tau_m: np.ndarray) -> np.ndarray:
        q, th, dq, dth = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        tau_j = K * (th - q)
        tau_link = tau_j if contacts is None else tau_j + contacts(t, q)
        ddq = pin.aba(model, data, q, dq, tau_link)
        ddth = inv_b * (tau_m - tau_j - dv * dth)
        return np.concatenate([dq, dth, ddq, ddth])

    x = np.concatenate([state.q, state.theta, state.dq, state.dtheta])
    qlog = np.empty((periods + 1, n))
    h = step
    eps = 1e-9 * h
    start = time.perf_counter()
    for k in range(periods + 1):
        t_k = k * control_period
        q, th = x[:n].copy(), x[n : 2 * n].copy()
        qlog[k] = q
        if k == periods:
            break
        meas = Measurement(t_k, q, x[2 * n : 3 * n].copy(), th, x[3 * n :].copy(), K * (th - q))
        tau_m = np.asarray(controller(t_k, meas), dtype=float)
        for i in range(substeps):
            t = t_k + i * h
            k1 = f(t + eps, x, tau_m)
            k2 = f(t + 0.5 * h, x + 0.5 * h * k1, tau_m)
            k3 = f(t + 0.5 * h, x + 0.5 * h * k2, tau_m)
            k4 = f(t + h - eps, x + h * k3, tau_m)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    wall = time.perf_counter() - start
    return np.arange(periods + 1) * control_period, qlog, wall
