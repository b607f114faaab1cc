"""The energy residual of eq. 13, as a discrete-time monitor.

Continuous time (eq. 13)::

    sigma(t) = k_sigma ( E(t) - E(0) - int_0^t ( theta_dot^T (tau_m - tau_F) + sigma ) ds )

so that ``sigma' = k_sigma (P_ext - sigma)``: sigma is a first-order filter, gain
``k_sigma``, of the power ``q_dot^T tau_ext`` the environment puts in (eq. 9).

Discrete time, at samples ``t_k`` with ``T = t_k - t_{k-1}``: the external
energy that entered over the interval is the energy change minus the work of
the motors net of friction::

    dE_ext,k = (E_k - E_{k-1}) - tau_{m,k-1}^T (theta_k - theta_{k-1}) + W_F,k
    W_F,k    = T/2 ( theta_dot_{k-1}^T tau_F(theta_dot_{k-1}) + theta_dot_k^T tau_F(theta_dot_k) )
    sigma_k  = a sigma_{k-1} + (1 - a) dE_ext,k / T,        a = exp(-k_sigma T)

This is the exact zero-order-hold discretisation of the filter: for a motor
torque held constant over the control period its work is exactly
``tau_m^T (theta_k - theta_{k-1})``, with no velocity quadrature. ``E_k`` is
eq. 8 evaluated on the measurement (kinetic and gravity energy from Pinocchio).

Friction sign: the report writes motor friction as ``f = -D_v theta_dot``
(eq. 20) and subtracts it inside the residual, ``theta_dot^T (tau_m - f)``,
which adds the friction power where it meant to remove it
(``friction_sign="report"``). The default ``"physical"`` removes it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..friction import FrictionModel, NoFriction, ViscousFriction
from ..robot import ElasticRobot, _friction
from ..sensors import Measurement
from .base import check_sample

__all__ = ["EnergyResidual", "FRICTION_SIGNS", "ELASTIC_SOURCES"]

FRICTION_SIGNS = ("physical", "report")
ELASTIC_SOURCES = ("encoders", "torque")


class EnergyResidual:
    """Energy-based collision monitoring signal ``sigma`` [W] (eq. 13).

    Args:
        robot: the monitor's model of the robot (M, g from Pinocchio; B, K_J).
        gain: ``k_sigma`` [1/s], > 0 (report: 900).
        friction: the monitor's motor friction model (None: no friction term,
            eq. 26), or a viscous coefficient [Nms/rad]. It may differ from the plant's.
        friction_sign: ``"physical"`` (default) or ``"report"`` (see module docstring).
        elastic_energy: ``"encoders"``: ``0.5 (theta - q)^T K_J (theta - q)``;
            ``"torque"``: ``0.5 tau_J^T K_J^-1 tau_J`` from the torque sensors.
        name: the log column.

    ``update(t, measurement, tau_m)`` takes the sample at ``t`` and the motor
    torque held over the interval that ends at ``t``; the first call sets
    ``E(0)`` and returns 0. A malformed sample raises
    :class:`~elasticjoint.errors.MeasurementError` and changes nothing.
    """

    def __init__(
        self,
        robot: ElasticRobot,
        gain: float = 900.0,
        friction: FrictionModel | float | None = None,
        friction_sign: str = "physical",
        elastic_energy: str = "encoders",
        name: str = "sigma",
    ) -> None:
        g = float(gain)
        if not math.isfinite(g) or g <= 0.0:
            raise ParameterError("gain", gain, "k_sigma must be > 0 [1/s]")
        if friction_sign not in FRICTION_SIGNS:
            raise ParameterError("friction_sign", friction_sign, f"must be one of {FRICTION_SIGNS}")
        if elastic_energy not in ELASTIC_SOURCES:
            raise ParameterError("elastic_energy", elastic_energy, f"must be one of {ELASTIC_SOURCES}")
        self.robot = robot
        self.n = robot.n
        self.gain = g
        self.friction = _friction(friction, robot.n, "friction")
        self.friction_sign = friction_sign
        self.elastic_energy = elastic_energy
        self.name = name
        self._model = robot.model
        self._data = robot.model.createData()
        self._half_b = 0.5 * robot.motor_inertia
        self._half_k = 0.5 * robot.joint_stiffness
        self._half_inv_k = 0.5 / robot.joint_stiffness
        self._sign = 1.0 if friction_sign == "physical" else -1.0
        self._no_friction = isinstance(self.friction, NoFriction) or self.friction.is_zero
        # viscous friction's power v^T (D_v v), written out in update (FrictionModel.power's operations)
        self._viscous = (
            self.friction.coefficient
            if type(self.friction) is ViscousFriction and not self._no_friction
            else None
        )
        self._encoders = elastic_energy == "encoders"
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next update sets ``E(0)``."""
        self._t: float | None = None
        self._energy = 0.0
        self._theta = np.zeros(self.n)
        self._friction_power = 0.0
        self.sigma = 0.0
        self.energy0: float | None = None

    def energy(self, m: Measurement) -> float:
        """The monitor's estimate of ``E_J`` (eq. 8) from a measurement [J]."""
        kinetic = pin.computeKineticEnergy(self._model, self._data, m.q, m.dq)
        potential = pin.computePotentialEnergy(self._model, self._data, m.q)
        if self.elastic_energy == "encoders":
            d = m.theta - m.q
            elastic = float(np.dot(self._half_k * d, d))
        else:
            elastic = float(np.dot(self._half_inv_k * m.tau_J, m.tau_J))
        return kinetic + potential + float(np.dot(self._half_b * m.dtheta, m.dtheta)) + elastic

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> float:
        """Advance to sample ``t`` and return ``sigma`` [W]."""
        check_sample(t, measurement, tau_m, self.n, self._t)
        # energy(measurement) and friction.power(dtheta), written out: this runs at the control rate
        q, theta, dtheta = measurement.q, measurement.theta, measurement.dtheta
        kinetic = pin.computeKineticEnergy(self._model, self._data, q, measurement.dq)
        potential = pin.computePotentialEnergy(self._model, self._data, q)
        if self._encoders:
            d = theta - q
            elastic = float((self._half_k * d).dot(d))
        else:
            tau_J = measurement.tau_J
            elastic = float((self._half_inv_k * tau_J).dot(tau_J))
        energy = kinetic + potential + float((self._half_b * dtheta).dot(dtheta)) + elastic
        if self._no_friction:
            friction_power = 0.0
        elif self._viscous is not None:
            friction_power = float(dtheta.dot(self._viscous * dtheta))
        else:
            friction_power = self.friction.power(dtheta)
        if self._t is None:
            self.energy0 = energy
        else:
            period = t - self._t
            work = float(tau_m.dot(theta - self._theta))
            work -= self._sign * 0.5 * period * (self._friction_power + friction_power)
            a = math.exp(-self.gain * period)
            self.sigma = a * self.sigma + (1.0 - a) * (energy - self._energy - work) / period
        self._t = float(t)
        self._energy = energy
        self._theta = theta.copy()
        self._friction_power = friction_power
        return self.sigma
