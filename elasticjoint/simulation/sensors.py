"""Measurement models: what the controller and the monitors are allowed to see.

A robot with full joint sensing has, per joint, a link encoder (``q``), a motor
encoder (``theta``), a joint torque sensor (``tau_J``) and velocities that are
either measured or finite differences of the encoder positions. The noise of
eq. 21 is multiplicative: ``i_measured = i + i gamma N(0, 1)``, drawn from a
seeded generator so that a run is repeatable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..measurement import Measurement

__all__ = ["SensorModel", "OriginalModelNoise", "SensorReader", "IDEAL_SENSORS"]

#: How the velocities reach the controller and the monitors.
VELOCITY_SOURCES = ("measured", "finite-difference")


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
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be an integer >= 0 (numpy.random.default_rng's seed)")

    @property
    def is_ideal(self) -> bool:
        """No noise and measured velocities: the measurement is the true state."""
        return self.velocity == "measured" and not any(
            (self.link_encoder, self.motor_encoder, self.torque, self.link_velocity, self.motor_velocity)
        )

    def reader(self) -> SensorReader:
        """A fresh, stateful reader (its own generator and finite-difference memory)."""
        return SensorReader(self)


@dataclass(frozen=True)
class OriginalModelNoise:
    """The noise of the report's own Simulink model, as it injected it (PARAMETERS.md).

    Not what a physical sensor does: one standard normal number ``n``, shared
    by all joints and held for ``hold`` seconds (a random-number block with
    that sample time), enters the plant itself.

    * ``torque`` (5.2.2): the elastic torque of the plant is
      ``K_J (theta - q) (1 + torque n)``; it drives the link and the motor
      dynamics, and the torque sensors read it.
    * ``encoder`` (5.2.1): the encoders read ``q (1 + encoder n)`` and
      ``theta (1 + encoder n)``, and the plant's elastic torque is computed from
      those readings, ``K_J (theta - q)(1 + encoder n)``.
    * No noise on the velocities.

    The injected power is ``(dq - dtheta)^T delta_tau``, tiny since ``dq`` and
    ``dtheta`` nearly agree. The numbers come from ``numpy.random.default_rng(seed)``
    (not Simulink's generator: the same statistics, other draws).

    Args:
        torque: gamma of the elastic-torque noise.
        encoder: gamma of the encoder noise.
        hold: how long one draw is held [s] (report: 0.1), a whole number of
            control periods (checked by the simulation).
        seed: seed of the generator.
    """

    torque: float = 0.0
    encoder: float = 0.0
    hold: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("torque", "encoder"):
            object.__setattr__(self, name, _ratio(name, getattr(self, name)))
        h = float(self.hold)
        if not np.isfinite(h) or h <= 0.0:
            raise ParameterError("hold", self.hold, "must be a positive number of seconds")
        object.__setattr__(self, "hold", h)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be an integer >= 0")

    @property
    def is_ideal(self) -> bool:
        """No noise: the measurement is the true state."""
        return self.torque == 0.0 and self.encoder == 0.0

    def reader(self) -> SensorReader:
        """A fresh, stateful reader."""
        return SensorReader(self)


#: The order a reader draws its channels in, each sample (velocities only when measured).
CHANNELS = ("q", "theta", "tau_J", "dq", "dtheta")

#: Noise samples drawn per generator call (per variant): the draws come in the same order
#: as one ``standard_normal`` call per channel and sample.
_NOISE_CHUNK = 1024


class SensorReader:
    """Turns true states into :class:`Measurement` samples for one run, or for a batch of runs.

    Args:
        model: the sensor model, or one per variant of a batch.

    ``measure(t, q, dq, theta, dtheta, tau_J)`` takes (n,) arrays (one run)
    or (V, n) arrays (a batch: row ``v`` is measured with ``model[v]``) and
    returns a :class:`Measurement` of the same shapes. Each variant draws
    from its own generator, seeded with its model's seed, in the order of
    :data:`CHANNELS`, the channels with a nonzero ratio only: a variant of a
    batch gets the same numbers as the same model in a run of its own.
    """

    def __init__(self, model: SensorModel | OriginalModelNoise | Sequence[SensorModel | OriginalModelNoise]) -> None:
        models = [model] if isinstance(model, (SensorModel, OriginalModelNoise)) else list(model)
        for i, m in enumerate(models):
            if not isinstance(m, (SensorModel, OriginalModelNoise)):
                raise ParameterError("sensors", f"item {i}: {m!r}", "must be a SensorModel or OriginalModelNoise")
        self.models = tuple(models)
        self.model = models[0]
        self.V = V = len(models)
        # the original model's noise: rows, their generators, gammas (encoder, plant torque factor)
        self._original = np.array([v for v, m in enumerate(models) if isinstance(m, OriginalModelNoise)], dtype=int)
        fd = np.array([isinstance(m, SensorModel) and m.velocity == "finite-difference" for m in models])
        gamma = np.array(
            [
                [m.link_encoder, m.motor_encoder, m.torque, m.link_velocity, m.motor_velocity]
                if isinstance(m, SensorModel)
                else [0.0] * 5
                for m in models
            ]
        )
        gamma[fd, 3:] = 0.0  # finite differences draw no velocity noise
        self._gamma = gamma  # (V, 5)
        self._fd = fd if fd.any() else None
        #: the models are ideal: every measurement is the true state
        self.ideal = all(m.is_ideal for m in models)
        self._noisy = np.flatnonzero((gamma != 0.0).any(axis=1))
        self._used = [np.flatnonzero(gamma[v] != 0.0) for v in self._noisy]
        # per channel: None (no noise), or (rows or None for all rows, rows in the noise buffer, gamma (k, 1))
        row_of = {int(v): i for i, v in enumerate(self._noisy)}
        self._plan: list[tuple[np.ndarray | None, Any, np.ndarray] | None] = []
        for c in range(5):
            rows = np.flatnonzero(gamma[:, c] != 0.0)
            if rows.size == 0:
                self._plan.append(None)
            elif rows.size == V:
                self._plan.append((None, slice(None), gamma[:, c][:, None].copy()))
            else:
                self._plan.append((rows, np.array([row_of[int(v)] for v in rows]), gamma[rows, c][:, None].copy()))
        self.reset()

    def reset(self) -> None:
        """Start again: fresh generators and no finite-difference memory."""
        self._rngs = [np.random.default_rng(self.models[int(v)].seed) for v in self._noisy]
        self._noise: np.ndarray | None = None
        self._chunk_pos = _NOISE_CHUNK
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None
        self._held_rngs = [np.random.default_rng(self.models[int(v)].seed) for v in self._original]
        self._held_index = np.full(self._original.size, -1)
        self._held = np.zeros(self._original.size)  # the number n each original-noise row holds

    @property
    def injects_into_plant(self) -> bool:
        """Some variant's noise enters the plant (:class:`OriginalModelNoise`): see :meth:`plant_scale`."""
        return self._original.size > 0

    def _hold(self, t: float) -> None:
        """Draw a new shared number for each original-noise row whose hold interval changed at ``t``."""
        for i, v in enumerate(self._original):
            m = self.models[int(v)]
            index = int(math.floor(t / m.hold + 1e-9))
            if index != self._held_index[i]:
                if index < self._held_index[i]:
                    raise ParameterError("t", t, "goes back in time: the held noise is drawn in time order")
                for _ in range(index - self._held_index[i]):  # one draw per interval, skipped ones too
                    self._held[i] = self._held_rngs[i].standard_normal()
                self._held_index[i] = index

    def plant_scale(self, t: float) -> np.ndarray:
        """The factor on each variant's elastic torque over the period from ``t`` (V,): 1 where the
        noise is only in the readings; ``(1 + torque n)(1 + encoder n)`` for :class:`OriginalModelNoise`."""
        self._hold(t)
        scale = np.ones(self.V)
        for i, v in enumerate(self._original):
            m = self.models[int(v)]
            n = self._held[i]
            scale[v] = (1.0 + m.torque * n) * (1.0 + m.encoder * n)
        return scale

    def _refill(self, n: int) -> None:
        if self._noise is None or self._noise.shape[-1] != n:
            self._noise = np.zeros((len(self._noisy), _NOISE_CHUNK, 5, n))
        for i, (rng, used) in enumerate(zip(self._rngs, self._used, strict=True)):
            self._noise[i][:, used, :] = rng.standard_normal((_NOISE_CHUNK, used.size, n))
        self._chunk_pos = 0

    def measure(
        self, t: float, q: np.ndarray, dq: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, tau_J: np.ndarray
    ) -> Measurement:
        """The measurement at ``t`` of the true values (each (n,), or (V, n) for a batch)."""
        single = np.ndim(q) == 1
        values = [np.asarray(x, dtype=float) for x in (q, theta, tau_J, dq, dtheta)]
        if single:
            values = [x[None, :] for x in values]
        if values[0].shape[0] != self.V:
            raise ParameterError("q", values[0].shape, f"must have one row per variant ({self.V})")
        noise = None
        if self._noisy.size:
            if self._chunk_pos == _NOISE_CHUNK:
                self._refill(values[0].shape[1])
            noise = self._noise[:, self._chunk_pos]  # (noisy variants, 5, n)
            self._chunk_pos += 1
        out = []
        for c, x in enumerate(values):
            plan = self._plan[c]
            if plan is None:
                out.append(x.copy())
                continue
            rows, buffer_rows, gamma = plan
            nz = noise[buffer_rows, c]
            if rows is None:  # x + x gamma N(0, 1), for every row
                out.append(x + x * gamma * nz)
            else:
                m = x.copy()
                xr = x[rows]
                m[rows] = xr + xr * gamma * nz
                out.append(m)
        q_m, th_m, tau_m, dq_m, dth_m = out
        if self._original.size:  # encoders read q (1 + gamma n), theta (1 + gamma n), n shared and held
            self._hold(t)
            for i, v in enumerate(self._original):
                gamma = self.models[int(v)].encoder
                if gamma != 0.0:
                    factor = 1.0 + gamma * self._held[i]
                    q_m[v] = q_m[v] * factor
                    th_m[v] = th_m[v] * factor
        if self._fd is not None:
            fd = self._fd
            if self._previous is None:
                dq_m[fd] = 0.0
                dth_m[fd] = 0.0
            else:
                t0, q0, th0 = self._previous
                dt = t - t0
                dq_m[fd] = (q_m[fd] - q0[fd]) / dt
                dth_m[fd] = (th_m[fd] - th0[fd]) / dt
            self._previous = (t, q_m.copy(), th_m.copy())
        if single:
            return Measurement(t=t, q=q_m[0], dq=dq_m[0], theta=th_m[0], dtheta=dth_m[0], tau_J=tau_m[0])
        return Measurement(t=t, q=q_m, dq=dq_m, theta=th_m, dtheta=dth_m, tau_J=tau_m)


IDEAL_SENSORS = SensorModel()
"""Noise-free sensors with measured velocities."""
