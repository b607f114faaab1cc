"""Tests of elasticjoint.model.catalog: the robots are found, Pinocchio and yourdfpy
load them, meshes resolve, errors name what is wrong."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from elasticjoint.errors import ModelError
from elasticjoint.model import catalog
from elasticjoint.model.catalog import (
    RobotDescription,
    available_robots,
    describe_robot,
    make_filename_handler,
    resolve_resource,
    robots_directory,
)

# name -> (active joints, visual geometry objects, yourdfpy mesh visuals)
EXPECTED = {
    "elbow3r": (3, 4, 0),
    "panda": (7, 11, 11),
    "ur5": (6, 7, 7),
    "xarm7": (7, 8, 8),
}
# name -> tip frame position in the base frame at q = 0 [m] (from the URDFs)
TIP_AT_ZERO = {
    "elbow3r": (0.9, 0.0, 0.5),  # L2 + L3, L1
    # x: 0.0825 - 0.0825 + 0.088; z: 0.333 + 0.316 + 0.384 - 0.107 - 0.1034
    "panda": (0.088, 0.0, 0.8226),
    "ur5": (0.81725, 0.19145, -0.005491),  # 0.425 + 0.39225, 0.089159 - 0.09465
    "xarm7": (0.206, 0.0, 0.1205),  # folded at joint4 = 0
}
ERD_ROBOTS = ("panda", "ur5", "xarm7")


def reduced_model(d: RobotDescription) -> pin.Model:
    model = pin.buildModelFromUrdf(str(d.urdf_path))
    q0 = pin.neutral(model)
    ids = []
    for name, value in d.locked_joints.items():
        jid = model.getJointId(name)
        assert jid < model.njoints, name
        q0[model.joints[jid].idx_q] = value
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q0) if ids else model


def test_available_robots():
    assert available_robots() == ("elbow3r", "panda", "ur5", "xarm7")


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_pinocchio_builds_arm_model(name):
    d = describe_robot(name)
    assert d.name == name
    assert d.urdf_path.is_absolute() and d.urdf_path.is_file()
    assert d.sidecar_path is not None and d.sidecar_path.is_file()
    model = reduced_model(d)
    n = EXPECTED[name][0]
    assert len(d.arm_joints) == n
    assert model.nq == n and model.nv == n  # all revolute: nq == nv
    assert tuple(model.names)[1:] == d.arm_joints  # chain order
    for j in model.joints[1:]:
        assert j.shortname().startswith("JointModelR"), j.shortname()
        assert not j.shortname().startswith("JointModelRUB")  # no continuous joint
    assert model.existFrame(d.tip_frame)
    assert model.existFrame(d.base_frame)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    oMb = data.oMf[model.getFrameId(d.base_frame)]
    tip = oMb.actInv(data.oMf[model.getFrameId(d.tip_frame)]).translation
    np.testing.assert_allclose(tip, TIP_AT_ZERO[name], atol=1e-5)


def test_panda_locks_fingers():
    d = describe_robot("panda")
    assert dict(d.locked_joints) == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    full = pin.buildModelFromUrdf(str(d.urdf_path))
    assert full.nq == 9
    assert reduced_model(d).nq == 7
    assert d.tip_frame == "panda_hand_tcp"


def test_ur5_and_xarm7_have_no_locked_joints():
    assert dict(describe_robot("ur5").locked_joints) == {}
    assert describe_robot("ur5").tip_frame == "tool0"
    assert dict(describe_robot("xarm7").locked_joints) == {}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_visual_geometry_builds_with_package_dirs(name):
    d = describe_robot(name)
    model = pin.buildModelFromUrdf(str(d.urdf_path))
    geom = pin.buildGeomFromUrdf(
        model, str(d.urdf_path), pin.GeometryType.VISUAL, package_dirs=list(d.package_dirs)
    )
    assert geom.ngeoms == EXPECTED[name][1]
    mesh_paths = [g.meshPath for g in geom.geometryObjects]
    if name == "elbow3r":  # primitives only
        assert set(mesh_paths) == {"CYLINDER"}
        return
    root = Path(d.package_dirs[0])
    for p in mesh_paths:
        assert Path(p).is_file(), p
        assert root in Path(p).parents


@pytest.mark.parametrize("name", ERD_ROBOTS)
def test_meshes_not_found_without_package_dirs(name, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    d = describe_robot(name)
    model = pin.buildModelFromUrdf(str(d.urdf_path))
    with pytest.raises(ValueError, match="could not be found"):
        pin.buildGeomFromUrdf(model, str(d.urdf_path), pin.GeometryType.VISUAL, package_dirs=[])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_yourdfpy_loads_with_filename_handler(name):
    d = describe_robot(name)
    handler = d.filename_handler()
    urdf = yourdfpy.URDF.load(str(d.urdf_path), filename_handler=handler)
    uris = [
        v.geometry.mesh.filename
        for link in urdf.robot.links
        for v in link.visuals
        if v.geometry.mesh is not None
    ]
    assert len(uris) == EXPECTED[name][2]
    for uri in uris:
        assert os.path.isfile(handler(uri)), uri
    # every mesh was loaded into the scene
    assert len(urdf.scene.geometry) >= EXPECTED[name][2]
    movable = [j.name for j in urdf.robot.joints if j.type != "fixed"]
    assert set(d.arm_joints) | set(d.locked_joints) == set(movable)


# the Panda's fingers locked open (yourdfpy moves panda_finger_joint2 as the mimic of joint1)
FINGERS_OPEN = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03}


@pytest.mark.parametrize(("name", "fingers"), [*((n, "closed") for n in sorted(EXPECTED)), ("panda", "open")])
def test_pinocchio_frames_match_yourdfpy_forward_kinematics(name, fingers):
    """Every link frame of the loaded (reduced) model, at seeded random configurations within the
    limits, where yourdfpy's own forward kinematics of the URDF puts it: 1e-9 m, 1e-9."""
    from elasticjoint import load_robot

    d = describe_robot(name)
    locked = FINGERS_OPEN if fingers == "open" else dict(d.locked_joints)
    robot = load_robot(name, locked_joints=locked)
    urdf = yourdfpy.URDF.load(str(d.urdf_path), filename_handler=d.filename_handler(), load_meshes=False)
    model, data = robot.model, robot.model.createData()
    links = [(i, f.name) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    assert {n for _, n in links} == set(urdf.link_map)  # every URDF link is a frame
    rng = np.random.default_rng(sum(map(ord, name)))
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        cfg = {**locked, **dict(zip(robot.joint_names, q, strict=True))}
        urdf.update_cfg({j: cfg[j] for j in urdf.actuated_joint_names})
        pin.framesForwardKinematics(model, data, q)
        for i, link in links:
            T = urdf.get_transform(link, urdf.base_link)  # link in the URDF's root frame
            np.testing.assert_allclose(data.oMf[i].translation, T[:3, 3], rtol=0, atol=1e-9, err_msg=link)
            np.testing.assert_allclose(data.oMf[i].rotation, T[:3, :3], rtol=0, atol=1e-9, err_msg=link)
    if fingers == "open":  # the fingers did move: the left one 3 cm from the closed position
        tip = robot.point_position(q, "panda_leftfinger")
        closed = load_robot(name).point_position(q, "panda_leftfinger")
        assert np.linalg.norm(tip - closed) == pytest.approx(0.03, abs=1e-12)


def test_package_dirs_are_share_and_robots():
    d = describe_robot("panda")
    share, robots = (Path(p) for p in d.package_dirs)
    assert robots == share / "example-robot-data" / "robots"
    assert d.urdf_path == robots / "panda_description" / "urdf" / "panda.urdf"
    dist = importlib.metadata.distribution("example-robot-data")
    assert Path(str(dist.locate_file("."))).resolve() in share.parents


def test_resolve_resource_forms(tmp_path):
    d = describe_robot("ur5")
    long = "package://example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae"
    short = "package://ur_description/meshes/ur5/visual/base.dae"
    assert resolve_resource(long, d.package_dirs) == resolve_resource(short, d.package_dirs)
    assert resolve_resource(long, d.package_dirs).is_file()
    assert resolve_resource("meshes/a.stl", (), tmp_path) == tmp_path / "meshes" / "a.stl"
    with pytest.raises(ModelError, match="nowhere_description") as exc:
        resolve_resource("package://nowhere_description/x.stl", [str(tmp_path)])
    assert str(tmp_path) in str(exc.value)
    # the yourdfpy handler leaves an unresolvable URI as it is
    h = make_filename_handler([str(tmp_path)], tmp_path)
    assert h(fname="package://nowhere_description/x.stl") == "package://nowhere_description/x.stl"


def test_unknown_robot_lists_names():
    with pytest.raises(ModelError) as exc:
        describe_robot("pnada")
    msg = str(exc.value)
    assert "'pnada'" in msg
    for name in ("elbow3r", "panda", "ur5", "xarm7"):
        assert name in msg
    assert exc.value.source == "pnada"


@pytest.fixture
def no_example_robot_data(monkeypatch, tmp_path):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    monkeypatch.setattr(catalog.sys, "prefix", str(tmp_path))
    monkeypatch.delenv("CONDA_PREFIX", raising=False)
    catalog._erd_robots_dir_cached.cache_clear()
    yield
    catalog._erd_robots_dir_cached.cache_clear()


@pytest.mark.parametrize("name", ERD_ROBOTS)
def test_missing_example_robot_data_says_what_to_install(name, no_example_robot_data):
    with pytest.raises(ModelError) as exc:
        describe_robot(name)
    msg = str(exc.value)
    assert "pip install example-robot-data" in msg
    assert repr(name) in msg
    # the bundled robot does not need it
    assert describe_robot("elbow3r").urdf_path.is_file()


def test_robots_directory_and_bundled_elbow():
    root = robots_directory()
    for f in ("elbow3r.urdf", "elbow3r.toml", "panda.toml", "ur5.toml", "xarm7.toml"):
        assert (root / f).is_file(), f
    d = describe_robot("elbow3r")
    assert d.urdf_path == root / "elbow3r.urdf"
    assert d.arm_joints == ("joint1", "joint2", "joint3")
    assert d.tip_frame == "tool_tip"


def test_description_is_frozen():
    d = describe_robot("panda")
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.tip_frame = "x"  # type: ignore[misc]
    with pytest.raises(TypeError):
        d.locked_joints["panda_finger_joint1"] = 0.01  # type: ignore[index]
    assert isinstance(d.package_dirs, tuple) and isinstance(d.arm_joints, tuple)
    assert hash(d) == hash(describe_robot("panda"))
    assert d == describe_robot("panda")
