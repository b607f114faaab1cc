"""Measurement models: what the controller and the monitors are allowed to see.

A robot with full joint sensing has, per joint, a link encoder (``q``), a motor
encoder (``theta``), a joint torque sensor (``tau_J``) and velocities that are
either measured or finite differences of the encoder positions. The noise of
eq. 21 is multiplicative: ``i_measured = i + i gamma N(0, 1)``, drawn from a
seeded generator so that a run is repeatable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["Measurement", "SensorModel", "SensorReader", "IDEAL_SENSORS", "VELOCITY_SOURCES"]

#: How the velocities reach the controller and the monitors.
VELOCITY_SOURCES = ("measured", "finite-difference")


@dataclass(frozen=True)
class Measurement:
    """One sample of the proprioceptive sensors.

    Attributes:
        t: sample time [s].
        q: link encoders [rad].
        dq: link velocities [rad/s].
        theta: motor encoders (reflected through the gear) [rad].
        dtheta: motor velocities [rad/s].
        tau_J: joint torque sensors [Nm].
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tau_J: np.ndarray


def _ratio(name: str, value: float) -> float:
    g = float(value)
    if not np.isfinite(g) or g < 0.0:
        raise ParameterError(name, value, "noise ratio gamma must be finite and >= 0")
    return g


@dataclass(frozen=True)
class SensorModel:
    """Sensors with the multiplicative Gaussian noise of eq. 21, one ratio per sensor.

    Args:
        link_encoder: gamma of the link encoders (on ``q``).
        motor_encoder: gamma of the motor encoders (on ``theta``).
        torque: gamma of the joint torque sensors (on ``tau_J``).
        link_velocity: gamma of measured link velocities (ignored with finite differences).
        motor_velocity: gamma of measured motor velocities (ignored with finite differences).
        velocity: ``"measured"`` (a velocity channel) or ``"finite-difference"``
            (backward difference of the encoder positions over one sample; the
            first sample reports zero velocity).
        seed: seed of the generator (``numpy.random.default_rng``).
    """

    link_encoder: float = 0.0
    motor_encoder: float = 0.0
    torque: float = 0.0
    link_velocity: float = 0.0
    motor_velocity: float = 0.0
    velocity: str = "measured"
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("link_encoder", "motor_encoder", "torque", "link_velocity", "motor_velocity"):
            object.__setattr__(self, name, _ratio(name, getattr(self, name)))
        if self.velocity not in VELOCITY_SOURCES:
            raise ParameterError("velocity", self.velocity, f"must be one of {VELOCITY_SOURCES}")

    @property
    def is_ideal(self) -> bool:
        """No noise and measured velocities: the measurement is the true state."""
        return self.velocity == "measured" and not any(
            (self.link_encoder, self.motor_encoder, self.torque, self.link_velocity, self.motor_velocity)
        )

    def reader(self) -> SensorReader:
        """A fresh, stateful reader (its own generator and finite-difference memory)."""
        return SensorReader(self)


class SensorReader:
    """Turns true states into :class:`Measurement` samples for one run."""

    def __init__(self, model: SensorModel) -> None:
        self.model = model
        self._rng = np.random.default_rng(model.seed)
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None

    def _noisy(self, x: np.ndarray, gamma: float) -> np.ndarray:
        if gamma == 0.0:
            return x.copy()
        return x + x * gamma * self._rng.standard_normal(x.shape)

    def measure(
        self, t: float, q: np.ndarray, dq: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, tau_J: np.ndarray
    ) -> Measurement:
        m = self.model
        q_m = self._noisy(q, m.link_encoder)
        th_m = self._noisy(theta, m.motor_encoder)
        tau_m = self._noisy(tau_J, m.torque)
        if m.velocity == "measured":
            dq_m = self._noisy(dq, m.link_velocity)
            dth_m = self._noisy(dtheta, m.motor_velocity)
        else:
            if self._previous is None:
                dq_m, dth_m = np.zeros_like(q), np.zeros_like(theta)
            else:
                t0, q0, th0 = self._previous
                dt = t - t0
                dq_m, dth_m = (q_m - q0) / dt, (th_m - th0) / dt
            self._previous = (t, q_m, th_m)
        return Measurement(t=t, q=q_m, dq=dq_m, theta=th_m, dtheta=dth_m, tau_J=tau_m)


IDEAL_SENSORS = SensorModel()
"""Noise-free sensors with measured velocities."""
