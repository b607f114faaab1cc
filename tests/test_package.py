"""Tests of the package surface: public names, light import, error hierarchy, version."""

from __future__ import annotations

import re
import subprocess
import sys

import elasticjoint
from elasticjoint import errors


def test_every_public_name_exists():
    assert len(elasticjoint.__all__) == len(set(elasticjoint.__all__))
    missing = [name for name in elasticjoint.__all__ if not hasattr(elasticjoint, name)]
    assert missing == []
    core = ("ElasticRobot", "simulate", "load_robot", "ElasticJointError")
    for name in core:
        assert name in elasticjoint.__all__


def test_the_experiment_names_are_public_and_are_the_modules_own():
    from elasticjoint import experiments, monitors, simulation

    owners = {
        "EnergyResidual": monitors, "MomentumResidual": monitors, "PointForce": simulation,
        "MotorPDController": simulation, "Scenario": experiments, "ScenarioRun": experiments,
        "SCENARIOS": experiments, "run_scenario": experiments, "run_scenarios": experiments,
        "run_study": experiments, "RunSpec": simulation, "simulate_runs": simulation,
    }
    for name, module in owners.items():
        assert name in elasticjoint.__all__, name
        assert getattr(elasticjoint, name) is getattr(module, name), name


def test_public_signatures_spell_velocities_and_thresholds_one_way():
    """Parameters say dq / dtheta (not q_dot / theta_dot) and threshold (not eps)."""
    import inspect

    def parameters(obj):
        if inspect.isclass(obj):
            return [*inspect.signature(obj.__init__).parameters] + [
                p for _, m in inspect.getmembers(obj, inspect.isfunction) if not m.__name__.startswith("_")
                for p in inspect.signature(m).parameters
            ]
        return list(inspect.signature(obj).parameters) if callable(obj) else []

    bad = {}
    for name in elasticjoint.__all__:
        obj = getattr(elasticjoint, name)
        names = [p for p in parameters(obj) if p.endswith("_dot") or p == "eps" or p.startswith("eps_")]
        if names:
            bad[name] = names
    assert bad == {}


def test_import_does_not_load_meshcat_or_matplotlib():
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import elasticjoint, sys; "
            "print('meshcat' in sys.modules, 'matplotlib' in sys.modules)",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert out.stdout.strip() == "False False"


def test_every_error_derives_from_root():
    classes = [getattr(errors, name) for name in errors.__all__]
    assert errors.ElasticJointError in classes
    assert len(classes) == 9
    for cls in classes:
        assert issubclass(cls, elasticjoint.ElasticJointError), cls
        assert issubclass(cls, Exception)
        # the package re-exports them
        assert getattr(elasticjoint, cls.__name__) is cls
    # the ones about values are also ValueErrors, so generic handlers catch them
    value_errors = (
        errors.ParameterError,
        errors.MeasurementError,
        errors.ScheduleError,
        errors.LogFormatError,
        errors.LogError,
        errors.CalibrationError,
    )
    for cls in value_errors:
        assert issubclass(cls, ValueError)
    assert issubclass(errors.SimulationError, RuntimeError)


def test_error_messages_carry_values():
    e = errors.ParameterError("motor_inertia", [-1.0], "must be > 0")
    assert str(e) == "motor_inertia=[-1.0]: must be > 0"
    assert (e.name, e.value, e.reason) == ("motor_inertia", [-1.0], "must be > 0")
    s = errors.SimulationError("diverged", 1.25)
    assert s.time == 1.25 and str(s) == "at t = 1.25 s: diverged"
    m = errors.MeasurementError("q", [float("nan")], "must be finite")
    assert m.field == "q" and "nan" in str(m)


def test_version_is_a_string():
    assert isinstance(elasticjoint.__version__, str)
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", elasticjoint.__version__)
