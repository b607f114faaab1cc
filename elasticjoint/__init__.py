"""elasticjoint: elastic-joint robots on Pinocchio, and collision detection from their own sensors.

The public names are listed in ``__all__``; the modules follow the data flow
robot -> integrator -> sensors -> controller and monitors -> detector -> result.
"""

from __future__ import annotations

from .errors import (
    CalibrationError,
    ElasticJointError,
    LogError,
    LogFormatError,
    MeasurementError,
    ModelError,
    ParameterError,
    ScheduleError,
    SimulationError,
)
from .friction import CoulombViscousFriction, FrictionModel, NoFriction, ViscousFriction
from .integrator import SemiImplicitEuler, StormerVerlet, SymplecticEuler
from .robot import ElasticRobot, PowerTerms, State, load_robot
from .sensors import IDEAL_SENSORS, Measurement, SensorModel
from .simulation import Monitor, SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "ElasticJointError",
    "LogFormatError",
    "LogError",
    "CalibrationError",
    "MeasurementError",
    "ModelError",
    "ParameterError",
    "ScheduleError",
    "SimulationError",
    "FrictionModel",
    "NoFriction",
    "ViscousFriction",
    "CoulombViscousFriction",
    "ElasticRobot",
    "State",
    "PowerTerms",
    "load_robot",
    "SemiImplicitEuler",
    "SymplecticEuler",
    "StormerVerlet",
    "Measurement",
    "SensorModel",
    "IDEAL_SENSORS",
    "Monitor",
    "SimulationResult",
    "simulate",
]
