"""Tests of elasticjoint.model.urdf_checks: each kind of broken URDF is refused with an error naming
the element, at load time; the bundled robots pass."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from elasticjoint import ElasticRobot, load_robot
from elasticjoint.errors import ModelError, ParameterError
from elasticjoint.model.catalog import available_robots, describe_robot
from elasticjoint.model.urdf_checks import check_urdf, joint_limits, require_limits

SOLID = '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>'
LIMIT = '<limit lower="-3" upper="3" effort="50" velocity="5"/>'


def inertial(mass: float = 2.0, inertia: str = SOLID, xyz: str = "0.1 0 0") -> str:
    return f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>{inertia}</inertial>'


def arm(link2: str = inertial(), *, limit2: str = LIMIT, extra: str = "", visual: str = "") -> str:
    """Two revolute joints; link2's body, joint2's limit and extra elements given by the test."""
    return f"""<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/>{LIMIT}</joint>
  <link name="link1">{inertial()}{visual}</link>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>{limit2}</joint>
  <link name="link2">{link2}</link>
  {extra}
</robot>
"""


def write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(path: Path, **kwargs) -> str:
    """The message of the ModelError both check_urdf and ElasticRobot.from_urdf raise."""
    with pytest.raises(ModelError) as direct:
        check_urdf(path, **kwargs)
    with pytest.raises(ModelError) as loading:
        ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=1e3,
                               package_dirs=kwargs.get("package_dirs", ()))
    assert str(loading.value) == str(direct.value)
    assert loading.value.source == path
    return str(direct.value)


def test_a_well_formed_arm_loads(tmp_path):
    path = write(tmp_path, arm())
    check_urdf(path)
    robot = ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=1e3)
    assert robot.joint_names == ("joint1", "joint2")


@pytest.mark.parametrize("name", available_robots())
def test_bundled_robots_pass_the_checks_and_load(name):
    d = describe_robot(name)
    check_urdf(d.urdf_path, package_dirs=d.package_dirs, locked_joints=d.locked_joints)
    robot = load_robot(name)
    assert robot.joint_names == d.arm_joints


def test_pinocchio_alone_loads_a_zero_mass_link_silently(tmp_path):
    """Why the check exists: Pinocchio accepts the file, and the mass matrix is singular."""
    path = write(tmp_path, arm(inertial(mass=0.0, inertia='<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>')))
    model = pin.buildModelFromUrdf(str(path))
    M = pin.crba(model, model.createData(), np.zeros(2))
    assert M[1, 1] == 0.0
    msg = refused(path)
    assert "link 'link2'" in msg and "joint 'joint2'" in msg and "zero mass" in msg


def test_moving_link_without_inertial_is_refused(tmp_path):
    msg = refused(write(tmp_path, arm("")))
    assert "link 'link2'" in msg and "joint 'joint2'" in msg and "no <inertial>" in msg


def test_negative_mass_is_refused_and_named(tmp_path):
    msg = refused(write(tmp_path, arm(inertial(mass=-1.5))))
    assert "link 'link2'" in msg and "-1.5 kg" in msg


def test_inertia_not_positive_definite_is_refused(tmp_path):
    flat = '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/>'
    msg = refused(write(tmp_path, arm(inertial(inertia=flat))))
    assert "link 'link2'" in msg and "not positive definite" in msg
    assert "(0, 0.02, 0.02)" in msg  # its principal moments


def rotated_inertia(moments) -> str:
    """An <inertia> with these principal moments about rotated axes (off-diagonal terms too)."""
    R = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    tensor = R @ np.diag(moments) @ R.T
    keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    return "<inertia " + " ".join(f'{k}="{float(tensor[i, j])!r}"' for k, (i, j) in keys.items()) + "/>"


def test_inertia_breaking_the_triangle_inequality_is_refused(tmp_path):
    msg = refused(write(tmp_path, arm(inertial(inertia=rotated_inertia([0.1, 0.1, 0.3])))))  # 0.1 + 0.1 < 0.3
    assert "link 'link2'" in msg and "triangle inequality" in msg and "(0.1, 0.1, 0.3)" in msg
    # on the edge of the inequality, a thin disc: accepted
    check_urdf(write(tmp_path, arm(inertial(inertia=rotated_inertia([0.1, 0.1, 0.2]))), "disc.urdf"))


def test_a_massless_link_fixed_to_a_massive_one_is_accepted(tmp_path):
    """Pinocchio merges links joined by a fixed joint: the body they form has the mass."""
    extra = ('<joint name="flange_joint" type="fixed"><parent link="link2"/><child link="flange"/>'
             f'<origin xyz="0.3 0 0"/></joint><link name="flange">{inertial(mass=1.0)}</link>')
    check_urdf(write(tmp_path, arm("", extra=extra)))  # link2 massless, its flange not
    with pytest.raises(ModelError, match=r"link 'link2'.*nor the links fixed to it \(flange\)"):
        check_urdf(write(tmp_path, arm("", extra=extra.replace(inertial(mass=1.0), "")), "b.urdf"))


def test_the_body_of_fixed_links_must_have_a_positive_definite_inertia(tmp_path):
    """Two point masses fixed together lie on a line: no moment about it, refused; a third
    off the line makes the body's inertia positive definite."""
    point = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    extra = ('<joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
             f'<origin xyz="0.3 0 0"/></joint><link name="tip">{inertial(1.0, point)}</link>')
    msg = refused(write(tmp_path, arm(inertial(1.0, point), extra=extra)))
    assert "link 'link2' (moved by joint 'joint2') with the links fixed to it (tip)" in msg
    assert "not positive definite" in msg
    third = ('<joint name="side_joint" type="fixed"><parent link="link2"/><child link="side"/>'
             f'<origin xyz="0 0 0.2"/></joint><link name="side">{inertial(1.0, point)}</link>')
    check_urdf(write(tmp_path, arm(inertial(1.0, point), extra=extra + third), "c.urdf"))


