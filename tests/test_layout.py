"""Tests of the layout and the surface: folders by concern, no private or circular imports, public names,
the deprecated aliases, light import, error hierarchy, version."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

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
    # the top level keeps the root and the error of bad arguments; the others live in elasticjoint.errors
    assert elasticjoint.ElasticJointError is errors.ElasticJointError
    assert elasticjoint.ParameterError is errors.ParameterError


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


PACKAGE = Path(elasticjoint.__file__).parent
#: The folders of the package, by concern, and the modules its root keeps.
SUBPACKAGES = {"model", "simulation", "monitors", "detection", "logs", "trajectories", "experiments", "bodies",
               "campaigns", "plotting", "viz", "reproduction"}
ROOT_MODULES = {"__init__", "__main__", "cli", "errors", "measurement", "_checks", "_json", "_deprecated"}


def _modules() -> list[str]:
    return [i.name for i in pkgutil.walk_packages(elasticjoint.__path__, "elasticjoint.") if not i.name.endswith("__main__")]


def test_the_root_holds_the_subpackages_and_a_few_modules():
    subpackages = {i.name for i in pkgutil.iter_modules(elasticjoint.__path__) if i.ispkg} - {"robots"}
    modules = {i.name for i in pkgutil.iter_modules(elasticjoint.__path__) if not i.ispkg} | {"__init__"}
    assert subpackages == SUBPACKAGES
    assert modules == ROOT_MODULES


def test_the_tests_are_laid_out_like_the_package():
    tests = Path(__file__).parent
    folders = {p.name for p in tests.iterdir() if p.is_dir() and p.name not in ("data", "__pycache__")}
    assert folders == SUBPACKAGES
    for folder in folders:
        assert list((tests / folder).glob("test_*.py")), folder


def _imported_names(path: Path) -> list[tuple[int, str, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level == 0 and not module.startswith("elasticjoint"):
                continue
            out += [(node.lineno, module, a.name) for a in node.names]
    return out


def test_no_module_imports_a_private_name_from_another():
    roots = [PACKAGE, Path(__file__).parent, PACKAGE.parent / "benchmarks", PACKAGE.parent / "examples"]
    private = []
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            for line, module, name in _imported_names(path):
                if name.startswith("_") and name not in ("__version__", "__doc__"):
                    private.append(f"{path}:{line}: from {module} import {name}")
    assert private == []


IMPORT_EACH = """
import importlib, sys
failed = []
for name in sys.argv[1:]:
    for m in [m for m in sys.modules if m == "elasticjoint" or m.startswith("elasticjoint.")]:
        del sys.modules[m]
    try:
        importlib.import_module(name)
    except Exception as exc:
        failed.append(f"{name}: {type(exc).__name__}: {exc}")
print("\\n".join(failed))
"""


def test_every_module_imports_alone():
    """No circular import: each module imported first, with no module of the package loaded."""
    out = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", IMPORT_EACH, *_modules()],
                         capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.strip() == ""


OLD_PATHS = """
import importlib, sys, warnings
warnings.simplefilter("error", DeprecationWarning)
for old in sys.argv[1:]:
    try:
        importlib.import_module(old)
        print(old, "imported without a warning")
    except DeprecationWarning as w:
        print(old, w)
"""


def test_the_old_import_paths_still_work_with_a_warning():
    from elasticjoint._deprecated import MODULES, NAMES

    out = subprocess.run([sys.executable, "-c", OLD_PATHS, *MODULES], capture_output=True, text=True, timeout=300,
                         check=True)
    lines = out.stdout.splitlines()
    assert len(lines) == len(MODULES)
    for line, (old, new) in zip(lines, MODULES.items(), strict=True):
        assert line.startswith(f"{old} ") and line.endswith(f"use {new}"), line
    for name, module in NAMES.items():
        with pytest.warns(DeprecationWarning, match=f"use {module}.{name}"):
            value = getattr(elasticjoint, name)
        assert value is getattr(importlib.import_module(module), name)
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        elasticjoint.no_such_name  # noqa: B018


def test_an_old_module_path_is_the_new_module():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old = importlib.import_module("elasticjoint.contacts")
    from elasticjoint.simulation import point_forces

    assert old is point_forces and old.PointForce is elasticjoint.PointForce


def test_every_module_lists_only_names_it_has():
    for name in _modules():
        module = importlib.import_module(name)
        missing = [n for n in getattr(module, "__all__", ()) if not hasattr(module, n)]
        assert missing == [], name
