"""Tests of elasticjoint.simulation.control: the motor PD law of eq. 22 and its full-feedforward option.

theta_d = q_d + K_J^-1 g(q_d), tau_d = g(q_d); tau_m = tau_d + K_P (theta_d - theta) - K_D theta_dot,
held constant over each control period; feedforward="full" uses the elastic-joint
inverse dynamics and must track the path at least as well.
"""

from __future__ import annotations

import numpy as np
import pytest
from _runs import Q_START, ideal_robot, ideal_run
from elasticjoint.trajectories.report import elbow3r_forward_kinematics

from elasticjoint import Measurement, ParameterError, simulate
from elasticjoint.experiments import SCENARIOS, run_scenario
from elasticjoint.simulation.control import ControlGains, MotorPDController
from elasticjoint.simulation.integrator import SemiImplicitEuler
from elasticjoint.trajectories import report_joint_trajectory

PERIOD = 1e-3


def grid(duration: float) -> np.ndarray:
    return np.arange(int(round(duration / PERIOD)) + 1) * PERIOD


@pytest.fixture(scope="module")
def short_traj():
    return report_joint_trajectory(grid(0.5))


def meas(t, q, theta, dq=None, dtheta=None):
    z = np.zeros(3)
    q, theta = np.asarray(q, float), np.asarray(theta, float)
    return Measurement(t, q, z if dq is None else dq, theta, z if dtheta is None else dtheta, 9000.0 * (theta - q))


def tip_error(q, q_d, t, lo=0.5, hi=3.0):
    e = np.linalg.norm(elbow3r_forward_kinematics(q) - elbow3r_forward_kinematics(q_d), axis=1)
    m = (t >= lo) & (t <= hi)
    return float(e[m].max()), float(np.sqrt(np.mean(e[m] ** 2)))


