"""Tests of elasticjoint.model.sidecar: round trip, defaults, every error case, and
the bundled sidecars against their URDFs."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from elasticjoint.errors import ModelError, ParameterError
from elasticjoint.model.catalog import available_robots, describe_robot
from elasticjoint.model.sidecar import (
    DEFAULT_COULOMB_VELOCITY,
    PARAMETER_NAMES,
    JointElasticParameters,
    Sidecar,
    load_sidecar,
)

BASE = """
[robot]
urdf = "arm.urdf"
tip_frame = "tip"
gravity = [0.0, 0.0, -9.81]
"""

JOINT_A = """
[joints.a]
motor_inertia = 0.5
stiffness = 1.0e4
damping = 2.0
viscous = 0.3
coulomb = 1.0
coulomb_velocity = 0.02
"""


def write(tmp_path: Path, text: str, name: str = "arm.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_round_trip_in_model_order(tmp_path):
    # file order b, a; model order a, b, c; c comes from [defaults]
    p = write(
        tmp_path,
        BASE
        + """
[robot.locked]
finger = 0.01

[defaults]
motor_inertia = 0.1
stiffness = 3000
viscous = 0.25

[joints.b]
motor_inertia = 0.4
stiffness = 8000.0
coulomb = 0.5
"""
        + JOINT_A,
    )
    sc = load_sidecar(p)
    assert isinstance(sc, Sidecar)
    assert sc.path == p.resolve()
    assert sc.urdf == "arm.urdf"
    assert sc.urdf_path() == p.resolve().parent / "arm.urdf"
    assert sc.tip_frame == "tip" and sc.base_frame is None
    assert sc.gravity == (0.0, 0.0, -9.81)
    assert dict(sc.locked) == {"finger": 0.01}
    assert sc.joint_names == ("b", "a")
    arr = sc.arrays(["a", "b", "c"])
    assert tuple(arr) == PARAMETER_NAMES
    np.testing.assert_array_equal(arr["motor_inertia"], [0.5, 0.4, 0.1])
    np.testing.assert_array_equal(arr["stiffness"], [1.0e4, 8000.0, 3000.0])
    np.testing.assert_array_equal(arr["damping"], [2.0, 0.0, 0.0])
    np.testing.assert_array_equal(arr["viscous"], [0.3, 0.25, 0.25])  # b: from defaults
    np.testing.assert_array_equal(arr["coulomb"], [1.0, 0.5, 0.0])
    np.testing.assert_array_equal(
        arr["coulomb_velocity"], [0.02, DEFAULT_COULOMB_VELOCITY, DEFAULT_COULOMB_VELOCITY]
    )
    for v in arr.values():
        assert v.dtype == np.float64 and v.shape == (3,)
    assert sc.parameters("c") == JointElasticParameters(0.1, 3000.0, viscous=0.25)
    # a reordering gives the reordered arrays
    np.testing.assert_array_equal(sc.arrays(["c", "a", "b"])["stiffness"], [3000.0, 1.0e4, 8000.0])


def test_elbow3r_bundled_values():
    sc = load_sidecar(describe_robot("elbow3r").sidecar_path)
    arr = sc.arrays(["joint1", "joint2", "joint3"])
    np.testing.assert_array_equal(arr["motor_inertia"], [0.45, 0.3037, 0.1199])
    np.testing.assert_array_equal(arr["stiffness"], [9000.0] * 3)
    np.testing.assert_array_equal(arr["viscous"], [0.8] * 3)
    np.testing.assert_array_equal(arr["coulomb"], [0.0] * 3)
    assert sc.tip_frame == "tool_tip"


@pytest.mark.parametrize("name", available_robots())
def test_bundled_sidecar_matches_urdf(name):
    d = describe_robot(name)
    sc = load_sidecar(d.sidecar_path)
    assert sc.urdf_path(d.package_dirs) == d.urdf_path
    model = pin.buildModelFromUrdf(str(d.urdf_path))
    urdf_joints = set(model.names[1:])  # every non-fixed joint of the URDF
    assert set(sc.joints) | set(sc.locked) == urdf_joints
    assert not set(sc.joints) & set(sc.locked)
    assert sc.joint_names == d.arm_joints  # file order is chain order
    assert dict(sc.locked) == dict(d.locked_joints)
    assert sc.tip_frame == d.tip_frame
    assert sc.gravity == (0.0, 0.0, -9.81)
    arr = sc.arrays(d.arm_joints)
    assert np.all(arr["motor_inertia"] > 0) and np.all(arr["stiffness"] > 0)
    if name != "elbow3r":
        # documented ranges: 0.05..1 kg m^2, 1e3..5e4 Nm/rad, 0.1..1 Nms/rad
        assert np.all((arr["motor_inertia"] >= 0.05) & (arr["motor_inertia"] <= 1.0))
        assert np.all((arr["stiffness"] >= 1e3) & (arr["stiffness"] <= 5e4))
        assert np.all((arr["viscous"] >= 0.1) & (arr["viscous"] <= 1.0))
        # inertias and stiffnesses do not grow towards the tip
        assert np.all(np.diff(arr["motor_inertia"]) <= 0)
        assert np.all(np.diff(arr["stiffness"]) <= 0)


def test_missing_file(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(ModelError, match="nope.toml") as exc:
        load_sidecar(p)
    assert exc.value.source == str(p)


def test_toml_syntax_error(tmp_path):
    p = write(tmp_path, BASE + "[joints.a]\nstiffness = = 3\n", name="broken.toml")
    with pytest.raises(ModelError, match="broken.toml.*not valid TOML"):
        load_sidecar(p)


def test_joint_not_in_model(tmp_path):
    p = write(tmp_path, BASE + JOINT_A)
    sc = load_sidecar(p)
    with pytest.raises(ModelError, match=r"'a'.*not in the model") as exc:
        sc.arrays(["j1", "j2"])
    assert "arm.toml" in str(exc.value)


def test_model_joint_missing_without_defaults(tmp_path):
    sc = load_sidecar(write(tmp_path, BASE + JOINT_A))
    with pytest.raises(ModelError, match=r"'j2'.*arm\.toml"):
        sc.arrays(["a", "j2"])


def test_model_joint_missing_with_incomplete_defaults(tmp_path):
    sc = load_sidecar(write(tmp_path, BASE + "[defaults]\nviscous = 0.2\n" + JOINT_A))
    with pytest.raises(ModelError, match=r"'j2'.*motor_inertia, stiffness"):
        sc.arrays(["a", "j2"])


def test_duplicate_model_joint_names(tmp_path):
    sc = load_sidecar(write(tmp_path, BASE + JOINT_A))
    with pytest.raises(ParameterError, match="'a' appears twice"):
        sc.arrays(["a", "a"])


def test_locked_joint_active_in_model(tmp_path):
    sc = load_sidecar(write(tmp_path, BASE + "[robot.locked]\nf = 0.0\n" + JOINT_A))
    with pytest.raises(ModelError, match="'f'.*locked"):
        sc.arrays(["a", "f"])


@pytest.mark.parametrize(
    "text, key, value",
    [
        (JOINT_A.replace("stiffness", "stifness"), "joints.a.stifness", 1.0e4),
        (JOINT_A + "\n[defaults]\nvicsous = 0.1\n", "defaults.vicsous", 0.1),
        (JOINT_A + "\n[extras]\nx = 1\n", "extras", {"x": 1}),
    ],
)
def test_unknown_keys(tmp_path, text, key, value):
    p = write(tmp_path, BASE + text)
    with pytest.raises(ParameterError, match="unknown key") as exc:
        load_sidecar(p)
    assert exc.value.name == key
    assert exc.value.value == value
    assert str(p.resolve()) in str(exc.value)


def test_unknown_robot_key(tmp_path):
    p = write(tmp_path, BASE.replace("tip_frame", "tip_fram") + JOINT_A)
    with pytest.raises(ParameterError, match="robot.tip_fram") as exc:
        load_sidecar(p)
    assert exc.value.name == "robot.tip_fram"


@pytest.mark.parametrize(
    "key, literal, reason",
    [
        ("motor_inertia", "0.0", "> 0"),
        ("motor_inertia", "-0.5", "> 0"),
        ("stiffness", "0", "> 0"),
        ("stiffness", "-100.0", "> 0"),
        ("damping", "-0.1", ">= 0"),
        ("viscous", "-1.0", ">= 0"),
        ("coulomb", "-0.2", ">= 0"),
        ("coulomb_velocity", "0.0", "> 0"),
        ("stiffness", "nan", "finite"),
        ("motor_inertia", "inf", "finite"),
        ("viscous", "-inf", "finite"),
        ("damping", '"1.0"', "number"),
        ("coulomb", "true", "number"),
    ],
)
def test_bad_values(tmp_path, key, literal, reason):
    lines = [ln for ln in JOINT_A.splitlines() if not ln.startswith(key + " ")]
    text = "\n".join(lines) + f"\n{key} = {literal}\n"
    p = write(tmp_path, BASE + text, name="bad_values.toml")
    with pytest.raises(ParameterError) as exc:
        load_sidecar(p)
    assert exc.value.name == f"joints.a.{key}"
    msg = str(exc.value)
    assert reason in msg
    assert f"joints.a.{key}=" in msg
    assert "bad_values.toml" in msg


def test_bad_default_value(tmp_path):
    p = write(tmp_path, BASE + "[defaults]\nstiffness = -1.0\n" + JOINT_A)
    with pytest.raises(ParameterError, match=r"defaults\.stiffness=-1\.0: must be > 0"):
        load_sidecar(p)


def test_joint_missing_required_key(tmp_path):
    p = write(tmp_path, BASE + "[joints.a]\nmotor_inertia = 0.2\n")
    with pytest.raises(ParameterError, match="joints.a.stiffness") as exc:
        load_sidecar(p)
    assert "missing" in str(exc.value)


@pytest.mark.parametrize(
    "gravity, name",
    [("[0.0, -9.81]", "robot.gravity"), ('[0.0, 0.0, "g"]', "robot.gravity[2]")],
)
def test_bad_gravity(tmp_path, gravity, name):
    p = write(tmp_path, BASE.replace("[0.0, 0.0, -9.81]", gravity) + JOINT_A)
    with pytest.raises(ParameterError) as exc:
        load_sidecar(p)
    assert exc.value.name == name


def test_missing_urdf_key(tmp_path):
    p = write(tmp_path, BASE.replace('urdf = "arm.urdf"', "") + JOINT_A)
    with pytest.raises(ModelError, match="urdf"):
        load_sidecar(p)


def test_locked_and_listed(tmp_path):
    p = write(tmp_path, BASE + "[robot.locked]\na = 0.0\n" + JOINT_A)
    with pytest.raises(ModelError, match="'a' is both locked"):
        load_sidecar(p)


def test_no_joints_at_all(tmp_path):
    with pytest.raises(ModelError, match="no \\[joints"):
        load_sidecar(write(tmp_path, BASE))


def test_joint_parameters_direct_checks():
    p = JointElasticParameters(motor_inertia=1, stiffness=2)
    assert (p.motor_inertia, p.stiffness, p.damping, p.viscous, p.coulomb) == (
        1.0,
        2.0,
        0.0,
        0.0,
        0.0,
    )
    assert isinstance(p.motor_inertia, float)
    assert p.coulomb_velocity == DEFAULT_COULOMB_VELOCITY
    with pytest.raises(ParameterError, match="stiffness"):
        JointElasticParameters(motor_inertia=1.0, stiffness=0.0)
    with pytest.raises(ParameterError, match="damping"):
        JointElasticParameters(motor_inertia=1.0, stiffness=1.0, damping=float("nan"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.stiffness = 3.0  # type: ignore[misc]
