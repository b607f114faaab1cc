"""Old import paths, kept for one release: each imports the new one with a DeprecationWarning.

Version 0.2 moved the modules of the package root into subpackages
(``elasticjoint.robot`` is now ``elasticjoint.model.robot``, and so on) and
kept at the top level only what a first script needs. Code that imports an
old module path or an old top-level name still works, with a warning that
names the new place; version 0.3 removes these aliases.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType
from typing import Any

__all__ = ["install"]

#: Old module path -> new module path.
MODULES = {
    "elasticjoint.calibration": "elasticjoint.logs.calibration",
    "elasticjoint.catalog": "elasticjoint.model.catalog",
    "elasticjoint.contacts": "elasticjoint.simulation.point_forces",
    "elasticjoint.control": "elasticjoint.simulation.control",
    "elasticjoint.deflection": "elasticjoint.logs.deflection",
    "elasticjoint.energy": "elasticjoint.model.energy",
    "elasticjoint.friction": "elasticjoint.model.friction",
    "elasticjoint.identification": "elasticjoint.detection.identification",
    "elasticjoint.integrator": "elasticjoint.simulation.integrator",
    "elasticjoint.log_monitor": "elasticjoint.logs.monitor",
    "elasticjoint.log_stats": "elasticjoint.logs.stats",
    "elasticjoint.points": "elasticjoint.model.points",
    "elasticjoint.result": "elasticjoint.simulation.result",
    "elasticjoint.robot": "elasticjoint.model.robot",
    "elasticjoint.sensors": "elasticjoint.simulation.sensors",
    "elasticjoint.sidecar": "elasticjoint.model.sidecar",
    "elasticjoint.thresholds": "elasticjoint.detection.thresholds",
    "elasticjoint.urdf_checks": "elasticjoint.model.urdf_checks",
    "elasticjoint.experiments.gains": "elasticjoint.simulation.gains",
    "elasticjoint.experiments.result": "elasticjoint.experiments.scenario_run",
    "elasticjoint.monitors.detector": "elasticjoint.detection.events",
    "elasticjoint.monitors.rules": "elasticjoint.detection.rules",
    "elasticjoint.monitors.energy": "elasticjoint.monitors.energy_residual",
    "elasticjoint.monitors.momentum": "elasticjoint.monitors.momentum_residual",
    "elasticjoint.campaigns.calibration": "elasticjoint.campaigns.threshold_calibration",
    "elasticjoint.campaigns.report": "elasticjoint.campaigns.outputs",
    "elasticjoint.trajectories.report": "elasticjoint.trajectories.report_path",
    "elasticjoint.plotting.report": "elasticjoint.plotting.report_figures",
    "elasticjoint.campaigns.docs": "elasticjoint.reproduction.campaigns",
    "elasticjoint.bodies.contact": "elasticjoint.bodies.body_contact",
}

#: Old top-level name -> the module that holds it now.
NAMES = {
    "CalibrationError": "elasticjoint.errors",
    "LogError": "elasticjoint.errors",
    "LogFormatError": "elasticjoint.errors",
    "MeasurementError": "elasticjoint.errors",
    "ModelError": "elasticjoint.errors",
    "ScheduleError": "elasticjoint.errors",
    "SimulationError": "elasticjoint.errors",
    "FrictionModel": "elasticjoint.model.friction",
    "NoFriction": "elasticjoint.model.friction",
    "ViscousFriction": "elasticjoint.model.friction",
    "CoulombViscousFriction": "elasticjoint.model.friction",
    "PowerTerms": "elasticjoint.model.robot",
    "SemiImplicitEuler": "elasticjoint.simulation.integrator",
    "SymplecticEuler": "elasticjoint.simulation.integrator",
    "StormerVerlet": "elasticjoint.simulation.integrator",
    "IDEAL_SENSORS": "elasticjoint.simulation.sensors",
    "Monitor": "elasticjoint.monitors.base",
}


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} is deprecated and will be removed in elasticjoint 0.3: use {new}",
                  DeprecationWarning, stacklevel=3)


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        _warn(spec.name, self.new)
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """The new module is already executed."""


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        new = MODULES.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new))


def install() -> None:
    """Put the finder of the old module paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())


def moved_name(name: str) -> Any:
    """An old top-level name from its new module, with a DeprecationWarning; AttributeError if unknown."""
    module = NAMES.get(name)
    if module is None:
        raise AttributeError(f"module 'elasticjoint' has no attribute {name!r}")
    _warn(f"elasticjoint.{name}", f"{module}.{name}")
    return getattr(importlib.import_module(module), name)
