"""Friction models: the torque that friction takes away from a moving joint.

Sign convention (used everywhere in the package): a friction model returns
``tau_F(v)``, the torque that friction *removes*, so that the dynamics read
``B theta_ddot + tau_J = tau_m - tau_F(theta_dot)`` (eq. 5) and the power lost
to friction is ``v^T tau_F(v) >= 0``. The report writes the same viscous
friction as ``f(theta_dot) = -D_v theta_dot`` (eq. 20); see
:mod:`elasticjoint.monitors.energy_residual` for what that sign does to the residual.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from .._checks import parameter_vector
from ..errors import ParameterError

__all__ = ["FrictionModel", "NoFriction", "ViscousFriction", "CoulombViscousFriction", "as_friction_model"]


def _nonnegative_vector(name: str, value: object, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a read-only float vector whose entries are finite and >= 0."""
    return parameter_vector(name, value, n)


class FrictionModel(ABC):
    """A friction law ``tau_F(v)`` with ``v^T tau_F(v) >= 0`` (dissipative)."""

    @abstractmethod
    def torque(self, velocity: np.ndarray) -> np.ndarray:
        """Friction torque taken away at joint velocity ``velocity`` [rad/s] -> [Nm]."""

    def power(self, velocity: np.ndarray) -> float:
        """Power dissipated by friction, ``v^T tau_F(v)`` [W]."""
        return float(np.dot(velocity, self.torque(velocity)))

    def broadcast(self, n: int) -> FrictionModel:
        """Return this model with its coefficients expanded to ``n`` joints."""
        return self

    @property
    def is_zero(self) -> bool:
        """True when the model never produces a torque."""
        return False


@dataclass(frozen=True)
class NoFriction(FrictionModel):
    """No friction: ``tau_F = 0``."""

    def torque(self, velocity: np.ndarray) -> np.ndarray:
        return np.zeros_like(np.asarray(velocity, dtype=float))

    @property
    def is_zero(self) -> bool:
        return True

    def __repr__(self) -> str:
        return "NoFriction()"


@dataclass(frozen=True)
class ViscousFriction(FrictionModel):
    """Viscous friction ``tau_F = D_v v`` (eqs. 20 and 23, with the sign above).

    Args:
        coefficient: ``D_v`` [Nms/rad], a scalar or one value per joint, >= 0.
    """

    coefficient: np.ndarray = field(default_factory=lambda: np.array([0.8]))

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coefficient", _nonnegative_vector("viscous coefficient", self.coefficient)
        )

    def torque(self, velocity: np.ndarray) -> np.ndarray:
        return self.coefficient * velocity

    def broadcast(self, n: int) -> ViscousFriction:
        return ViscousFriction(_nonnegative_vector("viscous coefficient", self.coefficient, n))

    @property
    def is_zero(self) -> bool:
        return bool(np.all(self.coefficient == 0.0))

    def __repr__(self) -> str:
        return f"ViscousFriction(coefficient={np.array2string(self.coefficient)})"


@dataclass(frozen=True)
class CoulombViscousFriction(FrictionModel):
    """Smooth Coulomb plus viscous friction.

    ``tau_F = F_c tanh(v / v_s) + D_v v``: the ``tanh`` replaces the sign
    function of dry friction so that the dynamics stay smooth; it is
    dissipative for any ``v_s > 0``.

    Args:
        coulomb: ``F_c`` [Nm], >= 0, scalar or per joint.
        viscous: ``D_v`` [Nms/rad], >= 0, scalar or per joint.
        smoothing_velocity: ``v_s`` [rad/s], > 0.
    """

    coulomb: np.ndarray = field(default_factory=lambda: np.array([0.0]))
    viscous: np.ndarray = field(default_factory=lambda: np.array([0.0]))
    smoothing_velocity: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "coulomb", _nonnegative_vector("coulomb", self.coulomb))
        object.__setattr__(self, "viscous", _nonnegative_vector("viscous", self.viscous))
        v_s = float(self.smoothing_velocity)
        if not np.isfinite(v_s) or v_s <= 0.0:
            raise ParameterError("smoothing_velocity", self.smoothing_velocity, "must be > 0")
        object.__setattr__(self, "smoothing_velocity", v_s)

    def torque(self, velocity: np.ndarray) -> np.ndarray:
        return self.coulomb * np.tanh(velocity / self.smoothing_velocity) + self.viscous * velocity

    def broadcast(self, n: int) -> CoulombViscousFriction:
        return CoulombViscousFriction(
            _nonnegative_vector("coulomb", self.coulomb, n),
            _nonnegative_vector("viscous", self.viscous, n),
            self.smoothing_velocity,
        )

    @property
    def is_zero(self) -> bool:
        return bool(np.all(self.coulomb == 0.0) and np.all(self.viscous == 0.0))

    def __repr__(self) -> str:
        return (
            f"CoulombViscousFriction(coulomb={np.array2string(self.coulomb)}, "
            f"viscous={np.array2string(self.viscous)}, "
            f"smoothing_velocity={self.smoothing_velocity:g})"
        )


def as_friction_model(value: FrictionModel | float | None, n: int, name: str) -> FrictionModel:
    """``value`` as a friction model for ``n`` joints: None (no friction), a model (broadcast), or a viscous
    coefficient ``D_v`` [Nms/rad] (a number or one per joint); ParameterError naming ``name`` otherwise."""
    if value is None:
        return NoFriction()
    if isinstance(value, FrictionModel):
        return value.broadcast(n)
    if isinstance(value, (int, float, np.floating, np.integer, list, tuple, np.ndarray)):
        return ViscousFriction(value).broadcast(n)
    raise ParameterError(name, value, "must be a FrictionModel, a viscous coefficient or None")
