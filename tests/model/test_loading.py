"""Any serial arm from URDF: loading by name, from a URDF and from a sidecar; clear
errors; and on the 7-joint Panda the checks the 3R passes.

Numbers measured on the Panda of robots/panda.toml (example-robot-data URDF,
fingers locked), with gravity, the plant's own friction model in the monitor:

* free motion (tau_m = 0, motor_friction=None, joint_damping=0), plant step
  1e-4 s: max |E - E(0)| = 0.148 J over 3 s hanging from a ceiling (gravity +z
  in the base frame, swinging about the hanging equilibrium, kinetic energy up
  to 10 J), 0.053 J over 3 s without gravity, 0.163 J over 2 s for the
  floor-mounted arm falling from its ready pose (kinetic energy up to 72 J);
  halving the step divides each by 2.02, 1.98, 2.07. Over 3 s a window test
  cannot see a drift (the means of the first and the last second differ by
  0.020 J hanging, against a band of 0.112 J); over 12 s hanging, the energy's
  least-squares slope is 5.7e-3 J/s at 1e-4 s and 2.9e-3 J/s at 5e-5 s: the
  O(h) drift of the velocity-form step, which is not symplectic with M(q).
* under control (motor PD of eq. 22, gains of ``motor_pd_gains``), moving
  0.3-0.6 rad per joint in 1.7 s, no contact: max |sigma| = 3.7e-4 W over 3 s
  (the threshold is 2 W); tracking lag up to 0.069 rad, 0.002 rad 1 s after.
* a 34 N force on the forearm against its motion (peak external power 4.19 W)
  is detected 2 ms after it starts; |sigma| peaks at the true power (4.19 W).
"""

from __future__ import annotations

import re
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import elasticjoint as ej
from elasticjoint import ElasticRobot, ParameterError, State, load_robot, simulate
from elasticjoint.errors import ModelError, ScheduleError
from elasticjoint.experiments import run_study
from elasticjoint.experiments.evaluation import quiet_sigma
from elasticjoint.model.catalog import available_robots, describe_robot, example_robot_data_directory
from elasticjoint.simulation.point_forces import ContactSchedule, PointForce
from elasticjoint.trajectories import joint_trajectory

ROBOTS = Path(__file__).parents[2] / "robots"
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
ARMS = {"panda": 7, "ur5": 6, "xarm7": 7}


# ------------------------------------------------------------------ loading
@pytest.mark.parametrize("name", sorted(ARMS))
def test_catalogue_arms_load_by_name(name):
    robot = load_robot(name)
    d = describe_robot(name)
    assert robot.n == ARMS[name]
    assert robot.joint_names == d.arm_joints
    assert robot.sidecar_path == ROBOTS / f"{name}.toml"
    text = str(robot)
    for joint in robot.joint_names:
        assert joint in text
    assert str(robot.sidecar_path) in text


def test_locked_joints_are_stated():
    robot = load_robot("panda")
    assert robot.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    line = next(x for x in str(robot).splitlines() if "locked" in x)
    assert "panda_finger_joint1 = 0" in line and "panda_finger_joint2 = 0" in line
    assert "locked" not in str(load_robot("ur5"))


def test_unknown_robot_name_lists_the_available_robots():
    with pytest.raises(ModelError) as info:
        load_robot("kinova_gen3")
    msg = str(info.value)
    assert "'kinova_gen3'" in msg
    for name in available_robots():
        assert name in msg
    assert ".toml" in msg and ".urdf" in msg  # says a file is accepted too


def test_missing_robot_file_is_model_error(tmp_path):
    with pytest.raises(ModelError, match="nowhere.toml"):
        load_robot(tmp_path / "nowhere.toml")


