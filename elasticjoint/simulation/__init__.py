"""The simulated robot in a loop: plant, contacts, sensors and controller, stepped at fixed rates.

The data flows integrator -> sensors -> controller and monitors -> log:

* :mod:`~elasticjoint.simulation.integrator`: the plant's fixed-step integrators.
* :mod:`~elasticjoint.simulation.point_forces`: point forces on links (eqs. 18-19).
* :mod:`~elasticjoint.simulation.sensors`: what the sensors measure (eq. 21).
* :mod:`~elasticjoint.simulation.control`: the motor PD law (eq. 22);
  :mod:`~elasticjoint.simulation.gains`: its gains for any robot.
* :mod:`~elasticjoint.simulation.loop`: :func:`simulate`, :func:`simulate_runs`.
* :mod:`~elasticjoint.simulation.result`: :class:`SimulationResult`, its log files.
"""

from __future__ import annotations

from .control import ControlGains, MotorPDController
from .gains import motor_pd_gains
from .integrator import INTEGRATORS, SemiImplicitEuler, StormerVerlet, SymplecticEuler
from .loop import RunSpec, simulate, simulate_batch, simulate_runs
from .point_forces import ContactSchedule, PointForce
from .protocols import BindableExternal, Controller, ExternalTorque
from .result import SimulationResult, open_log, read_log
from .sensors import IDEAL_SENSORS, OriginalModelNoise, SensorModel

__all__ = [
    "simulate",
    "simulate_runs",
    "simulate_batch",
    "RunSpec",
    "SimulationResult",
    "read_log",
    "open_log",
    "SensorModel",
    "OriginalModelNoise",
    "IDEAL_SENSORS",
    "PointForce",
    "ContactSchedule",
    "MotorPDController",
    "ControlGains",
    "motor_pd_gains",
    "SemiImplicitEuler",
    "SymplecticEuler",
    "StormerVerlet",
    "INTEGRATORS",
    "Controller",
    "ExternalTorque",
    "BindableExternal",
]
