"""Tests of elasticjoint.logs.calibration: known friction and payload recovered, consistency, the sidecar round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from elasticjoint import ElasticRobot, load_robot
from elasticjoint.errors import CalibrationError
from elasticjoint.logs.calibration import ModelCalibrationSettings, calibrate_model, physical_consistency
from elasticjoint.logs.monitor import calibrate_log
from elasticjoint.logs.reader import LogReader

DATA = Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def iiwa() -> ElasticRobot:
    return ElasticRobot.from_urdf(DATA / "iiwa14.urdf", motor_inertia=1.0, joint_stiffness=1.0, tip_frame="iiwa_link_ee")


def _synthetic(robot: ElasticRobot, coulomb, viscous, payload_mass: float, duration: float = 8.0):
    """tau_J of a rigid robot with link friction and a point mass at the tip, on an exciting motion."""
    t = np.arange(0.0, duration, 1e-3)
    f = np.array([0.31, 0.53, 0.41, 0.67, 0.79, 0.59, 0.97])
    q = 0.6 * np.sin(2 * np.pi * np.outer(t, f))
    dq = 0.6 * 2 * np.pi * f * np.cos(2 * np.pi * np.outer(t, f))
    ddq = -0.6 * (2 * np.pi * f) ** 2 * np.sin(2 * np.pi * np.outer(t, f))
    model = robot.model.copy()
    frame = model.frames[model.getFrameId(robot.tip_frame)]
    model.inertias[frame.parentJoint] += frame.placement.act(pin.Inertia(payload_mass, np.array([0.0, 0.0, 0.05]), np.zeros((3, 3))))
    data = model.createData()
    tau = np.array([pin.rnea(model, data, q[k], dq[k], ddq[k]) for k in range(t.size)])
    tau += coulomb * np.tanh(dq / 0.01) + viscous * dq
    return t, q, dq, tau


def test_known_friction_and_payload_are_recovered(iiwa):
    coulomb = np.array([1.0, 2.0, 0.5, 1.5, 0.3, 0.2, 0.1])
    viscous = np.array([3.0, 4.0, 1.0, 2.0, 0.5, 0.4, 0.2])
    t, q, dq, tau = _synthetic(iiwa, coulomb, viscous, 1.5)
    cal = calibrate_model(iiwa, t, q, dq, tau, settings=ModelCalibrationSettings(inertial=False, cutoff=20.0))
    assert cal.moving.all()
    np.testing.assert_allclose(cal.coulomb, coulomb, rtol=0.05, atol=0.05)
    np.testing.assert_allclose(cal.viscous, viscous, rtol=0.05, atol=0.05)
    assert cal.payload["mass"] == pytest.approx(1.5, rel=0.03)
    np.testing.assert_allclose(cal.payload["com"], [0.0, 0.0, 0.05], atol=0.01)
    assert np.all(cal.rms_after < 0.1 * cal.rms_before)


def test_physical_consistency_flags_a_body_that_breaks_the_triangle_inequality():
    good = pin.Inertia(2.0, np.zeros(3), np.diag([0.1, 0.1, 0.15])).toDynamicParameters()
    assert physical_consistency(good)["consistent"]
    bad = pin.Inertia(2.0, np.zeros(3), np.diag([0.1, 0.1, 0.25])).toDynamicParameters()  # 0.1 + 0.1 < 0.25
    check = physical_consistency(bad)
    assert check["inertia_positive_definite"] and not check["triangle_inequalities"] and not check["consistent"]
    assert not physical_consistency(-good)["mass_positive"]


@pytest.fixture(scope="module")
def excerpt_calibration(iiwa):
    reader = LogReader(DATA / "iiwa14_J2_chirp_excerpt.csv.gz", 7, columns="tau_J=tau_measured_raw", torque_sign=-1)
    return calibrate_log(reader, iiwa)


def test_the_excerpt_calibration_is_consistent_and_fits_better(excerpt_calibration):
    cal = excerpt_calibration
    assert [j for j, m in zip(cal.joint_names, cal.moving, strict=True) if m] == ["iiwa_joint_2"]  # joint 4 moves enough only later in the log
    assert all(c["consistent"] for c in cal.consistency.values())
    assert cal.rms_after[1] < 0.8 * cal.rms_before[1]  # joint 2: friction and inertia
    assert np.all(cal.rms_after <= cal.rms_before * 1.1) and cal.rms_after.sum() < 0.5 * cal.rms_before.sum()


def test_the_sidecar_reads_back_to_the_calibrated_model(iiwa, excerpt_calibration, tmp_path):
    path = excerpt_calibration.write_sidecar(tmp_path / "model.toml", iiwa)
    back = load_robot(path)
    applied = excerpt_calibration.apply(iiwa)
    q = np.linspace(-0.5, 0.5, 7)
    dq = np.linspace(1.0, -1.0, 7)
    np.testing.assert_allclose(back.mass_matrix(q), applied.mass_matrix(q), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(back.gravity(q), applied.gravity(q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(back.link_friction.torque(dq), applied.link_friction.torque(dq), rtol=1e-12)
    assert "rms_residual_after" in back.sidecar_path.read_text()


def test_too_short_a_window_is_refused(iiwa):
    t = np.arange(0.0, 0.15, 1e-3)
    z = np.zeros((t.size, 7))
    with pytest.raises(CalibrationError, match="long enough"):
        calibrate_model(iiwa, t, z, z, z)


def test_joint_stiffness_is_recovered_from_motor_side_positions(iiwa):
    """The log's positions are the motor's, theta = q + tau_J / K: K comes back, and the link's model with it."""
    coulomb = np.array([1.0, 2.0, 0.5, 1.5, 0.3, 0.2, 0.1])
    viscous = np.array([3.0, 4.0, 1.0, 2.0, 0.5, 0.4, 0.2])
    t, q, dq, tau = _synthetic(iiwa, coulomb, viscous, 1.5)
    K = np.array([2e4, 8e3, 1.5e4, 6e3, 5e3, 4e3, 3e3])  # [Nm/rad]
    theta = q + tau / K
    dtheta = dq + np.gradient(tau, t, axis=0) / K
    settings = ModelCalibrationSettings(inertial=False, cutoff=20.0, stiffness=True)
    cal = calibrate_model(iiwa, t, theta, dtheta, tau, settings=settings)
    loaded = np.array([False, True, False, True, False, False, False])  # the largest deflections: 10 mrad and more
    np.testing.assert_allclose(cal.stiffness[loaded], K[loaded], rtol=0.03)
    assert cal.stiffness[0] == pytest.approx(K[0], rel=0.2)  # joint 1: 2.5 mrad, to 20 %
    np.testing.assert_allclose(cal.compliance, 1.0 / cal.stiffness)
    np.testing.assert_allclose(cal.coulomb, coulomb, rtol=0.1, atol=0.1)
    assert cal.payload["mass"] == pytest.approx(1.5, rel=0.05)
    ignoring = calibrate_model(iiwa, t, theta, dtheta, tau, settings=ModelCalibrationSettings(inertial=False, cutoff=20.0))
    assert ignoring.stiffness is None and np.all(cal.rms_after[loaded] < 0.3 * ignoring.rms_after[loaded])
    assert cal.to_dict()["stiffness"]["iiwa_joint_2"] == pytest.approx(cal.stiffness[1])
    assert cal.apply(iiwa).joint_stiffness[1] == pytest.approx(cal.stiffness[1])
