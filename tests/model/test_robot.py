"""Tests of elasticjoint.model.robot: the 3R elbow against closed forms derived by hand.

The closed forms below do not use Pinocchio. The elbow (report Table 1,
PARAMETERS.md): joint 1 about the vertical z axis, joints 2 and 3 about
horizontal axes with positive angles lifting the arm; links are uniform solid
cylinders with the centre of mass at mid length, link 1 along z, links 2 and 3
along their local x axis.

Derivation of M(q). In the frame turned by q1 about z the arm lies in a
vertical plane. Link i (i = 2, 3) points along (cos a_i, 0, sin a_i) with
a_2 = q2, a_3 = q2 + q3; its angular velocity in its own axes is
dq1 (sin a_i, 0, cos a_i) + (dq2 [+ dq3]) (0, -1, 0), so its rotational energy is
0.5 [(Ia_i sin^2 a_i + It_i cos^2 a_i) dq1^2 + It_i (sum of its pitch rates)^2]
with Ia = m r^2 / 2 (axial) and It = m (3 r^2 + L^2) / 12 (transverse). The
centre of mass of link 2 is at horizontal radius dc2 c2, that of link 3 at
L2 c2 + dc3 c23; the yaw rate moves them perpendicular to the arm's plane, the
pitch rates inside it. Collecting terms:

    M11 = Ia1 + (Ia2 s2^2 + It2 c2^2) + m2 dc2^2 c2^2
              + (Ia3 s23^2 + It3 c23^2) + m3 (L2 c2 + dc3 c23)^2
    M12 = M13 = 0
    M22 = It2 + m2 dc2^2 + It3 + m3 (L2^2 + dc3^2 + 2 L2 dc3 c3)
    M23 = It3 + m3 (dc3^2 + L2 dc3 c3)
    M33 = It3 + m3 dc3^2

and U_g = g0 [m1 L1 / 2 + m2 (L1 + dc2 s2) + m3 (L1 + L2 s2 + dc3 s23)].
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import elasticjoint
from elasticjoint import ElasticJointError, ElasticRobot, ParameterError, State, simulate
from elasticjoint.errors import ModelError

# ---------------------------------------------------------------- closed forms
G0 = 9.81
L1, L2, L3 = 0.5, 0.5, 0.4
M1, M2, M3 = 15.0, 10.0, 5.0
R1, R2, R3 = 0.2, 0.1, 0.1
DC2, DC3 = L2 / 2, L3 / 2
IA1 = 0.5 * M1 * R1**2  # link 1 about its (vertical) axis
IA2, IA3 = 0.5 * M2 * R2**2, 0.5 * M3 * R3**2
IT2 = M2 * (3 * R2**2 + L2**2) / 12
IT3 = M3 * (3 * R3**2 + L3**2) / 12
B = np.array([0.45, 0.3037, 0.1199])
K = 9000.0
N_RANDOM = 20


def cf_tip(q: np.ndarray) -> np.ndarray:
    q1, q2, q3 = q
    r = L2 * math.cos(q2) + L3 * math.cos(q2 + q3)
    return np.array(
        [math.cos(q1) * r, math.sin(q1) * r, L1 + L2 * math.sin(q2) + L3 * math.sin(q2 + q3)]
    )


def cf_tip_jacobian(q: np.ndarray) -> np.ndarray:
    q1, q2, q3 = q
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
    r = L2 * c2 + L3 * c23
    return np.array(
        [
            [-s1 * r, c1 * (-L2 * s2 - L3 * s23), c1 * (-L3 * s23)],
            [c1 * r, s1 * (-L2 * s2 - L3 * s23), s1 * (-L3 * s23)],
            [0.0, L2 * c2 + L3 * c23, L3 * c23],
        ]
    )


def cf_mass_matrix(q: np.ndarray) -> np.ndarray:
    _, q2, q3 = q
    c2, s2 = math.cos(q2), math.sin(q2)
    c3 = math.cos(q3)
    c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
    m11 = (
        IA1
        + IA2 * s2**2
        + IT2 * c2**2
        + M2 * (DC2 * c2) ** 2
        + IA3 * s23**2
        + IT3 * c23**2
        + M3 * (L2 * c2 + DC3 * c23) ** 2
    )
    m22 = IT2 + M2 * DC2**2 + IT3 + M3 * (L2**2 + DC3**2 + 2 * L2 * DC3 * c3)
    m23 = IT3 + M3 * (DC3**2 + L2 * DC3 * c3)
    m33 = IT3 + M3 * DC3**2
    return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])


def cf_gravity(q: np.ndarray) -> np.ndarray:
    _, q2, q3 = q
    c2, c23 = math.cos(q2), math.cos(q2 + q3)
    return np.array(
        [0.0, G0 * (M2 * DC2 + M3 * L2) * c2 + G0 * M3 * DC3 * c23, G0 * M3 * DC3 * c23]
    )


def cf_gravity_potential(q: np.ndarray) -> float:
    _, q2, q3 = q
    s2, s23 = math.sin(q2), math.sin(q2 + q3)
    return G0 * (M1 * L1 / 2 + M2 * (L1 + DC2 * s2) + M3 * (L1 + L2 * s2 + DC3 * s23))


def cf_coriolis_vector(q: np.ndarray, dq: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """C(q, dq) dq = dM/dt dq - 0.5 d/dq (dq^T M dq), by central differences of cf_mass_matrix."""
    dM = (cf_mass_matrix(q + eps * dq) - cf_mass_matrix(q - eps * dq)) / (2 * eps)
    grad = np.empty(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = eps
        grad[i] = 0.5 * dq @ (cf_mass_matrix(q + e) - cf_mass_matrix(q - e)) @ dq / (2 * eps)
    return dM @ dq - grad


def random_q(rng: np.random.Generator, count: int = N_RANDOM) -> np.ndarray:
    return rng.uniform(-math.pi, math.pi, size=(count, 3))


# ------------------------------------------------------------------ the URDF
def test_yourdfpy_loads_elbow3r(robots_dir: Path):
    urdf = yourdfpy.URDF.load(str(robots_dir / "elbow3r.urdf"))
    assert list(urdf.actuated_joint_names) == ["joint1", "joint2", "joint3"]
    assert "tool_tip" in urdf.link_map
    assert urdf.link_map["link1"].inertial.mass == pytest.approx(15.0)
    assert urdf.link_map["link2"].inertial.mass == pytest.approx(10.0)
    assert urdf.link_map["link3"].inertial.mass == pytest.approx(5.0)


def test_robot_dimensions_and_names(elbow: ElasticRobot):
    assert elbow.n == 3
    assert elbow.joint_names == ("joint1", "joint2", "joint3")
    assert elbow.tip_frame == "tool_tip"
    np.testing.assert_array_equal(elbow.motor_inertia, B)
    np.testing.assert_array_equal(elbow.joint_stiffness, [K, K, K])
    np.testing.assert_array_equal(elbow.joint_damping, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(elbow.gravity_vector, [0.0, 0.0, -9.81])
    # parameters are read-only
    with pytest.raises(ValueError, match="read-only"):
        elbow.motor_inertia[0] = 1.0


def test_load_robot_elbow3r():
    robot = elasticjoint.load_robot("elbow3r")
    np.testing.assert_allclose(robot.motor_inertia, [0.45, 0.3037, 0.1199], rtol=0, atol=0)
    np.testing.assert_allclose(robot.joint_stiffness, [9000.0] * 3, rtol=0, atol=0)
    np.testing.assert_allclose(robot.motor_friction.coefficient, [0.8] * 3, rtol=0, atol=0)
    np.testing.assert_allclose(robot.gravity_vector, [0.0, 0.0, -9.81], rtol=0, atol=0)
    text = str(robot)
    for name in ("joint1", "joint2", "joint3"):
        assert name in text


# ------------------------------------------------------- rigid-body closed forms
def test_mass_matrix_closed_form(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        np.testing.assert_allclose(elbow.mass_matrix(q), cf_mass_matrix(q), rtol=0, atol=1e-9)


def test_mass_matrix_link1_axial_inertia_at_vertical_arm(elbow: ElasticRobot):
    # arm straight up: only link 1's and links 2, 3 axial inertias turn about z
    q = np.array([0.3, math.pi / 2, 0.0])
    assert elbow.mass_matrix(q)[0, 0] == pytest.approx(0.3 + 0.05 + 0.025, abs=1e-9)


def test_gravity_closed_form(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        np.testing.assert_allclose(elbow.gravity(q), cf_gravity(q), rtol=0, atol=1e-9)


def test_tool_tip_position_closed_form(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        np.testing.assert_allclose(elbow.point_position(q), cf_tip(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            elbow.point_position(q, "tool_tip"), cf_tip(q), rtol=0, atol=1e-9
        )
        # the same point as link3 at 0.4 m along the link
        np.testing.assert_allclose(
            elbow.point_position(q, "link3", (0.4, 0.0, 0.0)), cf_tip(q), rtol=0, atol=1e-9
        )


def test_tool_tip_start_point_of_the_report(elbow: ElasticRobot):
    # PARAMETERS.md: q0 = (pi/2, -0.8230, 1.9823) puts the tip at (0, 0.5, 0.5)
    q0 = np.array([math.pi / 2, -0.8230, 1.9823])
    np.testing.assert_allclose(elbow.point_position(q0), [0.0, 0.5, 0.5], atol=1e-4)


def test_tool_tip_jacobian_closed_form(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        np.testing.assert_allclose(elbow.point_jacobian(q), cf_tip_jacobian(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            elbow.point_jacobian(q, "tool_tip"), cf_tip_jacobian(q), rtol=0, atol=1e-9
        )


def test_point_jacobian_with_offset_finite_differences(elbow: ElasticRobot, rng):
    offset = (0.2, 0.0, 0.0)  # contact D of the report: link 3, 0.2 m from joint 3
    eps = 1e-6
    for q in random_q(rng, 10):
        J = elbow.point_jacobian(q, "link3", offset)
        assert J.shape == (3, 3)
        fd = np.empty((3, 3))
        for i in range(3):
            e = np.zeros(3)
            e[i] = eps
            fd[:, i] = (
                elbow.point_position(q + e, "link3", offset)
                - elbow.point_position(q - e, "link3", offset)
            ) / (2 * eps)
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-8)
        # the midpoint of link 3 moves like the closed-form point at L3 = 0.2
        q1, q2, q3 = q
        r = L2 * math.cos(q2) + 0.2 * math.cos(q2 + q3)
        z = L1 + L2 * math.sin(q2) + 0.2 * math.sin(q2 + q3)
        expected = [math.cos(q1) * r, math.sin(q1) * r, z]
        np.testing.assert_allclose(elbow.point_position(q, "link3", offset), expected, atol=1e-12)


# ------------------------------------------------------ structural properties
def test_mass_matrix_symmetric_positive_definite(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        M = elbow.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-3


def test_mdot_minus_2c_is_skew_symmetric(elbow: ElasticRobot, rng):
    eps = 1e-6
    for q in random_q(rng):
        dq = rng.uniform(-2.0, 2.0, size=3)
        dM = (elbow.mass_matrix(q + eps * dq) - elbow.mass_matrix(q - eps * dq)) / (2 * eps)
        N = dM - 2.0 * elbow.coriolis_matrix(q, dq)
        scale = max(1.0, np.abs(dM).max())
        np.testing.assert_allclose(N + N.T, np.zeros((3, 3)), rtol=0, atol=1e-7 * scale)
        # and the skew part is not trivially zero: dM/dt = C + C^T
        C = elbow.coriolis_matrix(q, dq)
        np.testing.assert_allclose(dM, C + C.T, rtol=0, atol=1e-7 * scale)


def test_nonlinear_effects_is_c_dq_plus_g(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        dq = rng.uniform(-2.0, 2.0, size=3)
        h = elbow.nonlinear_effects(q, dq)
        np.testing.assert_allclose(
            elbow.coriolis_matrix(q, dq) @ dq + elbow.gravity(q), h, rtol=0, atol=1e-10
        )
        # independent: Lagrange's equations on the hand-derived M(q)
        np.testing.assert_allclose(h, cf_coriolis_vector(q, dq) + cf_gravity(q), rtol=0, atol=1e-6)


def test_joint_torque_sign_and_value(elbow: ElasticRobot):
    q = np.array([0.1, -0.2, 0.3])
    theta = q + np.array([0.001, -0.002, 0.0])
    np.testing.assert_allclose(
        elbow.joint_torque(q, theta), [9.0, -18.0, 0.0], rtol=1e-9, atol=1e-9
    )
    assert elbow.joint_torque(np.zeros(3), np.full(3, 1e-3))[0] > 0  # theta > q: positive


# ------------------------------------------------------------------ energies
def test_link_kinetic_energy(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        dq = rng.uniform(-2.0, 2.0, size=3)
        T = elbow.link_kinetic_energy(q, dq)
        assert T == pytest.approx(0.5 * dq @ elbow.mass_matrix(q) @ dq, rel=1e-12, abs=1e-12)
        assert T == pytest.approx(0.5 * dq @ cf_mass_matrix(q) @ dq, rel=1e-9, abs=1e-12)


def test_gravity_potential_gradient_and_value(elbow: ElasticRobot, rng):
    eps = 1e-6
    for q in random_q(rng):
        grad = np.empty(3)
        for i in range(3):
            e = np.zeros(3)
            e[i] = eps
            grad[i] = (elbow.gravity_potential(q + e) - elbow.gravity_potential(q - e)) / (2 * eps)
        np.testing.assert_allclose(grad, elbow.gravity(q), rtol=0, atol=1e-6)
        assert elbow.gravity_potential(q) == pytest.approx(cf_gravity_potential(q), abs=1e-9)


def test_motor_kinetic_and_elastic_potential(elbow: ElasticRobot, rng):
    for _ in range(N_RANDOM):
        q, theta, dtheta = rng.uniform(-1, 1, size=(3, 3))
        assert elbow.motor_kinetic_energy(dtheta) == pytest.approx(
            0.5 * sum(B[i] * dtheta[i] ** 2 for i in range(3)), rel=1e-12
        )
        assert elbow.elastic_potential(q, theta) == pytest.approx(
            0.5 * sum(K * (theta[i] - q[i]) ** 2 for i in range(3)), rel=1e-12
        )


def test_total_energy_is_the_sum(elbow: ElasticRobot, rng):
    for _ in range(N_RANDOM):
        q, dq, dtheta = rng.uniform(-1, 1, size=(3, 3))
        theta = q + rng.uniform(-0.01, 0.01, size=3)
        expected = (
            0.5 * dq @ cf_mass_matrix(q) @ dq
            + 0.5 * np.sum(B * dtheta**2)
            + cf_gravity_potential(q)
            + 0.5 * K * np.sum((theta - q) ** 2)
        )
        assert elbow.total_energy(q, dq, theta, dtheta) == pytest.approx(expected, rel=1e-10)


# ---------------------------------------------------------------- power terms
def test_power_terms_viscous(elbow_viscous: ElasticRobot, rng):
    for _ in range(N_RANDOM):
        dq, dtheta, tau_m, tau_ext = rng.uniform(-5, 5, size=(4, 3))
        p = elbow_viscous.power_terms(dq, dtheta, tau_m, tau_ext)
        external = sum(dq[i] * tau_ext[i] for i in range(3))
        motor = sum(dtheta[i] * (tau_m[i] - 0.8 * dtheta[i]) for i in range(3))
        assert p.external == pytest.approx(external, rel=1e-12, abs=1e-12)
        assert p.motor == pytest.approx(motor, rel=1e-12, abs=1e-12)
        assert p.internal == 0.0
        assert p.total == pytest.approx(external + motor, rel=1e-12, abs=1e-12)
        assert elbow_viscous.power_terms(dq, dtheta, tau_m).external == 0.0


def test_power_terms_with_damping_and_link_friction(make_robot, rng):
    robot = make_robot(motor_friction=0.8, joint_damping=[1.0, 2.0, 3.0], link_friction=0.5)
    dq, dtheta, tau_m, tau_ext = rng.uniform(-5, 5, size=(4, 3))
    p = robot.power_terms(dq, dtheta, tau_m, tau_ext)
    rel = dtheta - dq
    internal = sum([1.0, 2.0, 3.0][i] * rel[i] ** 2 + 0.5 * dq[i] ** 2 for i in range(3))
    assert p.internal == pytest.approx(internal, rel=1e-12)
    assert p.total == pytest.approx(p.external + p.motor - internal, rel=1e-12)


# ---------------------------------------------------------------- equilibrium
def test_equilibrium_state_balances_gravity(elbow: ElasticRobot, rng):
    for q in random_q(rng):
        s = elbow.equilibrium_state(q)
        assert isinstance(s, State)
        np.testing.assert_array_equal(s.dq, np.zeros(3))
        np.testing.assert_array_equal(s.dtheta, np.zeros(3))
        np.testing.assert_allclose(elbow.joint_torque(s.q, s.theta), elbow.gravity(q), atol=1e-9)
        np.testing.assert_allclose(s.theta, q + cf_gravity(q) / K, atol=1e-12)


def test_equilibrium_stays_at_rest(elbow: ElasticRobot):
    q0 = np.array([math.pi / 2, -0.8230, 1.9823])
    s = elbow.equilibrium_state(q0)
    res = simulate(elbow, 1.0, s, tau_m=elbow.gravity(q0))
    assert res.t[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(res.q - q0, 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.theta - s.theta, 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.dq, 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.dtheta, 0.0, rtol=0, atol=1e-9)


# ----------------------------------------------------------------- bad input
def elbow_kwargs(**overrides):
    kwargs = {"motor_inertia": list(B), "joint_stiffness": K, "tip_frame": "tool_tip"}
    kwargs.update(overrides)
    return kwargs


def test_missing_urdf_is_model_error(tmp_path: Path):
    path = tmp_path / "nowhere" / "arm.urdf"
    with pytest.raises(ModelError) as info:
        ElasticRobot.from_urdf(path, **elbow_kwargs())
    assert str(path) in str(info.value)


def test_malformed_urdf_is_model_error(tmp_path: Path):
    path = tmp_path / "garbage.urdf"
    path.write_text("<robot name='x'><link name= this is not XML >>\n\x00\x01")
    with pytest.raises(ModelError) as info:
        ElasticRobot.from_urdf(path, **elbow_kwargs())
    assert "garbage.urdf" in str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "shown"),
    [
        ("motor_inertia", [0.45, 0.3037], "[0.45, 0.3037]"),
        ("motor_inertia", [0.45, -0.3037, 0.1199], "-0.3037"),
        ("motor_inertia", [0.45, 0.0, 0.1199], "0.0"),
        ("joint_stiffness", -9000.0, "-9000"),
        ("joint_damping", float("nan"), "nan"),
        ("gravity", (0.0, -9.81), "-9.81"),
    ],
)
def test_bad_parameters_are_parameter_errors(robots_dir: Path, key, value, shown):
    with pytest.raises(ParameterError) as info:
        ElasticRobot.from_urdf(robots_dir / "elbow3r.urdf", **elbow_kwargs(**{key: value}))
    assert isinstance(info.value, ElasticJointError)
    assert info.value.name == key
    assert key in str(info.value)
    assert shown in str(info.value)


def test_unknown_frame_is_model_error(elbow: ElasticRobot):
    with pytest.raises(ModelError) as info:
        elbow.point_jacobian(np.zeros(3), "link7")
    assert "link7" in str(info.value)
    with pytest.raises(ModelError, match="no_such_tip"):
        ElasticRobot.from_urdf(elbow.urdf_path, **elbow_kwargs(tip_frame="no_such_tip"))


def test_wrong_length_q_is_parameter_error(elbow: ElasticRobot):
    with pytest.raises(ParameterError) as info:
        elbow.mass_matrix([0.1, 0.2])
    assert "[0.1, 0.2]" in str(info.value)
    assert info.value.name == "q"


CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="wheel">
  <link name="base"/>
  <joint name="spinner" type="continuous">
    <parent link="base"/>
    <child link="disc"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="disc">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
</robot>
"""


