"""elasticjoint: elastic-joint robots on Pinocchio, and collision detection from their own sensors.

The subpackages follow the data flow model -> simulation -> monitors ->
detection -> experiments -> plots and replay (see the README's "Where things
are"). This top level holds what a first script needs; everything else is
imported from its subpackage.
"""

from __future__ import annotations

from typing import Any

from ._deprecated import install as _install_deprecated_modules
from ._deprecated import moved_name as _moved_name
from .errors import ElasticJointError, ParameterError
from .experiments.presets import SCENARIOS
from .experiments.run import run_scenario, run_scenarios, run_study
from .experiments.scenario import Scenario
from .experiments.scenario_run import ScenarioRun
from .measurement import Measurement
from .model.loading import load_robot
from .model.robot import ElasticRobot, State
from .monitors.energy_residual import EnergyResidual
from .monitors.momentum_residual import MomentumResidual
from .simulation.control import ControlGains, MotorPDController
from .simulation.loop import RunSpec, simulate, simulate_runs
from .simulation.point_forces import ContactSchedule, PointForce
from .simulation.result import SimulationResult
from .simulation.sensors import OriginalModelNoise, SensorModel

__version__ = "0.2.0"

__all__ = [
    "__version__",
    "ElasticJointError",
    "ParameterError",
    "ElasticRobot",
    "State",
    "load_robot",
    "Measurement",
    "SensorModel",
    "OriginalModelNoise",
    "PointForce",
    "ContactSchedule",
    "ControlGains",
    "MotorPDController",
    "RunSpec",
    "simulate",
    "simulate_runs",
    "SimulationResult",
    "EnergyResidual",
    "MomentumResidual",
    "Scenario",
    "ScenarioRun",
    "SCENARIOS",
    "run_scenario",
    "run_scenarios",
    "run_study",
]

_install_deprecated_modules()


def __getattr__(name: str) -> Any:
    """Names the top level held before version 0.2, found in their subpackage with a DeprecationWarning."""
    return _moved_name(name)
