"""Tests of elasticjoint.trajectories.cartesian: tool-tip waypoint paths and inverse kinematics on the Panda and the UR5."""


from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _runs import READY, UR5_HOME, integration_defects

from elasticjoint import ParameterError
from elasticjoint.errors import ModelError
from elasticjoint.experiments import run_study
from elasticjoint.trajectories import (
    CartesianWaypointPath,
    cartesian_trajectory,
    inverse_kinematics,
    joint_limit_violations,
)


def test_cartesian_waypoint_path():
    path = CartesianWaypointPath.relative([1.0, 2.0, 3.0], [[0, 0, 0], [0.3, 0, -0.4]], [0.0, 2.0])
    p, v, a = path.evaluate(np.array([0.0, 1.0, 2.0, 3.0]), 2)
    np.testing.assert_allclose(p[[0, 2, 3]], [[1, 2, 3], [1.3, 2, 2.6], [1.3, 2, 2.6]])
    np.testing.assert_allclose(np.linalg.norm(v[1]), 1.875 * 0.5 / 2.0)  # 15/8 * 0.5 m / 2 s
    np.testing.assert_allclose(v[[0, 2, 3]], 0.0, atol=1e-15)
    np.testing.assert_allclose(a[1], 0.0, atol=1e-12)  # mid-segment: peak speed
    with pytest.raises(ParameterError):
        CartesianWaypointPath([[0.0, 0.0], [1.0, 1.0]], [0.0, 1.0])


def test_inverse_kinematics_on_the_panda(panda):
    start = panda.point_position(READY)
    target = start + np.array([0.1, -0.15, 0.05])
    q = inverse_kinematics(panda, target, READY)
    np.testing.assert_allclose(panda.point_position(q), target, atol=1e-9)
    # redundancy: the solution is the one closest to the posture (q - posture in J's row space)
    J = panda.point_jacobian(q)
    null = np.eye(7) - np.linalg.pinv(J) @ J
    assert np.linalg.norm(null @ (q - READY)) < 1e-7
    # a point on another frame, with an offset
    q5 = inverse_kinematics(panda, start + [0.0, 0.05, 0.0], READY, frame="panda_link5",
                            offset=(0.0, 0.0, -0.1))
    assert np.linalg.norm(panda.point_position(q5, "panda_link5", (0.0, 0.0, -0.1)) - start - [0, 0.05, 0]) < 1e-8
    with pytest.raises(ParameterError, match="did not converge"):
        inverse_kinematics(panda, [3.0, 0.0, 0.5], READY)  # 3 m away: out of reach
    with pytest.raises(ModelError, match="panda_link9"):
        inverse_kinematics(panda, target, READY, frame="panda_link9")


@pytest.fixture(scope="module")
def panda_cartesian(panda):
    start = panda.point_position(READY)
    path = CartesianWaypointPath.relative(
        start, [[0, 0, 0], [0, 0, 0], [0.0, 0.2, 0.1], [0.15, 0.2, -0.1]], [0.0, 0.2, 1.4, 2.6]
    )
    return path, cartesian_trajectory(panda, path, READY, duration=3.0)


def test_cartesian_trajectory_follows_the_path(panda, panda_cartesian):
    path, tr = panda_cartesian
    assert tr.n == 7 and tr.order == 4 and tr.t.size == 3001
    assert tr.info["tip_error_max"] < 1e-6
    p, v, a = path.evaluate(tr.t, 2)
    model, data = panda.model, panda.model.createData()
    fid = panda.frame_id("panda_hand_tcp")
    for k in range(0, tr.t.size, 97):
        pin.forwardKinematics(model, data, tr.q[k], tr.dq[k], tr.ddq[k])
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(data.oMf[fid].translation, p[k], atol=1e-6)
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        np.testing.assert_allclose(vel, v[k], atol=1e-6)  # J dq = v
        np.testing.assert_allclose(acc, a[k], atol=1e-4)  # J ddq + dJ dq = a
    # q, dq, ddq are each other's derivatives (RK4 on the grid)
    dpos, dvel = integration_defects(tr)
    assert dpos < 1e-9 and dvel < 1e-5, (dpos, dvel)
    # the null-space posture term keeps the arm near the ready pose
    assert np.abs(tr.q - READY).max() < 1.0
    assert joint_limit_violations(panda, tr) == []


def test_cartesian_trajectory_sample_interpolates_smoothly(panda_cartesian):
    _, tr = panda_cartesian
    k = 1400  # a waypoint: the jerk jumps there, the interpolated d3q must not
    t = tr.t[k]
    s = tr.sample([t - 1e-8, t, t + 1e-8, 0.7005])
    np.testing.assert_allclose(s.q[1], tr.q[k], atol=1e-15)
    np.testing.assert_allclose(s.ddq[1], tr.ddq[k], atol=1e-12)
    assert np.abs(s.d3q[2] - s.d3q[0]).max() < 1e-3  # continuous (d4q ~ 1e4 there)
    mid = 0.5 * (tr.q[700] + tr.q[701])
    np.testing.assert_allclose(s.q[3], mid, atol=1e-6)
    assert s.order == 4 and s.q.shape == (4, 7)


def test_cartesian_trajectory_on_the_ur5(ur5):
    start = ur5.point_position(UR5_HOME)
    path = CartesianWaypointPath.relative(start, [[0, 0, 0], [-0.1, 0.2, 0.05]], [0.0, 1.0])
    tr = cartesian_trajectory(ur5, path, UR5_HOME, duration=1.2)
    assert tr.n == 6 and tr.info["tip_error_max"] < 1e-6
    np.testing.assert_allclose(ur5.point_position(tr.q[-1]), start + [-0.1, 0.2, 0.05], atol=1e-6)


def test_cartesian_trajectory_needs_a_duration(panda):
    class Still:
        def evaluate(self, t, order=2):
            t = np.atleast_1d(t)
            return tuple(np.tile([0.3, 0.0, 0.5], (t.size, 1)) * (k == 0) for k in range(order + 1))

    with pytest.raises(ParameterError, match="duration"):
        cartesian_trajectory(panda, Still(), READY)
    tr = cartesian_trajectory(panda, Still(), READY, duration=0.01)  # any CartesianPath works
    np.testing.assert_allclose(panda.point_position(tr.q[-1]), [0.3, 0.0, 0.5], atol=1e-9)


def test_cartesian_trajectory_with_full_feedforward(panda, panda_cartesian):
    _, tr = panda_cartesian
    robot = panda.with_parameters(motor_friction=None, joint_damping=0.0)
    res = run_study(robot, tr, [], feedforward="full").result
    assert np.abs(res.q - tr.q).max() < 1e-4  # q, dq, ddq, d3q of the IK are consistent