def test_continuous_joint_is_model_error(tmp_path: Path):
    path = tmp_path / "wheel.urdf"
    path.write_text(CONTINUOUS_URDF)
    with pytest.raises(ModelError) as info:
        ElasticRobot.from_urdf(path, motor_inertia=0.1, joint_stiffness=100.0)
    assert "spinner" in str(info.value)


def test_locking_unknown_joint_is_model_error(robots_dir: Path):
    with pytest.raises(ModelError) as info:
        ElasticRobot.from_urdf(
            robots_dir / "elbow3r.urdf", **elbow_kwargs(locked_joints={"joint9": 0.0})
        )
    assert "joint9" in str(info.value)
    assert re.search(r"joint1", str(info.value))  # lists the joints it has


def test_locking_a_joint_reduces_the_model(robots_dir: Path):
    robot = ElasticRobot.from_urdf(
        robots_dir / "elbow3r.urdf",
        motor_inertia=[0.45, 0.1199],
        joint_stiffness=K,
        tip_frame="tool_tip",
        locked_joints={"joint2": 0.3},
    )
    assert robot.n == 2
    assert robot.joint_names == ("joint1", "joint3")
    q = np.array([0.7, -0.4])
    expected = cf_tip(np.array([0.7, 0.3, -0.4]))
    np.testing.assert_allclose(robot.point_position(q), expected, atol=1e-12)
