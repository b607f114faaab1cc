"""The straightforward implementation the project started from, kept as a yardstick.

A plain Python loop over Pinocchio: per plant step the elastic torque, ABA
and the semi-implicit Euler update written operation by operation; per
control period ideal sensors, the controller, the point-force torques, the
energy residual with its field-by-field checks, logging and the total
energy. It is what the package's loop looked like before it was made fast
(same physics, same numbers up to round-off), so the benchmarks can print
speed-ups measured in the same run.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pinocchio as pin

from elasticjoint import ElasticRobot, Measurement


class StraightforwardEnergyResidual:
    """Eq. 13 sample by sample, written plainly (the first implementation's update)."""

    def __init__(self, robot: ElasticRobot, gain: float = 900.0, viscous: float | None = None) -> None:
        self.model, self.data = robot.model, robot.model.createData()
        self.n = robot.n
        self.gain = gain
        self.viscous = None if viscous is None else np.full(robot.n, viscous)
        self.half_b = 0.5 * robot.motor_inertia
        self.half_k = 0.5 * robot.joint_stiffness
        self.t: float | None = None
        self.sigma = 0.0

    def _check(self, t: float, m: Measurement, tau_m: np.ndarray) -> None:
        if not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise ValueError("t")
        if self.t is not None and t <= self.t:
            raise ValueError("t")
        for name in ("q", "dq", "theta", "dtheta", "tau_J"):
            value = getattr(m, name, None)
            if not isinstance(value, np.ndarray) or value.shape != (self.n,):
                raise ValueError(name)
        if not isinstance(tau_m, np.ndarray) or tau_m.shape != (self.n,):
            raise ValueError("tau_m")
        total = m.q.sum() + m.dq.sum() + m.theta.sum() + m.dtheta.sum() + m.tau_J.sum() + tau_m.sum()
        if not math.isfinite(total):
            raise ValueError("non-finite")

    def update(self, t: float, m: Measurement, tau_m: np.ndarray) -> float:
        self._check(t, m, tau_m)
        kinetic = pin.computeKineticEnergy(self.model, self.data, m.q, m.dq)
        potential = pin.computePotentialEnergy(self.model, self.data, m.q)
        d = m.theta - m.q
        energy = (
            kinetic
            + potential
            + float(np.dot(self.half_b * m.dtheta, m.dtheta))
            + float(np.dot(self.half_k * d, d))
        )
        friction_power = 0.0 if self.viscous is None else float(np.dot(m.dtheta, self.viscous * m.dtheta))
        if self.t is None:
            self.energy0 = energy
        else:
            period = t - self.t
            work = float(np.dot(tau_m, m.theta - self._theta))
            work -= 0.5 * period * (self._friction_power + friction_power)
            a = math.exp(-self.gain * period)
            self.sigma = a * self.sigma + (1.0 - a) * (energy - self._energy - work) / period
        self.t = float(t)
        self._energy = energy
        self._theta = m.theta.copy()
        self._friction_power = friction_power
        return self.sigma


def straightforward_simulate(
    robot: ElasticRobot,
    duration: float,
    state: Any,
    controller: Any,
    schedule: Any = None,
    monitor: Any = None,
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
) -> tuple[np.ndarray, float]:
    """The ideal case as a plain loop; returns (q log, wall time [s])."""
    model, data = robot.model, robot.model.createData()
    n = robot.n
    K, B = robot.joint_stiffness, robot.motor_inertia
    dv = getattr(robot.motor_friction, "coefficient", None)
    h = plant_step
    substeps = int(round(control_period / h))
    periods = int(round(duration / control_period))
    ext = schedule.bind(robot) if schedule is not None else None
    q, dq, theta, dtheta = state.q.copy(), state.dq.copy(), state.theta.copy(), state.dtheta.copy()
    N = periods + 1
    log = {k: np.empty((N, n)) for k in ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext")}
    energy = np.empty(N)
    sigma = []
    tau_prev = np.zeros(n)
    start = time.perf_counter()
    for k in range(N):
        t_k = k * control_period
        tau_J = K * (theta - q)
        meas = Measurement(t_k, q.copy(), dq.copy(), theta.copy(), dtheta.copy(), tau_J.copy())
        tau_m = np.asarray(controller(t_k, meas), dtype=float)
        if not np.all(np.isfinite(tau_m)):
            raise RuntimeError("non-finite torque")
        if monitor is not None:
            sigma.append(monitor.update(t_k, meas, tau_prev))
        tau_ext = ext(t_k, q) if ext is not None and ext.active_between(t_k, t_k) else np.zeros(n)
        for name, value in (("q", q), ("dq", dq), ("theta", theta), ("dtheta", dtheta)):
            log[name][k] = value
        log["tau_m"][k], log["tau_J"][k], log["tau_ext"][k] = tau_m, tau_J, tau_ext
        energy[k] = robot.total_energy(q, dq, theta, dtheta)
        if k == periods:
            break
        active = ext is not None and ext.active_between(t_k, t_k + control_period)
        for i in range(substeps):
            tau_J = K * (theta - q)
            tau_link = tau_J + ext(t_k + i * h, q) if active else tau_J
            ddq = pin.aba(model, data, q, dq, tau_link)
            ddtheta = (tau_m - tau_J) / B
            if dv is not None:
                ddtheta = ddtheta - dv * dtheta / B
            dq = dq + h * ddq
            dtheta = dtheta + h * ddtheta
            q = q + h * dq
            theta = theta + h * dtheta
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise RuntimeError("diverged")
        tau_prev = tau_m
    return log["q"], time.perf_counter() - start