def test_desired_motor_position_is_q_d_plus_K_inverse_g(short_traj):
    robot = ideal_robot()
    ctrl = MotorPDController(robot, short_traj)
    for k in (0, 137, 500):
        g = robot.gravity(short_traj.q[k])
        np.testing.assert_allclose(ctrl.tau_d[k], g, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ctrl.theta_d[k], short_traj.q[k] + g / 9000.0, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(ctrl.dtheta_d, np.zeros_like(ctrl.dtheta_d))
    assert not ctrl.theta_d.flags.writeable


def test_torque_at_rest_in_equilibrium_is_gravity(short_traj):
    """Started at the exact static equilibrium theta0 = q0 + K_J^-1 g(q0): theta = theta_d at
    t = 0, so tau_m(0) = g(q0) exactly and there is no start-up transient."""
    robot = ideal_robot()
    q0 = short_traj.q[0]
    np.testing.assert_allclose(q0, Q_START, atol=1e-4)  # PARAMETERS.md
    x0 = robot.equilibrium_state(q0)
    ctrl = MotorPDController(robot, short_traj)
    np.testing.assert_allclose(x0.theta, ctrl.theta_d[0], rtol=0, atol=1e-15)
    m = Measurement(0.0, x0.q, x0.dq, x0.theta, x0.dtheta, robot.joint_torque(x0.q, x0.theta))
    np.testing.assert_allclose(ctrl(0.0, m), robot.gravity(q0), rtol=1e-12, atol=1e-12)
    # and in the ideal run's log
    result = ideal_run().result
    np.testing.assert_allclose(result.tau_m[0], robot.gravity(q0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.tau_m[0], [0.0, 37.278, 3.924], atol=1e-3)


def test_law_is_eq22(short_traj):
    robot = ideal_robot()
    kp, kd = np.array([150.0, 120.0, 90.0]), np.array([50.0, 40.0, 30.0])
    ctrl = MotorPDController(robot, short_traj, ControlGains(kp, kd))
    k = 321
    t = float(short_traj.t[k])
    theta = ctrl.theta_d[k] + np.array([0.01, -0.02, 0.005])
    dtheta = np.array([0.3, -0.1, 0.2])
    got = ctrl(t, meas(t, short_traj.q[k], theta, dtheta=dtheta))
    want = robot.gravity(short_traj.q[k]) + kp * (ctrl.theta_d[k] - theta) - kd * dtheta
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # the link measurements do not enter the law
    other = ctrl(t, meas(t, short_traj.q[k] + 0.1, theta, dq=np.ones(3), dtheta=dtheta))
    np.testing.assert_array_equal(got, other)


class Counting:
    """Wraps a controller, keeping the times it was called at and what it returned."""

    def __init__(self, inner):
        self.inner = inner
        self.times: list[float] = []
        self.outputs: list[np.ndarray] = []

    def __call__(self, t, measurement):
        self.times.append(t)
        out = self.inner(t, measurement)
        self.outputs.append(np.array(out))
        return out


def test_controller_runs_at_the_control_rate_with_zero_order_hold():
    """Over 0.2 s at 1 kHz the controller is called exactly 201 times, at t = k T_c, its
    output is the logged tau_m, and the plant sees it held over the 10 plant steps of
    each period (stepping the integrator by hand with the logged torques reproduces the
    logged states)."""
    robot = ideal_robot()
    duration = 0.2
    traj = report_joint_trajectory(grid(duration))
    ctrl = Counting(MotorPDController(robot, traj))
    x0 = robot.equilibrium_state(traj.q[0])
    res = simulate(robot, duration, x0, controller=ctrl, plant_step=1e-4, control_period=PERIOD)
    N = res.t.size
    assert N == 201 and len(ctrl.times) == N
    np.testing.assert_allclose(ctrl.times, np.arange(N) * PERIOD, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.array(ctrl.outputs), res.tau_m)
    assert np.ptp(res.tau_m[:, 1]) > 0.1  # the torque does change from period to period
    integ = SemiImplicitEuler(robot, 1e-4)
    integ.set_state(x0)
    for k in range(N - 1):
        for _ in range(10):
            integ.step(res.tau_m[k])
        np.testing.assert_allclose(integ.q, res.q[k + 1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(integ.theta, res.theta[k + 1], rtol=0, atol=1e-12)


def test_report_law_lags_on_the_arc():
    """The report's law (no velocity feedforward) lags the arc by about K_D/K_P times the tip
    speed, 50/150 * 0.3 * pi/9 m/s = 35 mm: measured max 33.8 mm over 0.5-3 s."""
    run = ideal_run()
    res = run.result
    traj = report_joint_trajectory(res.t[res.t <= 3.0])
    n = traj.t.size
    worst, rms = tip_error(res.q[:n], traj.q, res.t[:n])
    assert 0.025 < worst < 0.045 and 0.025 < rms < 0.04
    # the scenario's tool-tip columns agree with the forward kinematics
    cols = res.columns
    tip = np.column_stack([cols["tip_x"], cols["tip_y"], cols["tip_z"]])[:n]
    np.testing.assert_allclose(tip, elbow3r_forward_kinematics(res.q[:n]), atol=1e-12)


def test_full_feedforward_tracks_better_than_the_report_law():
    """feedforward="full" (elastic-joint inverse dynamics, theta_d' and tau_d = B theta_d'' +
    tau_Jd) over the arc: tool-tip error max 0.94 mm, rms 0.21 mm over 0.5-3 s, against
    33.8 mm and 31.6 mm for eq. 22."""
    robot = ideal_robot()
    duration = 3.0
    traj = report_joint_trajectory(grid(duration), order=3)
    ctrl = MotorPDController(robot, traj, feedforward="full")
    assert np.any(ctrl.dtheta_d != 0.0)
    res = simulate(robot, duration, robot.equilibrium_state(traj.q[0]), controller=ctrl)
    full_worst, full_rms = tip_error(res.q, traj.q, res.t)
    ideal = ideal_run().result
    n = res.t.size
    grav_worst, grav_rms = tip_error(ideal.q[:n], traj.q, ideal.t[:n])
    assert full_worst <= grav_worst and full_rms <= grav_rms
    assert full_worst < 2e-3 and full_rms < 5e-4


def test_full_feedforward_scenario_runs():
    """A scenario with feedforward="full" (a documented Scenario option) runs and tracks the
    arc at least as well as the report's law."""
    s = SCENARIOS["ideal"].with_(duration=3.0, feedforward="full")
    run = run_scenario(s)
    res = run.result
    traj = report_joint_trajectory(res.t)
    full_worst, _ = tip_error(res.q, traj.q, res.t)
    ideal = ideal_run().result
    grav_worst, _ = tip_error(ideal.q[: res.t.size], traj.q, res.t)
    assert full_worst <= grav_worst
    assert full_worst < 2e-3


@pytest.mark.parametrize(
    "gains",
    [
        ControlGains(kp=0.0),
        ControlGains(kp=-150.0),
        ControlGains(kd=0.0),
        ControlGains(kd=-1.0),
        ControlGains(kp=float("nan")),
        ControlGains(kd=float("inf")),
        ControlGains(kp=[150.0, 150.0]),
        ControlGains(kd=[50.0, 50.0, 50.0, 50.0]),
        ControlGains(kp=[150.0, 0.0, 150.0]),
    ],
)
def test_bad_gains_raise_parameter_error(short_traj, gains):
    with pytest.raises(ParameterError) as info:
        MotorPDController(ideal_robot(), short_traj, gains)
    assert info.value.name in ("kp", "kd")


def test_gains_accept_scalars_and_per_joint_values():
    kp, kd = ControlGains(150.0, [50.0, 40.0, 30.0]).arrays(3)
    np.testing.assert_array_equal(kp, [150.0, 150.0, 150.0])
    np.testing.assert_array_equal(kd, [50.0, 40.0, 30.0])


def test_bad_feedforward_and_off_grid_time_are_refused(short_traj):
    robot = ideal_robot()
    with pytest.raises(ParameterError):
        MotorPDController(robot, short_traj, feedforward="inverse")
    with pytest.raises(ParameterError):  # "full" needs the third derivative
        MotorPDController(robot, short_traj, feedforward="full")
    ctrl = MotorPDController(robot, short_traj)
    m = meas(0.0, short_traj.q[0], ctrl.theta_d[0])
    for t in (0.0005, -0.001, 0.501):
        with pytest.raises(ParameterError):
            ctrl(t, m)
    ctrl(0.5, m)  # the last grid point is fine


def test_full_feedforward_has_no_spikes_at_the_paths_velocity_jumps():
    """The report's path jumps in velocity at 10 and 20 s: the motor feedforward must stay bounded there.

    The elastic-joint feedforward differs from the gravity law by the inertial terms,
    at most ~0.19 Nm on this slow path (measured); a difference quotient across a
    velocity jump would give thousands of Nm.
    """
    import elasticjoint as ej
    from elasticjoint.simulation.control import MotorPDController
    from elasticjoint.trajectories import report_joint_trajectory

    robot = ej.load_robot("elbow3r")
    traj = report_joint_trajectory(np.arange(30001) * 1e-3, order=3)
    full = MotorPDController(robot, traj, feedforward="full")
    gravity = MotorPDController(robot, traj)
    gap = np.abs(full.tau_d - gravity.tau_d).max(axis=1)
    assert gap.max() < 0.5
    for k in (10000, 20000, 30000):
        assert gap[k] < 0.5
