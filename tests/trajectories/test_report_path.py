"""Tests of elasticjoint.trajectories.report_path: the path of eqs. 15-17 and its joint-space image."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from elasticjoint.trajectories.report import elbow3r_forward_kinematics, elbow3r_joint_trajectory

from elasticjoint.errors import ParameterError
from elasticjoint.trajectories import (
    JointTrajectory,
    ReportPath,
    elbow3r_inverse_kinematics,
    report_joint_trajectory,
)

URDF = Path(__file__).resolve().parents[2] / "robots" / "elbow3r.urdf"
L1, L2, L3 = 0.5, 0.5, 0.4
W = math.pi / 9
# By hand: theta(10 s) = 10 pi / 9 = 200 deg.
X_STOP = -0.3 + 0.3 * math.cos(math.radians(200.0))  # -0.5819077862...
Z_STOP = 0.5 + 0.3 * math.sin(math.radians(200.0))  # 0.3973939570...
GRID = np.arange(30001) * 1e-3  # the 1 ms control instants over 0..30 s
# Times strictly inside the smooth pieces (the arc and the line), away from 0, 10, 20, 30 s.
INSIDE = np.concatenate([np.linspace(0.3, 9.7, 25), np.linspace(20.3, 29.7, 25)])


def fk(q: np.ndarray) -> np.ndarray:
    """Forward kinematics written out independently of the module."""
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    a = L2 * np.cos(q2) + L3 * np.cos(q2 + q3)
    return np.stack([np.cos(q1) * a, np.sin(q1) * a,
                     L1 + L2 * np.sin(q2) + L3 * np.sin(q2 + q3)], axis=-1)


@pytest.fixture(scope="module")
def traj() -> JointTrajectory:
    return report_joint_trajectory(GRID, order=4)


def central(f, t: np.ndarray, h: float) -> np.ndarray:
    return (f(t + h) - f(t - h)) / (2 * h)


def test_path_key_points() -> None:
    path = ReportPath()
    assert X_STOP == pytest.approx(-0.58190779, abs=1e-8)
    assert Z_STOP == pytest.approx(0.39739396, abs=1e-8)
    np.testing.assert_allclose(path.evaluate(0.0, order=0)[0], [0.0, 0.5, 0.5], atol=1e-15)
    np.testing.assert_allclose(path.evaluate(-3.0, order=0)[0], [0.0, 0.5, 0.5], atol=1e-15)
    # a quarter of the way around (t = 4.5 s, theta = 90 deg): top of the circle
    np.testing.assert_allclose(path.evaluate(4.5, order=0)[0], [-0.3, 0.5, 0.8], atol=1e-15)
    stop = [X_STOP, 0.5, Z_STOP]
    for t in (10.0, 12.5, 15.0, 19.999):
        np.testing.assert_allclose(path.evaluate(t, order=0)[0], stop, atol=1e-15)
    # arc end approached from the left agrees with the stop point (continuity)
    np.testing.assert_allclose(path.evaluate(10.0 - 1e-9, order=0)[0], stop, atol=1e-9)
    np.testing.assert_allclose(path.evaluate(25.0, order=0)[0],
                               [X_STOP - 0.05, 0.3, Z_STOP], atol=1e-15)
    end = [X_STOP - 0.1, 0.1, Z_STOP]
    for t in (30.0, 31.0):
        np.testing.assert_allclose(path.evaluate(t, order=0)[0], end, atol=1e-15)
    np.testing.assert_allclose(path.evaluate(30.0 - 1e-9, order=0)[0], end, atol=1e-9)


def test_path_shapes_and_right_continuity() -> None:
    path = ReportPath()
    out = path.evaluate(np.array([0.0, 10.0, 20.0, 30.0, -1.0]), order=4)
    assert len(out) == 5 and all(o.shape == (5, 3) for o in out)
    assert all(o.shape == (3,) for o in path.evaluate(1.0))
    v, a = out[1], out[2]
    np.testing.assert_allclose(v[0], [0.0, 0.0, 0.3 * W], atol=1e-15)  # arc starts at 0 s
    np.testing.assert_allclose(a[0], [-0.3 * W**2, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(v[1], 0.0, atol=0)  # at rest from 10 s
    np.testing.assert_allclose(v[2], [-0.01, -0.04, 0.0], atol=1e-15)  # line from 20 s
    np.testing.assert_allclose(v[3:], 0.0, atol=0)  # at rest from 30 s, and before 0
    np.testing.assert_allclose(np.concatenate(out[2:])[[2, 3, 4, 7, 8, 9]], 0.0, atol=0)


def test_ik_start_point() -> None:
    q = elbow3r_inverse_kinematics([0.0, 0.5, 0.5])
    np.testing.assert_allclose(q, [math.pi / 2, -0.8230, 1.9823], atol=1e-4)
    # by hand: cos q3 = (0.25 - 0.25 - 0.16) / 0.4 = -0.4
    assert q[2] == pytest.approx(math.acos(-0.4), abs=1e-15)
    q_other = elbow3r_inverse_kinematics([0.0, 0.5, 0.5], elbow=-1)
    assert q_other[2] == pytest.approx(-math.acos(-0.4), abs=1e-15)
    np.testing.assert_allclose(fk(q_other), [0.0, 0.5, 0.5], atol=1e-15)


def test_ik_round_trip_on_grid(traj: JointTrajectory) -> None:
    p = ReportPath().evaluate(GRID, order=0)[0]
    q = elbow3r_inverse_kinematics(p)
    assert q.shape == (GRID.size, 3)
    assert np.all(np.sin(q[:, 2]) > 0)
    assert np.max(np.abs(fk(q) - p)) < 1e-12
    assert np.max(np.abs(fk(traj.q) - p)) < 1e-12
    np.testing.assert_allclose(elbow3r_forward_kinematics(q), fk(q), atol=1e-15)


def test_cartesian_derivatives_against_finite_differences() -> None:
    path = ReportPath()
    h = 1e-3  # truncation error ~ (w h)^2 / 6 ~ 2e-8 relative on the arc
    for k in range(4):
        exact = path.evaluate(INSIDE, order=4)[k + 1]

        def lower(t: np.ndarray, k: int = k) -> np.ndarray:
            return path.evaluate(t, order=4)[k]

        fd = central(lower, INSIDE, h)
        scale = np.max(np.abs(exact)) + 1e-300
        # rtol 1e-6 of the largest value; on the line the higher ones are exactly 0
        np.testing.assert_allclose(fd, exact, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_joint_derivatives_against_finite_differences(k: int) -> None:
    path = ReportPath()
    h = 1e-3

    def deriv(t: np.ndarray, j: int) -> np.ndarray:
        tr = elbow3r_joint_trajectory(path, t, order=4)
        return (tr.q, tr.dq, tr.ddq, tr.d3q, tr.d4q)[j]

    exact = deriv(INSIDE, k)
    fd = central(lambda t: deriv(t, k - 1), INSIDE, h)
    scale = np.max(np.abs(exact))
    assert scale > 1e-4  # the derivative is not trivially zero
    np.testing.assert_allclose(fd, exact, rtol=0, atol=2e-6 * scale)  # relative to the max


def test_joint_velocity_and_acceleration_match_pinocchio(traj: JointTrajectory) -> None:
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    fid = model.getFrameId("tool_tip")
    assert model.nq == 3 and model.nv == 3
    idx = np.arange(0, GRID.size, 149)
    p, v, a = ReportPath().evaluate(GRID[idx], order=2)
    for row, i in enumerate(idx):
        q, dq, ddq = traj.q[i], traj.dq[i], traj.ddq[i]
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[0:3]
        np.testing.assert_allclose(data.oMf[fid].translation, p[row], atol=1e-12)
        np.testing.assert_allclose(J @ dq, v[row], atol=1e-12)
        pin.forwardKinematics(model, data, q, dq, ddq)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(acc.linear, a[row], atol=1e-12)


def test_at_lookup(traj: JointTrajectory) -> None:
    q, dq, ddq, d3q, d4q = traj.at(12.345)
    np.testing.assert_array_equal(q, traj.q[12345])
    np.testing.assert_array_equal(d4q, traj.d4q[12345])
    np.testing.assert_array_equal(traj.at(0.0)[0], traj.q[0])
    np.testing.assert_array_equal(traj.at(30.0)[1], traj.dq[-1])
    np.testing.assert_array_equal(traj.at(1.0 + 5e-10)[0], traj.q[1000])
    for bad in (30.001, -0.001, 0.0105, math.nan):
        with pytest.raises(ParameterError) as err:
            traj.at(bad)
        assert err.value.name == "t"
    assert len(report_joint_trajectory(GRID[:5]).at(0.002)) == 3
    resampled = traj.sample([0.0105])
    np.testing.assert_allclose(fk(resampled.q[0]), ReportPath().evaluate(0.0105, 0)[0],
                               atol=1e-12)


def test_bad_inputs_name_the_value() -> None:
    with pytest.raises(ParameterError) as err:
        elbow3r_inverse_kinematics([0.0, 2.0, 0.5])
    assert err.value.name == "position" and err.value.value == (0.0, 2.0, 0.5)
    assert "unreachable" in str(err.value) and "2.0" in str(err.value)
    with pytest.raises(ParameterError) as err:  # too close to joint 2: |L2 - L3| = 0.1
        elbow3r_inverse_kinematics([[0.0, 0.5, 0.5], [0.05, 0.0, 0.5]])
    assert err.value.value == (0.05, 0.0, 0.5)
    with pytest.raises(ParameterError) as err:
        elbow3r_inverse_kinematics([0.0, 0.0, 0.8])
    assert err.value.value == (0.0, 0.0, 0.8) and "base axis" in str(err.value)
    for elbow in (0, 2, True):
        with pytest.raises(ParameterError) as err:
            elbow3r_inverse_kinematics([0.0, 0.5, 0.5], elbow=elbow)
        assert err.value.name == "elbow" and err.value.value is elbow
    with pytest.raises(ParameterError) as err:
        elbow3r_inverse_kinematics([0.0, math.nan, 0.5])
    assert err.value.name == "position" and "nan" in str(err.value)
    with pytest.raises(ParameterError) as err:
        ReportPath().evaluate([1.0, math.inf])
    assert err.value.name == "t" and "inf" in str(err.value)
    with pytest.raises(ParameterError) as err:
        ReportPath().evaluate(1.0, order=5)
    assert err.value.value == 5
    with pytest.raises(ParameterError) as err:
        report_joint_trajectory([1.0], order=1)
    assert err.value.name == "order"
    with pytest.raises(ParameterError) as err:  # the line would leave the workspace
        elbow3r_joint_trajectory(ReportPath(dy=-2.0), [20.0, 30.0])
    assert err.value.name == "position" and err.value.value[1] == pytest.approx(-1.5)
    with pytest.raises(ParameterError):
        ReportPath(t1=10.0, t2=5.0)


def test_singularity_refused_for_derivatives() -> None:
    # outstretched arm at t = 0: distance from joint 2 is exactly L2 + L3 = 0.9 m
    path = ReportPath(x0=0.6, y0=0.0, z0=0.5, r=0.3)
    q = elbow3r_inverse_kinematics(path.evaluate(0.0, order=0)[0])
    assert abs(q[2]) < 1e-7
    with pytest.raises(ParameterError) as err:
        elbow3r_joint_trajectory(path, [0.0, 1.0])
    assert err.value.value == 0.0


def test_read_only(traj: JointTrajectory) -> None:
    for name in ("t", "q", "dq", "ddq", "d3q", "d4q"):
        arr = getattr(traj, name)
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        traj.at(1.0)[0][0] = 1.0
    low = report_joint_trajectory(GRID[:3])
    assert low.d3q is None and low.d4q is None and low.order == 2
    with pytest.raises(AttributeError):
        low.q = np.zeros((3, 3))  # type: ignore[misc]
