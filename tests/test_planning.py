"""Tests of elasticjoint.trajectories (joint waypoints, Cartesian paths and inverse kinematics
on the Panda and the UR5), elasticjoint.simulation.gains, and the one-call study."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from matplotlib.figure import Figure

from elasticjoint import ParameterError, load_robot
from elasticjoint.errors import ModelError
from elasticjoint.experiments import motor_pd_gains, run_study
from elasticjoint.plotting import plot_study
from elasticjoint.simulation.control import ControlGains, MotorPDController
from elasticjoint.simulation.point_forces import PointForce
from elasticjoint.trajectories import (
    CartesianWaypointPath,
    PlannedTrajectory,
    WaypointSpline,
    cartesian_trajectory,
    inverse_kinematics,
    joint_limit_violations,
    joint_trajectory,
)

READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
UR5_HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def integration_defects(tr) -> tuple[float, float]:
    """How far ``q, dq, ddq`` on the grid are from being each other's integrals.

    ``q[k+1] - q[k] = h/2 (dq[k] + dq[k+1]) + h^2/12 (ddq[k] - ddq[k+1]) + O(h^5)`` (Hermite)
    and ``dq[k+1] - dq[k] = h/2 (ddq[k] + ddq[k+1]) + O(h^3)`` (trapezoid; O(h^2) times
    the jump where the jerk jumps). Returns the largest defect of each.
    """
    h = tr.period
    q, dq, ddq = tr.q, tr.dq, tr.ddq
    dpos = np.diff(q, axis=0) - h / 2 * (dq[1:] + dq[:-1]) - h**2 / 12 * (ddq[:-1] - ddq[1:])
    dvel = np.diff(dq, axis=0) - h / 2 * (ddq[1:] + ddq[:-1])
    return float(np.abs(dpos).max()), float(np.abs(dvel).max())


# ------------------------------------------------------------ joint space
@pytest.mark.parametrize("law", ["quintic", "septic"])
def test_joint_trajectory_rests_at_every_waypoint(law):
    W = np.array([[0.0, 0.0], [1.0, -0.5], [1.0, -0.5], [0.2, 0.3]])
    times = [0.5, 1.5, 2.0, 3.2]
    tr = joint_trajectory(W, times, period=1e-3, duration=3.5, law=law)
    assert isinstance(tr, PlannedTrajectory)
    assert tr.n == 2 and tr.order == 4 and tr.period == pytest.approx(1e-3) and tr.duration == pytest.approx(3.5)
    np.testing.assert_allclose(tr.t, np.arange(3501) * 1e-3)
    for w, t in zip(W, times, strict=True):
        q, dq, ddq, d3q, _ = tr.at(t)
        np.testing.assert_allclose(q, w, atol=1e-12)
        np.testing.assert_allclose(dq, 0.0, atol=1e-12)
        np.testing.assert_allclose(ddq, 0.0, atol=1e-12)
        if law == "septic":
            np.testing.assert_allclose(d3q, 0.0, atol=1e-9)
    np.testing.assert_array_equal(tr.q[tr.t < 0.5], np.zeros((500, 2)))  # rests before the first
    np.testing.assert_allclose(tr.q[-1], W[-1])  # and after the last
    # the derivatives are each other's
    dpos, dvel = integration_defects(tr)
    assert dpos < 1e-10 and dvel < 1e-6, (dpos, dvel)
    s = tr.sample(np.array([1.0, 1.0 + 1e-6, 1.0 - 1e-6]))
    for lo, hi in ((s.q, s.dq), (s.dq, s.ddq), (s.ddq, s.d3q), (s.d3q, s.d4q)):
        np.testing.assert_allclose((lo[1] - lo[2]) / 2e-6, hi[0], rtol=1e-5, atol=1e-6)
    # arrays are read-only
    with pytest.raises(ValueError, match="read-only"):
        tr.q[0, 0] = 1.0


def test_joint_trajectory_sample_is_exact_and_quintic_is_minimum_jerk():
    tr = joint_trajectory([[0.0], [1.0]], [0.0, 2.0], period=0.01)
    s = tr.sample([0.005, 1.0, 2.5])
    tau = 0.0025
    assert s.q[0, 0] == pytest.approx(10 * tau**3 - 15 * tau**4 + 6 * tau**5, rel=1e-12)
    assert s.dq[1, 0] == pytest.approx(1.875 / 2.0)  # peak velocity 15/8 * D / T
    assert s.q[2, 0] == 1.0 and s.dq[2, 0] == 0.0  # after the last waypoint: at rest
    np.testing.assert_array_equal(tr.sample(tr.t).q, tr.q)
    assert WaypointSpline([[0.0], [1.0]], [0.0, 2.0]).evaluate(1.0, 0)[0][0] == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"waypoints": [[0.0], [1.0]], "times": [0.0, 0.0]}, "strictly increasing"),
        ({"waypoints": [[0.0], [1.0]], "times": [0.0]}, "one per waypoint"),
        ({"waypoints": [[0.0], [np.nan]], "times": [0.0, 1.0]}, "finite"),
        ({"waypoints": [[0.0], [1.0]], "times": [-1.0, 1.0]}, "t = 0"),
        ({"waypoints": [[0.0], [1.0]], "times": [0.0, 1.0], "law": "cubic"}, "quintic"),
        ({"waypoints": [[0.0], [1.0]], "times": [0.0, 1.0], "period": 3e-4}, "whole number"),
    ],
)
def test_joint_trajectory_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        joint_trajectory(**kwargs)


def test_joint_trajectory_checks_the_robot(panda):
    with pytest.raises(ParameterError, match="7 joints"):
        joint_trajectory([[0.0] * 6, [0.1] * 6], [0.0, 1.0], robot=panda)
    beyond = READY.copy()
    beyond[3] = 0.5  # panda_joint4 must stay in [-3.07, -0.07]
    with pytest.raises(ParameterError, match="panda_joint4.*limits"):
        joint_trajectory([READY, beyond], [0.0, 1.0], robot=panda)
    tr = joint_trajectory([READY, READY], [0.0, 1.0], robot=panda)
    assert joint_limit_violations(panda, tr) == []


# ------------------------------------------------------ Cartesian and IK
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


# --------------------------------------------------------------- control
def test_motor_pd_gains(panda):
    g = motor_pd_gains(panda, READY, bandwidth=20.0)
    m = panda.motor_inertia + np.diag(panda.mass_matrix(READY))
    np.testing.assert_allclose(g.kp, 400.0 * m)
    np.testing.assert_allclose(g.kd, 40.0 * m)
    assert isinstance(g, ControlGains)
    with pytest.raises(ParameterError, match="K_D T / B"):
        motor_pd_gains(panda, READY, bandwidth=2000.0)


def test_full_feedforward_tracks_a_septic_trajectory(panda):
    # feedforward="full" (elastic inverse dynamics) on a frictionless Panda: the
    # desired q, dq, ddq, d3q are consistent, so it tracks to 2e-5 rad where the
    # gravity-only law of eq. 22 lags by 0.06 rad; with the plant's motor friction
    # (not in the feedforward) 0.009 rad against 0.07 rad
    target = READY + np.array([0.3, 0.2, -0.2, 0.3, 0.2, 0.2, -0.3])
    tr = joint_trajectory([READY, target], [0.2, 1.2], duration=1.5, law="septic", robot=panda)
    gains = motor_pd_gains(panda, READY)
    assert MotorPDController(panda, tr, gains, "full").tau_d.shape == (1501, 7)
    errors = {}
    for plant in ("friction", "frictionless"):
        robot = panda if plant == "friction" else panda.with_parameters(motor_friction=None, joint_damping=0.0)
        for ff in ("gravity", "full"):
            res = run_study(robot, tr, [], gains=gains, feedforward=ff).result
            errors[plant, ff] = float(np.abs(res.q - tr.q).max())
            assert np.abs(res.signals["sigma"]).max() < 0.01
    assert errors["frictionless", "full"] < 1e-4 and errors["frictionless", "gravity"] > 0.03, errors
    assert errors["friction", "full"] < 0.2 * errors["friction", "gravity"], errors


def test_full_feedforward_refuses_a_quintic(panda):
    tr = joint_trajectory([READY, READY + 0.1], [0.0, 0.5], law="quintic", robot=panda)
    with pytest.raises(ParameterError, match="septic"):
        run_study(panda, tr, [], feedforward="full")


def test_cartesian_trajectory_with_full_feedforward(panda, panda_cartesian):
    _, tr = panda_cartesian
    robot = panda.with_parameters(motor_friction=None, joint_damping=0.0)
    res = run_study(robot, tr, [], feedforward="full").result
    assert np.abs(res.q - tr.q).max() < 1e-4  # q, dq, ddq, d3q of the IK are consistent


# ------------------------------------------------------------------ study
def test_run_study_columns_metadata_and_plot(panda):
    tr = joint_trajectory([READY, READY + 0.2], [0.0, 0.6], duration=0.8, robot=panda)
    hit = PointForce("panda_hand", (0.0, 0.0, -20.0), 0.2, 0.4, label="H")
    run = run_study(panda, tr, [hit], threshold=2.0, name="unit", metadata={"note": "n"})
    res = run.result
    N = res.t.size
    for col in ("tip_x", "tip_d_z", "tip_v_y", "tip_vd_x", "contact_H_px", "contact_H_fz", "collision"):
        assert res.columns[col].shape == (N,), col
    assert res.columns["contact_H_fz"][(res.t > 0.2) & (res.t < 0.4)].min() == -20.0
    assert res.metadata == {"scenario": "unit", "title": "panda: unit", "note": "n"}
    assert run.name == "unit" and run.scenario.monitor.threshold == 2.0 and res.robot_name == "panda"
    params = run.summary()["parameters"]
    assert params["robot"] == "panda" and params["trajectory"]["kind"] == "joint waypoints"
    assert len(params["gains"]["kp"]) == 7 and params["contacts"][0]["link"] == "panda_hand"
    assert [c.label for c in run.contacts] == ["H"]
    assert run.phases == {} and run.summary()["contacts_detected_count"] == f"{int(run.contact('H').detected)}/1"
    fig = plot_study(run)
    assert isinstance(fig, Figure) and len(fig.axes) == 3


def test_run_study_works_on_the_3r_elbow():
    elbow = load_robot("elbow3r")
    q0 = np.array([np.pi / 2, -0.8230, 1.9823])
    tr = joint_trajectory([q0, q0 + [0.3, 0.2, -0.2]], [0.0, 1.0], duration=1.2)
    run = run_study(elbow, tr, [PointForce("link3", (0.0, 0.0, -15.0), 0.4, 0.7, offset=(0.2, 0, 0))])
    assert run.result.n == 3 and run.contacts[0].max_abs_external_power > 0.0


def test_run_study_refuses_a_grid_not_starting_at_zero(panda):
    tr = joint_trajectory([READY, READY], [0.0, 0.1])
    shifted = PlannedTrajectory(tr.t + 1.0, tr.q, tr.dq, tr.ddq)
    with pytest.raises(ParameterError, match="starting at 0"):
        run_study(panda, shifted, [])
