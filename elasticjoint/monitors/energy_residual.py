"""The energy residual of eq. 13, as a discrete-time monitor.

Continuous time (eq. 13)::

    sigma(t) = k_sigma ( E(t) - E(0) - int_0^t ( theta_dot^T (tau_m - tau_F) + sigma ) ds )

so that ``sigma' = k_sigma (P_ext - sigma)``: sigma is a first-order filter, gain
``k_sigma``, of the power ``q_dot^T tau_ext`` the environment puts in (eq. 9).

Discrete time, at samples ``t_k`` with ``T = t_k - t_{k-1}``: the external
energy that entered over the interval is the energy change minus the work of
the motors net of friction::

    dE_ext,k = (E_k - E_{k-1}) - tau_{m,k-1}^T (theta_k - theta_{k-1}) + W_F,k
    W_F,k    = T/2 ( P_F,k-1 + P_F,k ),   P_F = dtheta^T tau_F(dtheta) + P_int
    P_int    = (dtheta - dq)^T D_J (dtheta - dq) + dq^T tau_Fq(dq)
    sigma_k  = a sigma_{k-1} + (1 - a) dE_ext,k / T,        a = exp(-k_sigma T)

``P_int`` is what the robot dissipates inside, in its joint damping ``D_J``
and its link friction ``tau_Fq`` (the monitor's robot model's; zero for the
report's robot): the power balance of eq. 9 loses it as it loses the motor
friction power, so the residual removes it too.

This is the exact zero-order-hold discretisation of the filter: for a motor
torque held constant over the control period its work is exactly
``tau_m^T (theta_k - theta_{k-1})``, with no velocity quadrature. ``E_k`` is
eq. 8 evaluated on the measurement (kinetic and gravity energy from Pinocchio).

Friction sign: the report writes motor friction as ``f = -D_v theta_dot``
(eq. 20) and subtracts it inside the residual, ``theta_dot^T (tau_m - f)``,
which adds the friction power where it meant to remove it
(``friction_sign="report"``). The default ``"physical"`` removes it. The sign
applies to the motor friction only; ``P_int`` is always removed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import MeasurementError, ParameterError
from ..measurement import Measurement
from ..model.energy import link_energies, measured_energy, rowdot
from ..model.friction import FrictionModel, NoFriction, ViscousFriction, as_friction_model
from ..model.robot import ElasticRobot
from .base import check_batch_sample, check_sample, stacked_copy

__all__ = ["EnergyResidual"]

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
        self.friction = as_friction_model(friction, robot.n, "friction")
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
        self._damping = None if np.all(robot.joint_damping == 0.0) else np.array(robot.joint_damping, dtype=float)
        self._link_friction = None if robot.link_friction.is_zero else robot.link_friction
        self._internal = self._damping is not None or self._link_friction is not None
        self._params: _RowParameters | None = None
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next update sets ``E(0)``."""
        self._t: float | None = None
        self._energy = 0.0
        self._theta = np.zeros(self.n)
        self._friction_power = 0.0
        self.sigma = 0.0
        self.energy0: float | None = None
        self._rows: int | None = None

    # ------------------------------------------------------------ batches
    def batch_group(self) -> tuple:
        """Monitors with equal groups can be :meth:`stack`-ed into one batch update."""
        return (type(self), self.n)

    @classmethod
    def stack(cls, monitors: Sequence[EnergyResidual]) -> EnergyResidual:
        """One monitor that updates the rows of a batch, row ``v`` as ``monitors[v]`` would.

        The monitors must share one Pinocchio model; gains, frictions, signs and
        elastic-energy sources may differ. :meth:`snapshot` of the stack with
        ``row=v`` is the state ``monitors[v]`` would have after the same samples.
        """
        out = stacked_copy(monitors, EnergyResidual, "EnergyResidual objects on one Pinocchio model")
        out._params = _RowParameters(monitors)
        out.reset()
        return out

    def snapshot(self, row: int | None = None) -> dict[str, Any]:
        """The monitor's state after its last sample (of batch row ``row``), for :meth:`restore`."""
        pick = (lambda x: x) if row is None else (lambda x: None if x is None else np.asarray(x)[row])
        state = {
            "t": self._t,
            "energy": pick(self._energy),
            "theta": np.array(pick(self._theta), dtype=float),
            "friction_power": pick(self._friction_power),
            "sigma": pick(self.sigma),
            "energy0": pick(self.energy0),
        }
        if row is not None:
            for key in ("energy", "friction_power", "sigma", "energy0"):
                if state[key] is not None:
                    state[key] = float(state[key])
        return state

    def restore(self, state: dict[str, Any]) -> None:
        """Set the state a :meth:`snapshot` recorded (one run's state, or a batch's)."""
        self._t = state["t"]
        self._energy = state["energy"]
        self._theta = np.array(state["theta"], dtype=float)
        self._friction_power = state["friction_power"]
        self.sigma = state["sigma"]
        self.energy0 = state["energy0"]
        self._rows = None if np.ndim(self._theta) == 1 else self._theta.shape[0]

    def _update_rows(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        """:meth:`update` on a batch: (V, n) fields, ``sigma`` (V,)."""
        V = check_batch_sample(t, measurement, tau_m, self.n, self._t, self._rows)
        p = self._params or _RowParameters([self])
        if p.V not in (1, V):
            raise MeasurementError("q", measurement.q.shape, f"must have {p.V} rows, one per stacked monitor")
        Q, DQ, TH, DTH = measurement.q, measurement.dq, measurement.theta, measurement.dtheta
        kinetic, potential = link_energies(self._model, self._data, Q, DQ)
        if p.sources == "encoders":
            D = TH - Q
            elastic = rowdot(p.half_k * D, D)
        elif p.sources == "torque":
            elastic = rowdot(p.half_inv_k * measurement.tau_J, measurement.tau_J)
        else:
            D = TH - Q
            elastic = np.where(
                p.encoders, rowdot(p.half_k * D, D), rowdot(p.half_inv_k * measurement.tau_J, measurement.tau_J)
            )
        energy = measured_energy(kinetic, potential, p.half_b, DTH, elastic)
        friction_power = rowdot(DTH, p.viscous * DTH)
        for v, f in p.nonlinear:
            friction_power[v] = f.power(DTH[v])
        friction_power *= p.sign
        for v, m in p.internal:
            friction_power[v] += m._internal_power(DQ[v], DTH[v])
        if self._t is None:
            sigma = np.zeros(V)
        else:
            period = t - self._t
            work = rowdot(tau_m, TH - self._theta)
            work -= 0.5 * period * (self._friction_power + friction_power)
            a = np.array([math.exp(-g * period) for g in p.gains])[p.gain_index]
            sigma = a * self.sigma + (1.0 - a) * (energy - self._energy - work) / period
        if not (np.isfinite(sigma).all() and np.isfinite(energy).all() and np.isfinite(friction_power).all()):
            bad = int(np.flatnonzero(~(np.isfinite(sigma) & np.isfinite(energy) & np.isfinite(friction_power)))[0])
            raise MeasurementError("measurement", f"row {bad}", "gives a non-finite energy or sigma (values too large)")
        if self._t is None:
            self.energy0 = energy.copy()
        self._t = float(t)
        self._rows = V
        self._energy = energy
        self._theta = TH.copy()
        self._friction_power = friction_power
        self.sigma = sigma
        return sigma

    def _internal_power(self, dq: np.ndarray, dtheta: np.ndarray) -> float:
        """Power dissipated inside the robot [W]: ``(dtheta - dq)^T D_J (dtheta - dq) + dq^T tau_Fq(dq)``."""
        power = 0.0
        if self._damping is not None:
            rel = dtheta - dq
            power += float(rel.dot(self._damping * rel))
        if self._link_friction is not None:
            power += self._link_friction.power(dq)
        return power

    def energy(self, m: Measurement) -> float:
        """The monitor's estimate of ``E_J`` (eq. 8) from a measurement [J]."""
        kinetic = pin.computeKineticEnergy(self._model, self._data, m.q, m.dq)
        potential = pin.computePotentialEnergy(self._model, self._data, m.q)
        if self.elastic_energy == "encoders":
            d = m.theta - m.q
            elastic = float(np.dot(self._half_k * d, d))
        else:
            elastic = float(np.dot(self._half_inv_k * m.tau_J, m.tau_J))
        return measured_energy(kinetic, potential, self._half_b, m.dtheta, elastic)

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> float | np.ndarray:
        """Advance to sample ``t`` and return ``sigma`` [W].

        A measurement of (n,) arrays (one robot) gives a float; one of (V, n)
        arrays (a batch of runs, each row its own run) gives ``sigma`` of
        every row, (V,), with the same operations row by row.
        """
        try:
            batch = measurement.q.ndim == 2
        except AttributeError:  # not a measurement: check_sample names what is wrong
            batch = False
        if batch or self._rows is not None:
            return self._update_rows(t, measurement, tau_m)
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
        # measured_energy's operations, written out: this runs at the control rate
        energy = kinetic + potential + float((self._half_b * dtheta).dot(dtheta)) + elastic
        if self._no_friction:
            friction_power = 0.0
        elif self._viscous is not None:
            friction_power = float(dtheta.dot(self._viscous * dtheta))
        else:
            friction_power = self.friction.power(dtheta)
        if self._sign < 0.0:
            friction_power = -friction_power
        if self._internal:  # joint damping and link friction of the monitor's model: dissipated inside
            friction_power += self._internal_power(measurement.dq, dtheta)
        if self._t is None:
            sigma = self.sigma
        else:
            period = t - self._t
            work = float(tau_m.dot(theta - self._theta))
            work -= 0.5 * period * (self._friction_power + friction_power)
            a = math.exp(-self.gain * period)
            sigma = a * self.sigma + (1.0 - a) * (energy - self._energy - work) / period
        if not (math.isfinite(sigma) and math.isfinite(energy) and math.isfinite(friction_power)):
            # finite inputs whose products overflow: refused, or every later sigma would be NaN
            raise MeasurementError(
                "measurement", f"t={t!r}", f"gives a non-finite energy {energy!r} or sigma {sigma!r} (values too large)"
            )
        if self._t is None:
            self.energy0 = energy
        self.sigma = sigma
        self._t = float(t)
        self._energy = energy
        self._theta = theta.copy()
        self._friction_power = friction_power
        return self.sigma


class _RowParameters:
    """The parameters of several energy residuals, one row each, for a batch update."""

    def __init__(self, monitors: Sequence[EnergyResidual]) -> None:
        self.V = len(monitors)
        n = monitors[0].n
        self.gain = np.array([m.gain for m in monitors])
        gains, self.gain_index = np.unique(self.gain, return_inverse=True)
        self.gains = gains.tolist()
        self.half_b = np.stack([m._half_b for m in monitors])
        self.half_k = np.stack([m._half_k for m in monitors])
        self.half_inv_k = np.stack([m._half_inv_k for m in monitors])
        self.sign = np.array([m._sign for m in monitors])
        self.encoders = np.array([m._encoders for m in monitors])
        self.sources = "encoders" if self.encoders.all() else "torque" if not self.encoders.any() else "mixed"
        self.viscous = np.stack([m._viscous if m._viscous is not None else np.zeros(n) for m in monitors])
        self.nonlinear = [
            (v, m.friction) for v, m in enumerate(monitors) if not m._no_friction and m._viscous is None
        ]
        self.internal = [(v, m) for v, m in enumerate(monitors) if m._internal]
