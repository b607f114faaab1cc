"""What the simulation loop takes from its users: controllers and external torques.

A :class:`Controller` maps a measurement to motor torques at the control
rate; an :class:`ExternalTorque` gives the joint torque of the forces the
environment applies, at every plant step; a :class:`BindableExternal` (a
contact schedule, compliant bodies) becomes one once it knows the robot.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..measurement import Measurement

if TYPE_CHECKING:
    from ..model.robot import ElasticRobot

__all__ = ["Controller", "ExternalTorque", "PlantExternalTorque", "BindableExternal"]


@runtime_checkable
class Controller(Protocol):
    """``controller(t, measurement) -> tau_m`` [Nm] (n,), called at every control instant.

    An object with ``reset()`` is reset before a run; one with ``t_end`` [s]
    (the end of its trajectory) is refused for a run longer than that.
    """

    def __call__(self, t: float, measurement: Measurement) -> ArrayLike: ...


@runtime_checkable
class ExternalTorque(Protocol):
    """``external(t, q) -> tau_ext`` [Nm] (n,) or None (no force), called at every plant step.

    With the attribute ``uses_velocity = True`` it is called ``external(t, q, dq)``.
    """

    def __call__(self, t: float, q: np.ndarray, /) -> np.ndarray | None: ...


#: What the plant integrators call: ``(t, q, dq) -> tau_ext`` [Nm].
class PlantExternalTorque(Protocol):
    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray, /) -> np.ndarray: ...


@runtime_checkable
class BindableExternal(Protocol):
    """Something that becomes an external torque for a given robot (``bind(robot)``), e.g. a contact schedule."""

    def bind(self, robot: ElasticRobot) -> ExternalTorque: ...
