"""Shared fixtures for the tests of the foundation (robot, friction, integrator, simulation).

Every robot here is the report's 3R elbow (robots/elbow3r.urdf) built directly
with :meth:`ElasticRobot.from_urdf`, with the parameters of PARAMETERS.md:
B = diag(0.45, 0.3037, 0.1199) kg m^2, K_J = 9000 Nm/rad.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from elasticjoint import ElasticRobot

ROBOTS = Path(__file__).parents[1] / "robots"
# the shared helpers (_runs.py, bad_input_table.py) import by name from every folder of the tests
sys.path.insert(0, str(Path(__file__).parent))
ELBOW_B = (0.45, 0.3037, 0.1199)  # [kg m^2]
ELBOW_K = 9000.0  # [Nm/rad]


@pytest.fixture(scope="session")
def robots_dir() -> Path:
    """The repository's robots/ directory (URDF and TOML files)."""
    assert (ROBOTS / "elbow3r.urdf").is_file()
    return ROBOTS


@pytest.fixture(scope="session")
def make_robot(robots_dir: Path) -> Callable[..., ElasticRobot]:
    """Factory: ``make_robot(**overrides)`` builds the elbow with the report's B and K_J."""

    def build(**overrides) -> ElasticRobot:
        kwargs = {
            "motor_inertia": list(ELBOW_B),
            "joint_stiffness": ELBOW_K,
            "tip_frame": "tool_tip",
        }
        kwargs.update(overrides)
        return ElasticRobot.from_urdf(robots_dir / "elbow3r.urdf", **kwargs)

    return build


@pytest.fixture(scope="session")
def elbow(make_robot) -> ElasticRobot:
    """The elbow without friction, gravity 9.81 m/s^2 along -z (the ideal plant of 5.1)."""
    return make_robot()


@pytest.fixture(scope="session")
def elbow_viscous(make_robot) -> ElasticRobot:
    """The elbow with motor viscous friction D_v = 0.8 Nms/rad (the real plant of 5.2)."""
    return make_robot(motor_friction=0.8)


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator: every test that draws numbers draws the same ones."""
    return np.random.default_rng(20240611)


@pytest.fixture(scope="session")
def panda() -> ElasticRobot:
    """The Panda of the catalogue (example-robot-data's URDF, the bundled sidecar)."""
    from elasticjoint import load_robot

    return load_robot("panda")


@pytest.fixture(scope="session")
def ur5() -> ElasticRobot:
    """The UR5 of the catalogue."""
    from elasticjoint import load_robot

    return load_robot("ur5")