def test_a_locked_massless_joint_is_accepted(tmp_path):
    """A massless finger is refused while it moves, accepted once locked (it is then fixed)."""
    extra = ('<joint name="finger_joint" type="prismatic"><parent link="link2"/><child link="finger"/>'
             f'<axis xyz="1 0 0"/>{LIMIT}</joint><link name="finger"/>')
    path = write(tmp_path, arm(extra=extra))
    with pytest.raises(ModelError, match="link 'finger' .moved by joint 'finger_joint'"):
        check_urdf(path)
    check_urdf(path, locked_joints={"finger_joint"})
    robot = ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=1e3, locked_joints={"finger_joint": 0.01})
    assert robot.joint_names == ("joint1", "joint2")


def test_revolute_joint_without_limit_is_named(tmp_path):
    path = write(tmp_path, arm(limit2=""))
    with pytest.raises(ValueError, match="does not contain a valid URDF model"):  # Pinocchio names nothing
        pin.buildModelFromUrdf(str(path))
    msg = refused(path)
    assert "revolute joint 'joint2' has no <limit>" in msg


def test_missing_mesh_file_is_named(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "link1.stl").write_text("solid x\nendsolid x\n")
    good = '<visual><geometry><mesh filename="meshes/link1.stl"/></geometry></visual>'
    check_urdf(write(tmp_path, arm(visual=good)))
    msg = refused(write(tmp_path, arm(visual=good.replace("link1.stl", "lost.stl")), "b.urdf"))
    assert "meshes/lost.stl" in msg and "link 'link1'" in msg and "visual" in msg
    collision = good.replace("visual", "collision").replace("link1.stl", "gone.dae")
    msg = refused(write(tmp_path, arm(visual=collision), "c.urdf"))
    assert "gone.dae" in msg and "collision" in msg


def test_package_meshes_are_checked_when_package_dirs_are_given(tmp_path):
    pkg = tmp_path / "share" / "arm_description" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "link1.stl").write_text("solid x\nendsolid x\n")
    visual = '<visual><geometry><mesh filename="package://arm_description/meshes/{}"/></geometry></visual>'
    dirs = (str(tmp_path / "share"),)
    check_urdf(write(tmp_path, arm(visual=visual.format("link1.stl"))), package_dirs=dirs)
    missing = write(tmp_path, arm(visual=visual.format("lost.stl")), "b.urdf")
    check_urdf(missing)  # no package_dirs: nothing resolves package://, the dynamics need no mesh
    msg = refused(missing, package_dirs=dirs)
    assert "package://arm_description/meshes/lost.stl" in msg and dirs[0] in msg


def test_joint_limits_as_written(tmp_path):
    path = write(tmp_path, arm(limit2='<limit effort="0" velocity="2"/>'))
    limits = joint_limits(path)
    assert list(limits) == ["joint1", "joint2"]
    j1, j2 = limits["joint1"], limits["joint2"]
    assert (j1.lower, j1.upper, j1.effort, j1.velocity) == (-3.0, 3.0, 50.0, 5.0)
    assert j1.has_position_range and j1.has_effort
    assert (j2.lower, j2.upper, j2.effort) == (None, None, 0.0)
    assert not j2.has_position_range and not j2.has_effort


def test_require_limits_names_the_joints_and_the_purpose(tmp_path):
    path = write(tmp_path, arm(limit2='<limit effort="0" velocity="2"/>'))
    robot = ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=1e3)  # loads: nothing needs limits
    require_limits(robot, "position", "the trajectory check", joints=["joint1"])
    with pytest.raises(ModelError, match=r"the torque limits need the effort limits.*\['joint2'\]") as info:
        require_limits(robot, "effort", "the torque limits")
    assert info.value.source == path
    with pytest.raises(ModelError, match=r"trajectory check.*\['joint2'\].*lower < upper"):
        require_limits(robot, "position", "the trajectory check")
    with pytest.raises(ParameterError, match="kind"):
        require_limits(robot, "velocity", "x")
    require_limits(load_robot("elbow3r"), "effort", "the torque limits")  # 80 Nm on every joint


def test_unparsable_file_is_model_error_naming_it(tmp_path):
    path = write(tmp_path, arm().replace('<robot name="two">', "<robot>"), "nameless.urdf")
    with pytest.raises(ModelError, match=r"nameless\.urdf.*lacks the attribute 'name'"):
        check_urdf(path)
