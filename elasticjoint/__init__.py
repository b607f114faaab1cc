"""elasticjoint: elastic-joint robots on Pinocchio, and collision detection from their own sensors.

The public names are listed in ``__all__``; the modules follow the data flow
robot -> integrator -> sensors -> controller and monitors -> detector -> result,
and experiments (scenario -> run -> summaries) -> plots and replay.
"""

from __future__ import annotations

from .contacts import ContactSchedule, PointForce
from .control import ControlGains, MotorPDController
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
from .experiments import SCENARIOS, Scenario, ScenarioRun, run_scenario, run_scenarios, run_study
from .friction import CoulombViscousFriction, FrictionModel, NoFriction, ViscousFriction
from .integrator import SemiImplicitEuler, StormerVerlet, SymplecticEuler
from .monitors import EnergyResidual, MomentumResidual
from .robot import ElasticRobot, PowerTerms, State, load_robot
from .sensors import IDEAL_SENSORS, Measurement, OriginalModelNoise, SensorModel
from .simulation import Monitor, RunSpec, SimulationResult, simulate, simulate_runs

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
    "OriginalModelNoise",
    "IDEAL_SENSORS",
    "Monitor",
    "SimulationResult",
    "simulate",
    "RunSpec",
    "simulate_runs",
    "PointForce",
    "ContactSchedule",
    "ControlGains",
    "MotorPDController",
    "EnergyResidual",
    "MomentumResidual",
    "Scenario",
    "ScenarioRun",
    "SCENARIOS",
    "run_scenario",
    "run_scenarios",
    "run_study",
]