def test_from_urdf_with_sidecar_equals_load_robot():
    d = describe_robot("panda")
    a = ElasticRobot.from_urdf(d.urdf_path, sidecar=ROBOTS / "panda.toml", package_dirs=d.package_dirs)
    b = load_robot("panda")
    assert a.joint_names == b.joint_names and a.tip_frame == b.tip_frame == "panda_hand_tcp"
    assert a.locked_joints == b.locked_joints  # [robot.locked] of the sidecar
    for attr in ("motor_inertia", "joint_stiffness", "joint_damping", "gravity_vector"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    assert repr(a.motor_friction) == repr(b.motor_friction)
    assert "CoulombViscousFriction" in repr(a.motor_friction)


def test_load_robot_from_a_sidecar_path():
    robot = load_robot(ROBOTS / "panda.toml")  # package:// urdf resolved through example-robot-data
    assert robot.n == 7 and robot.name == "panda"
    np.testing.assert_array_equal(robot.motor_inertia, load_robot("panda").motor_inertia)
    assert load_robot(str(ROBOTS / "ur5.toml")).n == 6  # a string path too


def _elbow_sidecar(tmp_path: Path, urdf: str, extra: str = "", name: str = "mine.toml") -> Path:
    text = f"""
    [robot]
    urdf = "{urdf}"
    tip_frame = "tool_tip"

    [joints.joint3]
    motor_inertia = 0.03
    stiffness = 2000.0
    viscous = 0.1

    [joints.joint1]
    motor_inertia = 0.01
    stiffness = 4000.0
    damping = 0.5
    viscous = 0.3

    [joints.joint2]
    motor_inertia = 0.02
    stiffness = 3000.0
    viscous = 0.2
    {extra}
    """
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_sidecar_parameters_are_read_by_joint_name(tmp_path):
    toml = _elbow_sidecar(tmp_path, str(ROBOTS / "elbow3r.urdf"))
    for robot in (load_robot(toml), ElasticRobot.from_urdf(ROBOTS / "elbow3r.urdf", sidecar=toml)):
        np.testing.assert_array_equal(robot.motor_inertia, [0.01, 0.02, 0.03])  # model order
        np.testing.assert_array_equal(robot.joint_stiffness, [4000.0, 3000.0, 2000.0])
        np.testing.assert_array_equal(robot.joint_damping, [0.5, 0.0, 0.0])
        np.testing.assert_array_equal(robot.motor_friction.coefficient, [0.3, 0.2, 0.1])
        assert robot.sidecar_path == toml.resolve()


def test_arguments_win_over_the_sidecar(tmp_path):
    toml = _elbow_sidecar(tmp_path, str(ROBOTS / "elbow3r.urdf"))
    robot = load_robot(toml, joint_stiffness=9000.0, motor_friction=None, gravity=(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(robot.joint_stiffness, [9000.0] * 3)
    np.testing.assert_array_equal(robot.motor_inertia, [0.01, 0.02, 0.03])  # still the file's
    assert robot.motor_friction.is_zero
    np.testing.assert_array_equal(robot.gravity_vector, [0.0, 0.0, 0.0])


def test_sidecar_beside_the_urdf_is_found(tmp_path):
    shutil.copy(ROBOTS / "elbow3r.urdf", tmp_path / "arm.urdf")
    _elbow_sidecar(tmp_path, "arm.urdf", name="arm.toml")
    for robot in (ElasticRobot.from_urdf(tmp_path / "arm.urdf"), load_robot(tmp_path / "arm.urdf")):
        np.testing.assert_array_equal(robot.joint_stiffness, [4000.0, 3000.0, 2000.0])
    # with the parameters given, the file beside it is not read (explicit beats implicit)
    robot = ElasticRobot.from_urdf(tmp_path / "arm.urdf", motor_inertia=0.1, joint_stiffness=100.0)
    assert robot.sidecar_path is None and robot.motor_friction.is_zero


def test_no_parameters_and_no_sidecar_is_parameter_error(tmp_path):
    shutil.copy(ROBOTS / "elbow3r.urdf", tmp_path / "bare.urdf")
    with pytest.raises(ParameterError) as info:
        ElasticRobot.from_urdf(tmp_path / "bare.urdf")
    msg = str(info.value)
    assert "motor_inertia" in msg and "joint_stiffness" in msg and "sidecar" in msg
    assert "bare.toml" in msg  # where it looked


def test_sidecar_naming_a_joint_the_urdf_lacks(tmp_path):
    extra = """
    [joints.elbow_roll]
    motor_inertia = 0.01
    stiffness = 1000.0
    """
    toml = _elbow_sidecar(tmp_path, str(ROBOTS / "elbow3r.urdf"), extra)
    for build in (lambda: load_robot(toml),
                  lambda: ElasticRobot.from_urdf(ROBOTS / "elbow3r.urdf", sidecar=toml)):
        with pytest.raises(ModelError) as info:
            build()
        msg = str(info.value)
        assert "'elbow_roll'" in msg and "not in the model" in msg
        assert "joint1, joint2, joint3" in msg  # the joints it has
        assert "elbow3r.urdf" in msg and "mine.toml" in msg  # both files named


def test_sidecar_naming_a_joint_the_panda_lacks(tmp_path):
    text = (ROBOTS / "panda.toml").read_text() + "\n[joints.panda_joint8]\nmotor_inertia = 0.1\nstiffness = 1e3\n"
    toml = tmp_path / "panda8.toml"
    toml.write_text(text)
    with pytest.raises(ModelError, match=r"'panda_joint8'.*not in the model"):
        load_robot(toml)


CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="wheel">
  <link name="base"/>
  <joint name="spinner" type="continuous">
    <parent link="base"/><child link="disc"/>
    <origin xyz="0 0 0.1"/><axis xyz="1 0 0"/>
  </joint>
  <link name="disc">
    <inertial>
      <origin xyz="0 0.2 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
</robot>
"""


def test_continuous_joint_is_refused_with_a_clear_error(tmp_path):
    path = tmp_path / "wheel.urdf"
    path.write_text(CONTINUOUS_URDF)
    with pytest.raises(ModelError) as info:
        ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=100.0)
    msg = str(info.value)
    assert "'spinner'" in msg and "continuous" in msg
    assert "continuous_joints='revolute'" in msg  # says what to do
    assert info.value.source == path


def test_continuous_joint_read_as_revolute_has_the_same_dynamics(tmp_path):
    path = tmp_path / "wheel.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=100.0, continuous_joints="revolute")
    assert robot.n == 1 and robot.model.nq == 1
    unbounded = pin.buildModelFromUrdf(str(path))  # nq = 2: (cos, sin)
    data = unbounded.createData()
    for a in (0.3, 2.0, 7.0):  # beyond 2 pi too: the angle is not wrapped
        q2 = np.array([np.cos(a), np.sin(a)])
        np.testing.assert_allclose(robot.gravity([a]), pin.computeGeneralizedGravity(unbounded, data, q2),
                                   atol=1e-12)
        np.testing.assert_allclose(robot.mass_matrix([a]), pin.crba(unbounded, data, q2), atol=1e-12)
    with pytest.raises(ParameterError, match="continuous_joints"):
        ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=100.0, continuous_joints="wrap")


def test_kinova_jaco_from_example_robot_data():
    # a Kinova arm: example-robot-data ships the Jaco 2 (6 joints, three of them continuous)
    urdf = example_robot_data_directory() / "kinova_description" / "robots" / "kinova.urdf"
    with pytest.raises(ModelError, match="j2s6s200_joint_1.*continuous"):
        ElasticRobot.from_urdf(urdf, motor_inertia=0.2, joint_stiffness=5e3)
    robot = ElasticRobot.from_urdf(urdf, motor_inertia=0.2, joint_stiffness=5e3, continuous_joints="revolute",
                                   tip_frame="j2s6s200_end_effector")
    assert robot.n == 6
    assert robot.joint_names == tuple(f"j2s6s200_joint_{i}" for i in range(1, 7))
    # the same dynamics as Pinocchio's own model of the file, with (cos, sin) for the continuous joints
    unbounded = pin.buildModelFromUrdf(str(urdf))
    data = unbounded.createData()
    for q in (np.array([0.0, 2.9, 1.3, -2.0, 1.4, 0.0]), np.array([7.0, 2.5, 1.0, -8.0, 1.2, 3.5])):
        q_full = np.concatenate([
            [np.cos(a), np.sin(a)] if unbounded.nqs[j] == 2 else [a]
            for j, a in zip(range(1, unbounded.njoints), q, strict=True)
        ])
        np.testing.assert_allclose(robot.gravity(q), pin.computeGeneralizedGravity(unbounded, data, q_full),
                                   rtol=0, atol=1e-10)
        M = robot.mass_matrix(q)
        np.testing.assert_allclose(M, pin.crba(unbounded, data, q_full), rtol=0, atol=1e-10)
        assert np.linalg.eigvalsh(M).min() > 0


# ----------------------------------------------------------- Panda: physics
def _free_state(robot: ElasticRobot, q0: np.ndarray) -> State:
    dq = np.array([0.5, 0.0, -0.5, 0.3, 0.0, 0.4, -0.6])
    deflection = np.array([0.01, -0.01, 0.02, 0.0, 0.01, -0.01, 0.005]) + robot.gravity(q0) / robot.joint_stiffness
    return State(q=q0, dq=dq, theta=q0 + deflection, dtheta=np.array([0.0, 0.3, 0.0, 0.0, 0.2, 0.0, 0.0]))


FREE_CASES = {
    # case: (gravity, start, duration [s], bound on max |E - E(0)| at h = 1e-4 [J], unused)
    "hanging": ((0.0, 0.0, 9.81), np.array([0.0, 0.3, 0.0, -0.4, 0.0, 0.5, 0.0]), 3.0, 0.2, True),
    "no-gravity": ((0.0, 0.0, 0.0), np.array([0.0, 0.3, 0.0, -0.4, 0.0, 0.5, 0.0]), 3.0, 0.07, True),
    "upright-fall": ((0.0, 0.0, -9.81), READY, 2.0, 0.2, False),
}


@pytest.fixture(scope="module")
def free_runs():
    runs = {}
    for case, (g, q0, duration, _, _) in FREE_CASES.items():
        robot = load_robot("panda", motor_friction=None, joint_damping=0.0, gravity=g)
        for h in (1e-4, 5e-5):
            runs[case, h] = simulate(robot, duration, _free_state(robot, q0), plant_step=h)
    return runs


def _deviation(E: np.ndarray) -> float:
    return float(np.max(np.abs(E - E[0])))


@pytest.mark.parametrize("case", sorted(FREE_CASES))
def test_panda_free_motion_energy_band(free_runs, case):
    res = free_runs[case, 1e-4]
    bound = FREE_CASES[case][3]
    assert np.all(np.isfinite(res.energy))
    assert _deviation(res.energy) <= bound, f"{case}: max |E - E(0)| = {_deviation(res.energy):.4g} J"
    # it really moves: energy flows between links, motors and springs
    assert np.ptp(res.q, axis=0).max() > 0.5


@pytest.mark.parametrize("case", sorted(FREE_CASES))
def test_panda_free_motion_energy_error_is_first_order(free_runs, case):
    ratio = _deviation(free_runs[case, 1e-4].energy) / _deviation(free_runs[case, 5e-5].energy)
    assert 1.7 <= ratio <= 2.3, f"{case}: halving the step divides the error by {ratio:.3f}"


def test_panda_free_motion_energy_drifts_at_the_rate_theory_predicts():
    # the velocity-form Euler step is not symplectic with M(q): its energy drifts at a rate O(h); the
    # momentum-form step has no secular drift. Rates: least-squares slope of E(t) over 12 s, hanging
    # (measured 5.7e-3 J/s at 1e-4 s, 2.9e-3 J/s at 5e-5 s; the symplectic step 2.1e-3 J/s, a band
    # that averages out: 8e-3 J/s over 6 s)
    g, q0, _, _, _ = FREE_CASES["hanging"]
    robot = load_robot("panda", motor_friction=None, joint_damping=0.0, gravity=g)
    state = _free_state(robot, q0)

    def rate(h: float, integrator: str) -> float:
        res = simulate(robot, 12.0, state, plant_step=h, integrator=integrator)
        return float(np.polyfit(res.t, res.energy, 1)[0])

    coarse, fine = rate(1e-4, "euler"), rate(5e-5, "euler")
    assert coarse > 0.0 and 1.6 <= coarse / fine <= 2.4, (coarse, fine)
    assert abs(rate(1e-4, "symplectic")) < 0.5 * coarse


# ------------------------------------------------ Panda: control and monitor
@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def panda_move(panda):
    """1.7 s move of 0.3-0.6 rad per joint from the ready pose, then 1 s at rest."""
    target = READY + np.array([0.6, 0.3, -0.3, 0.4, 0.3, 0.3, -0.4])
    return joint_trajectory([READY, READY, target, target], [0.0, 0.3, 2.0, 3.0], robot=panda)


def test_quiet_sigma_while_the_panda_moves(panda, panda_move):
    run = run_study(panda, panda_move, [])
    res = run.result
    sigma = np.abs(res.signals["sigma"])
    assert sigma.max() < 0.01, f"max |sigma| = {sigma.max():.3g} W with no contact"
    assert run.events == {"sigma": []}
    # the PD of eq. 22 drives all 7 joints: it moves, lags, and settles
    assert np.ptp(res.q, axis=0).min() > 0.25
    assert np.abs(res.q - panda_move.q).max() < 0.1  # lag of the gravity-only feedforward [rad]
    assert np.abs(res.q[-1] - panda_move.q[-1]).max() < 5e-3
    assert np.abs(res.dq[-1]).max() < 0.02


def test_contact_on_a_moving_panda_link_is_detected(panda, panda_move):
    # forearm velocity at t = 1.15 s is about (0.11, 0.01, 0.06) m/s: push against it
    hit = PointForce("panda_link5", (-30.0, 0.0, -15.0), 0.9, 1.4, offset=(0.0, 0.0, -0.1), label="forearm")
    run = run_study(panda, panda_move, [hit])
    res = run.result
    (d,) = run.contacts
    assert d.label == "forearm" and d.detected
    assert d.detection_delay <= 0.005, d
    assert d.max_abs_external_power > 3.0
    assert d.max_abs_sigma == pytest.approx(d.max_abs_external_power, rel=0.02)
    assert all(e.start > hit.start for e in run.events["sigma"])  # nothing before the hit
    assert quiet_sigma(res, [hit]) < 0.2
    assert np.abs(res.tau_ext[(res.t > 0.9) & (res.t < 1.4)]).max() > 1.0


def test_contact_schedule_binds_to_panda_links(panda):
    links = [f"panda_link{i}" for i in range(1, 8)] + ["panda_hand", "panda_hand_tcp"]
    schedule = ContactSchedule([PointForce(name, (1.0, 0.0, 0.0), 0.0, 1.0) for name in links])
    bound = schedule.bind(panda)
    q = READY
    tau = bound(0.5, q)
    expected = sum(panda.point_jacobian(q, name).T @ np.array([1.0, 0.0, 0.0]) for name in links)
    np.testing.assert_allclose(tau, expected, atol=1e-12)
    with pytest.raises(ScheduleError) as info:
        ContactSchedule([PointForce("panda_link9", (1.0, 0.0, 0.0), 0.0, 1.0)]).bind(panda)
    assert "panda_link9" in str(info.value) and re.search(r"panda_link5", str(info.value))


def test_package_exports_load_the_report_robot():
    """The top-level load_robot and ElasticRobot.from_urdf build the report's robot (Table 1)."""
    robot = ej.load_robot("elbow3r")
    assert isinstance(robot, ElasticRobot) and robot.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_array_equal(robot.motor_inertia, [0.45, 0.3037, 0.1199])
    np.testing.assert_array_equal(robot.joint_stiffness, [9000.0] * 3)
    same = ej.ElasticRobot.from_urdf(ROBOTS / "elbow3r.urdf")  # the sidecar beside it
    q = np.array([np.pi / 2, -0.8230, 1.9823])
    np.testing.assert_array_equal(same.mass_matrix(q), robot.mass_matrix(q))
    # the tool tip of Table 1's lengths: the start point of eq. 15, (0, 0.5, 0.5) m
    np.testing.assert_allclose(robot.point_position(q), [0.0, 0.5, 0.5], atol=2e-4)
