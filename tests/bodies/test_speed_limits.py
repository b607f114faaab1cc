"""Tests of elasticjoint.bodies.speed_limits: reflected masses and ISO/TS 15066 permissible speeds.

References independent of the module: the operational-space inertia built by
numpy from Pinocchio's M(q) and a Jacobian of a frame added at the point
(explicit inverses), Pinocchio's Delassus matrix of a 3-D contact at the
point, closed forms of one- and two-joint robots built from URDF files here,
and the peak force of a mass hitting a spring integrated with scipy.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import elasticjoint as ej
from elasticjoint import ElasticRobot, ParameterError
from elasticjoint.bodies import (
    BODY_REGIONS,
    BodyContact,
    LinkSpeedLimit,
    Obstacle,
    Sphere,
    SurfaceSpeedLimits,
    body_region,
    link_speed_limits,
    permissible_speed,
    reflected_mass,
)
from elasticjoint.errors import ModelError
from elasticjoint.model.sidecar import Payload

REL = 1e-9  # the target of the issue: against an independent computation


# ------------------------------------------------------------------ robots
@pytest.fixture(scope="module")
def elbow() -> ElasticRobot:
    return ej.load_robot("elbow3r")


@pytest.fixture(scope="module")
def panda() -> ElasticRobot:
    return ej.load_robot("panda")


_BOX_INERTIA = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'

GANTRY_M1, GANTRY_M2 = 3.0, 2.0  # [kg]
GANTRY_B = (0.7, 0.4)  # reflected motor inertias of the two prismatic joints [kg]
GANTRY_URDF = f"""<?xml version="1.0"?>
<robot name="gantry">
  <link name="base"/>
  <joint name="x" type="prismatic">
    <parent link="base"/><child link="carriage1"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <link name="carriage1">
    <inertial><origin xyz="0.1 0 0"/><mass value="{GANTRY_M1}"/>{_BOX_INERTIA}</inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.1 0.1"/></geometry></collision>
  </link>
  <joint name="y" type="prismatic">
    <parent link="carriage1"/><child link="carriage2"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <link name="carriage2">
    <inertial><origin xyz="0 0.05 0"/><mass value="{GANTRY_M2}"/>{_BOX_INERTIA}</inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
</robot>
"""

ARM_M, ARM_R, ARM_IZZ, ARM_B = 4.0, 0.3, 0.05, 0.2  # [kg], [m], [kg m^2], [kg m^2]
ARM_BOX = (0.6, 0.08, 0.06)  # the link's collision box, centred at (0.3, 0, 0) [m]
ARM_URDF = f"""<?xml version="1.0"?>
<robot name="arm1r">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="2"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="{ARM_R} 0 0"/><mass value="{ARM_M}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="{ARM_IZZ}"/></inertial>
    <collision><origin xyz="0.3 0 0"/><geometry><box size="{ARM_BOX[0]} {ARM_BOX[1]} {ARM_BOX[2]}"/></geometry></collision>
  </link>
</robot>
"""


@pytest.fixture(scope="module")
def gantry(tmp_path_factory) -> ElasticRobot:
    path: Path = tmp_path_factory.mktemp("gantry") / "gantry.urdf"
    path.write_text(GANTRY_URDF)
    return ElasticRobot.from_urdf(path, motor_inertia=list(GANTRY_B), joint_stiffness=1e4, sidecar=False)


@pytest.fixture(scope="module")
def arm(tmp_path_factory) -> ElasticRobot:
    path: Path = tmp_path_factory.mktemp("arm1r") / "arm1r.urdf"
    path.write_text(ARM_URDF)
    return ElasticRobot.from_urdf(path, motor_inertia=ARM_B, joint_stiffness=1e4, sidecar=False)


# ------------------------------------------------------------- references
def _frames_with_geometry(robot: ElasticRobot) -> list[str]:
    return list(SurfaceSpeedLimits(robot, "hand", samples=1).links)


def _reference_jacobian(robot: ElasticRobot, q: np.ndarray, frame: str, point: np.ndarray) -> np.ndarray:
    """The point's positional Jacobian from a frame added at it to a copy of the model."""
    model = pin.Model(robot.model)
    parent = model.frames[model.getFrameId(frame)]
    placement = parent.placement * pin.SE3(np.eye(3), np.asarray(point, dtype=float))
    fid = model.addFrame(pin.Frame("reference_point", parent.parentJoint, model.getFrameId(frame), placement,
                                   pin.FrameType.OP_FRAME))
    data = model.createData()
    J6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    return np.reshape(J6, (6, model.nv))[:3].copy()


def _reference_mass_matrix(robot: ElasticRobot, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    M = np.triu(pin.crba(robot.model, data, q))
    return M + np.triu(M, 1).T


def _operational_space_mass(M: np.ndarray, J: np.ndarray, u: np.ndarray) -> float:
    """``1 / (u^T inv(Lambda) u)`` with ``Lambda = inv(J inv(M) J^T)``, by numpy's explicit inverses."""
    Lam = np.linalg.inv(J @ np.linalg.inv(M) @ J.T)
    return 1.0 / float(u @ np.linalg.inv(Lam) @ u)


def _delassus(robot: ElasticRobot, q: np.ndarray, frame: str, point: np.ndarray) -> np.ndarray:
    """Pinocchio's Delassus matrix ``J M^-1 J^T`` of a 3-D contact at the point, in world axes."""
    model = robot.model
    f = model.frames[model.getFrameId(frame)]
    placement = f.placement * pin.SE3(np.eye(3), np.asarray(point, dtype=float))
    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, f.parentJoint, placement,
                                  pin.ReferenceFrame.LOCAL)
    models = pin.StdVec_RigidConstraintModel()
    models.append(cm)
    datas = pin.StdVec_RigidConstraintData()
    datas.append(cm.createData())
    data = model.createData()
    D = pin.computeDelassusMatrix(model, data, q, models, datas)
    pin.forwardKinematics(model, data, q)
    R = (data.oMi[f.parentJoint] * placement).rotation  # the constraint's axes: LOCAL
    return R @ D @ R.T


def _random_pose(robot: ElasticRobot, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    return rng.uniform(lo, hi)


def _unit(rng: np.random.Generator) -> np.ndarray:
    u = rng.standard_normal(3)
    return u / np.linalg.norm(u)


def _peak_force(m_robot: float, m_body: float, k: float, v: float) -> float:
    """The largest force of an undamped spring contact: a robot mass at speed ``v`` hits a body at rest.

    ``m_body = inf``: the body is clamped. Integrated (scipy) until the compression stops growing.
    """

    def rhs(_t, s):
        x_r, x_h, v_r, v_h = s
        f = k * max(x_r - x_h, 0.0)
        return [v_r, v_h, -f / m_robot, 0.0 if math.isinf(m_body) else f / m_body]

    def closing(_t, s):
        return s[2] - s[3]

    closing.terminal, closing.direction = True, -1
    period = 2.0 * math.pi * math.sqrt(m_robot / k)
    sol = solve_ivp(rhs, (0.0, 2.0 * period), [0.0, 0.0, v, 0.0], events=closing, rtol=1e-12, atol=1e-15,
                    max_step=period / 200.0, method="DOP853")
    x_r, x_h = sol.y_events[0][0][:2]
    return k * (x_r - x_h)


# ------------------------------------------------- against independent ones
@pytest.mark.parametrize("name", ["elbow3r", "panda"])
def test_reflected_mass_equals_the_operational_space_inertia_built_by_numpy(name, elbow, panda):
    robot = {"elbow3r": elbow, "panda": panda}[name]
    rng = np.random.default_rng(21)
    frames = _frames_with_geometry(robot) + [robot.tip_frame]
    full_rank = 0
    for _ in range(16):
        q = _random_pose(robot, rng)
        frame = frames[int(rng.integers(len(frames)))]
        point = rng.uniform(-0.1, 0.1, 3)
        u = _unit(rng)
        J = _reference_jacobian(robot, q, frame, point)
        M = _reference_mass_matrix(robot, q)
        A = J @ np.linalg.inv(M) @ J.T
        if np.linalg.cond(A) < 1e6:  # Lambda exists where the point has 3 degrees of freedom
            expected = _operational_space_mass(M, J, u)
            full_rank += 1
        else:  # a link near the base (the 3R's link 1 moves in a circle): no Lambda, still J M^-1 J^T
            expected = 1.0 / float(u @ A @ u)
        assert reflected_mass(robot, q, frame, point, u) == pytest.approx(expected, rel=REL)
        # Pinocchio's own operational-space machinery: the Delassus matrix of a contact at the point
        assert 1.0 / float(u @ _delassus(robot, q, frame, point) @ u) == pytest.approx(expected, rel=REL)
        # the rigid-joint robot: M + diag(B)
        rigid = 1.0 / float(u @ J @ np.linalg.inv(M + np.diag(robot.motor_inertia)) @ J.T @ u)
        assert reflected_mass(robot, q, frame, point, u, include_motors=True) == pytest.approx(rigid, rel=REL)
        assert rigid >= expected
        # the direction is normalised
        assert reflected_mass(robot, q, frame, point, 3.0 * u) == pytest.approx(expected, rel=1e-12)
    assert full_rank >= 5


def test_reflected_mass_is_not_the_projected_operational_space_inertia(panda):
    """``1/(u^T Lambda^-1 u) <= u^T Lambda u``, with equality along Lambda's eigenvectors."""
    rng = np.random.default_rng(5)
    q = _random_pose(panda, rng)
    point = np.array([0.0, 0.0, 0.05])
    J = _reference_jacobian(panda, q, "panda_hand", point)
    Lam = np.linalg.inv(J @ np.linalg.inv(_reference_mass_matrix(panda, q)) @ J.T)
    values, vectors = np.linalg.eigh(Lam)
    for lam, e in zip(values, vectors.T, strict=True):
        assert reflected_mass(panda, q, "panda_hand", point, e) == pytest.approx(lam, rel=REL)
    for _ in range(5):
        u = _unit(rng)
        assert reflected_mass(panda, q, "panda_hand", point, u) <= float(u @ Lam @ u) * (1.0 + 1e-12)


@pytest.mark.parametrize("name", ["elbow3r", "panda"])
@pytest.mark.parametrize("region", ["hand", "skull_forehead", "chest"])
def test_permissible_speed_equals_annex_a_with_the_reference_mass(name, region, elbow, panda):
    robot = {"elbow3r": elbow, "panda": panda}[name]
    body = BODY_REGIONS[region]
    rng = np.random.default_rng(7)
    for _ in range(4):
        q = _random_pose(robot, rng)
        point, u = rng.uniform(-0.05, 0.05, 3), _unit(rng)
        m_r = _operational_space_mass(_reference_mass_matrix(robot, q),
                                      _reference_jacobian(robot, q, robot.tip_frame, point), u)
        mu = 1.0 / (1.0 / m_r + 1.0 / body.effective_mass)
        force = body.quasi_static_force if body.transient_force is None else body.transient_force
        expected = force / math.sqrt(mu * body.stiffness)
        got = permissible_speed(robot, q, robot.tip_frame, point, u, region)
        assert got == pytest.approx(expected, rel=REL)
        assert got == pytest.approx(body.permissible_speed(m_r, "transient"), rel=REL)
        assert permissible_speed(robot, q, robot.tip_frame, point, u, body) == got  # a BodyRegion as well


def test_the_head_and_face_use_the_quasi_static_force():
    for name in ("skull_forehead", "face"):
        body = body_region(name)
        assert body.transient_force is None
        assert body.permissible_force("transient") == body.quasi_static_force
    assert body_region("hand").permissible_force("transient") == 280.0


# ---------------------------------------------------------------- closed forms
def test_gantry_closed_form(gantry):
    """Two prismatic joints x, y: M = diag(m1 + m2, m2), J = I on the second carriage."""
    q = np.array([0.2, -0.3])
    m12, m2 = GANTRY_M1 + GANTRY_M2, GANTRY_M2
    diag = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    for point in ((0.0, 0.0, 0.0), (0.05, -0.02, 0.04)):  # every point of a translating body
        assert reflected_mass(gantry, q, "carriage2", point, (1, 0, 0)) == pytest.approx(m12, rel=1e-12)
        assert reflected_mass(gantry, q, "carriage2", point, (0, -1, 0)) == pytest.approx(m2, rel=1e-12)
        # not (m12 + m2) / 2 = u^T Lambda u: the impact leaves the other direction free
        assert reflected_mass(gantry, q, "carriage2", point, diag) == pytest.approx(
            1.0 / (0.5 / m12 + 0.5 / m2), rel=1e-12)
        assert reflected_mass(gantry, q, "carriage2", point, (0, 0, 1)) == math.inf
        assert reflected_mass(gantry, q, "carriage1", point, (0, 1, 0)) == math.inf
    b1, b2 = GANTRY_B
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (1, 0, 0), include_motors=True) == pytest.approx(
        m12 + b1, rel=1e-12)
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (0, 1, 0), include_motors=True) == pytest.approx(
        m2 + b2, rel=1e-12)
    # an immovable direction: the body's own mass is the reduced mass
    hand = body_region("hand")
    assert permissible_speed(gantry, q, "carriage2", (0, 0, 0), (0, 0, 1), "hand") == pytest.approx(
        hand.transient_force / math.sqrt(hand.effective_mass * hand.stiffness), rel=1e-12)


def test_revolute_closed_form(arm):
    """One revolute joint: M = I_zz + m r^2; at a lever d along the tangent m_R = M / d^2."""
    inertia = ARM_IZZ + ARM_M * ARM_R**2
    for q0 in (0.0, 0.7, -2.1):
        q = np.array([q0])
        tangent = np.array([-math.sin(q0), math.cos(q0), 0.0])
        radial = np.array([math.cos(q0), math.sin(q0), 0.0])
        for d, z in ((0.6, 0.0), (0.25, 0.03)):
            point = (d, 0.0, z)
            assert reflected_mass(arm, q, "arm", point, tangent) == pytest.approx(inertia / d**2, rel=1e-12)
            assert reflected_mass(arm, q, "arm", point, tangent, include_motors=True) == pytest.approx(
                (inertia + ARM_B) / d**2, rel=1e-12)
            a = 0.4  # [rad] off the tangent, in the plane of motion: m / cos^2 a
            u = math.cos(a) * tangent + math.sin(a) * radial
            assert reflected_mass(arm, q, "arm", point, u) == pytest.approx(inertia / d**2 / math.cos(a) ** 2,
                                                                             rel=1e-12)
            assert reflected_mass(arm, q, "arm", point, radial) == math.inf


# ------------------------------------------------------------------- payload
def test_payload_adds_its_mass_along_a_prismatic_axis(gantry):
    q = np.array([0.0, 0.1])
    base_x = reflected_mass(gantry, q, "carriage2", (0, 0, 0), (1, 0, 0))
    base_y = reflected_mass(gantry, q, "carriage2", (0, 0, 0), (0, 1, 0))
    load = Payload("carriage2", 1.5, (0.02, 0.0, 0.03))
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (1, 0, 0), load) == pytest.approx(base_x + 1.5, rel=1e-12)
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (0, 1, 0), load) == pytest.approx(base_y + 1.5, rel=1e-12)
    # on the first carriage: it moves along x only
    first = Payload("carriage1", 0.8, (0.0, 0.0, 0.0))
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (1, 0, 0), first) == pytest.approx(base_x + 0.8, rel=1e-12)
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (0, 1, 0), first) == pytest.approx(base_y, rel=1e-12)
    assert reflected_mass(gantry, q, "carriage2", (0, 0, 0), (1, 0, 0), Payload("carriage2", 0.0, (0, 0, 0))) == (
        pytest.approx(base_x, rel=1e-12))


def test_payload_on_the_panda_against_a_point_mass_added_to_m(panda):
    """``M + m_p J_c^T J_c`` (the point mass's kinetic energy) by numpy; the robot stays unchanged."""
    rng = np.random.default_rng(3)
    inertias = [pin.Inertia(i) for i in panda.model.inertias]
    load = Payload("panda_hand", 1.2, (0.0, 0.02, 0.08))
    for _ in range(4):
        q = _random_pose(panda, rng)
        u, point = _unit(rng), np.array([0.0, 0.0, 0.1])
        M = _reference_mass_matrix(panda, q)
        Jc = _reference_jacobian(panda, q, "panda_hand", np.array(load.com))
        J = _reference_jacobian(panda, q, "panda_hand", point)
        expected = _operational_space_mass(M + load.mass * Jc.T @ Jc, J, u)
        assert reflected_mass(panda, q, "panda_hand", point, u, load) == pytest.approx(expected, rel=REL)
        assert reflected_mass(panda, q, "panda_hand", point, u, load) > reflected_mass(panda, q, "panda_hand", point, u)
        np.testing.assert_array_equal(panda.mass_matrix(q), M)
    assert all(a == b for a, b in zip(inertias, panda.model.inertias, strict=True))


# ------------------------------------------------------------------ Annex A
@pytest.mark.parametrize("m_robot, m_body", [(2.0, math.inf), (2.0, 0.6), (6.5, 4.4), (0.8, 40.0)])
def test_annex_a_peak_force_of_a_mass_on_a_spring(m_robot, m_body):
    """The simulated peak of an undamped spring contact is ``v sqrt(mu k)`` (energy balance, eq. A.6)."""
    k, v = 75e3, 0.4
    mu = m_robot if math.isinf(m_body) else 1.0 / (1.0 / m_robot + 1.0 / m_body)
    assert _peak_force(m_robot, m_body, k, v) == pytest.approx(v * math.sqrt(mu * k), rel=1e-7)


@pytest.mark.parametrize("region", ["hand", "skull_forehead", "forearm"])
def test_the_permissible_speed_gives_the_permissible_peak(region, elbow, panda):
    """A robot's reflected mass striking a free region at the permissible speed: the peak is the limit."""
    body = body_region(region)
    for robot, q in ((elbow, np.array([np.pi / 2, -0.823, 1.982])),
                     (panda, np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]))):
        u = np.array([1.0, 0.0, 0.0])
        m_r = reflected_mass(robot, q, robot.tip_frame, (0, 0, 0), u)
        v = permissible_speed(robot, q, robot.tip_frame, (0, 0, 0), u, region)
        peak = _peak_force(m_r, body.effective_mass, body.stiffness, v)
        assert peak == pytest.approx(body.permissible_force("transient"), rel=1e-7)


def test_an_elastic_joint_first_peak_lies_between_the_link_and_rigid_bounds():
    """A link and a motor joined by a joint spring hit a spring at speed v (both at v, the joint relaxed).

    The first peak is the link's ``v sqrt(m_l k)`` for a soft joint, the rigid
    ``v sqrt((m_l + m_m) k)`` for a stiff one, and between the two otherwise:
    the reason the link-side inertia is the default of ``reflected_mass``.
    """
    m_l, m_m, k, v = 5.0, 1.35, 75e3, 1.0  # the motor's inertia at the point 0.27 of the link's

    def first_peak(k_joint: float) -> float:
        def rhs(_t, s):
            x, y, dx, dy = s
            f_joint = k_joint * (y - x)
            return [dx, dy, (f_joint - k * max(x, 0.0)) / m_l, -f_joint / m_m]

        def stops(_t, s):
            return s[2]

        stops.terminal, stops.direction = True, -1
        period = 2.0 * math.pi * math.sqrt(m_l / k)
        sol = solve_ivp(rhs, (0.0, 5.0 * period), [0.0, 0.0, v, v], events=stops, rtol=1e-11, atol=1e-14,
                        max_step=period / 500.0, method="DOP853")
        return k * sol.y_events[0][0][0]

    link, rigid = v * math.sqrt(m_l * k), v * math.sqrt((m_l + m_m) * k)
    assert first_peak(1e-4 * k) == pytest.approx(link, rel=1e-4)
    assert first_peak(1e4 * k) == pytest.approx(rigid, rel=1e-4)
    soft, equal = first_peak(0.15 * k), first_peak(k)
    assert link < soft < equal < rigid
    assert soft / link == pytest.approx(1.011, abs=0.001)  # the numbers of the module's docstring
    assert equal / link == pytest.approx(1.067, abs=0.001)


def _strike(robot: ElasticRobot, q0: np.ndarray, u: np.ndarray, v: float, region: str, kind: str,
            link: str, gap: float, duration: float) -> dict:
    """The project's elastic-joint simulation: the tool tip moves at ``v`` along ``u`` into an undamped sphere.

    The joints start relaxed against gravity (``theta = q + K^-1 g``, constant
    ``tau_m = g(q0)``) and the motors at the links' velocity; only ``link``'s
    geometry is tested against the sphere (one geometry object: overlapping
    primitives would add their stiffnesses). Returns the peak force and, at
    the first contact, the configuration, the point on the link (its frame's
    axes), the normal and the contact's own record of the onset.
    """
    tip = robot.tip_frame
    dq0 = np.linalg.pinv(robot.point_jacobian(q0, tip)) @ (v * u)
    radius = 0.09
    body = Obstacle("body", Sphere(radius), tuple(robot.point_position(q0, tip) + u * (radius + gap)),
                    region=region, kind=kind, damping_ratio=0.0)
    contact = BodyContact(robot, [body], plant_step=1e-5, q0=q0, links=[link])
    first: dict = {}

    class Recorder:
        uses_velocity = True

        def __call__(self, t, q, dq):
            tau = contact(t, q, dq)
            sample = np.ravel(contact.sample())
            if sample[0] > 0.0 and not first:
                first.update(q=q.copy(), point=sample[4:7].copy(), normal=-sample[1:4] / sample[0])
            return tau

    g = robot.gravity(q0)
    state = robot.state(q0, dq0, q0 + g / robot.joint_stiffness, dq0)
    ej.simulate(robot, duration, state, tau_m=g, external=Recorder(), plant_step=1e-5)
    assert first, "no contact"
    pin.framesForwardKinematics(robot.model, robot.data, first["q"])
    oMf = robot.data.oMf[robot.frame_id(link)]
    first["offset"] = oMf.rotation.T @ (first["point"] - oMf.translation)
    first["peak"] = contact.stats[0].peak_force
    first["onset"] = contact.onset[0]
    first["stiffness"] = body.contact_stiffness
    return first


@pytest.mark.parametrize(
    "name, region, kind, link, gap, duration, above_link, below_rigid",
    [
        # the 3R: the first peak within 0.5 % (free) and 2 % (clamped) of the link-side value
        ("elbow3r", "skull_forehead", "transient", "link3", 0.105, 0.06, 1.005, 0.97),
        ("elbow3r", "skull_forehead", "clamped", "link3", 0.105, 0.06, 1.02, 0.92),
        # the Panda (K_J 1e4 / 5e3 Nm/rad): within 10 % of the link-side value, far below the rigid one
        ("panda", "skull_forehead", "transient", "panda_hand", 0.03, 0.1, 1.10, 0.80),
    ],
)
def test_a_simulated_elastic_joint_impact_peaks_near_the_link_side_bound(name, region, kind, link, gap, duration,
                                                                          above_link, below_rigid):
    """The project's simulation against ``v sqrt(mu k)`` with the link-side and the rigid-joint reflected mass."""
    robot = ej.load_robot(name, motor_friction=None, link_friction=None, joint_damping=0.0)
    q0 = {"elbow3r": np.array([np.pi / 2, -0.823, 1.982]),
          "panda": np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])}[name]
    hit = _strike(robot, q0, np.array([1.0, 0.0, 0.0]), 0.3, region, kind, link, gap, duration)
    q, offset, normal, onset = hit["q"], hit["offset"], hit["normal"], hit["onset"]
    m_link = reflected_mass(robot, q, link, offset, normal)
    m_rigid = reflected_mass(robot, q, link, offset, normal, include_motors=True)
    m_body = math.inf if kind == "clamped" else body_region(region).effective_mass

    def reduced(m):
        return 1.0 / (1.0 / m + 1.0 / m_body)

    # the contact model's own reduced mass at the onset (Pinocchio's M^-1, its own Jacobian)
    assert onset["mass"] == pytest.approx(reduced(m_link), rel=REL)
    v_n = onset["speed"]
    link_bound = v_n * math.sqrt(reduced(m_link) * hit["stiffness"])
    rigid_bound = v_n * math.sqrt(reduced(m_rigid) * hit["stiffness"])
    print(f"{name} {region} {kind}: peak {hit['peak']:.2f} N, link-side {link_bound:.2f} N "
          f"({hit['peak'] / link_bound - 1:+.1%}), rigid-joint {rigid_bound:.2f} N ({rigid_bound / link_bound - 1:+.1%})")
    assert link_bound * 0.999 <= hit["peak"] <= link_bound * above_link
    assert hit["peak"] <= below_rigid * rigid_bound


# ----------------------------------------------------- the whole geometry
def test_link_speed_limits_on_the_gantry_closed_form(gantry):
    q, dq = np.array([0.0, 0.2]), np.array([0.3, -0.4])
    m12, m2 = GANTRY_M1 + GANTRY_M2, GANTRY_M2
    hand = body_region("hand")
    out = {x.link: x for x in link_speed_limits(gantry, q, dq, "hand", samples=20)}
    assert set(out) == {"carriage1", "carriage2"}

    def limit(m):
        return hand.transient_force / math.sqrt(hand.stiffness / (1.0 / m + 1.0 / hand.effective_mass))

    # the second carriage moves at (0.3, -0.4): its velocity direction (0.6, -0.8)
    c2 = out["carriage2"]
    m = 1.0 / (0.36 / m12 + 0.64 / m2)
    assert c2.speed == pytest.approx(0.5, rel=1e-12) and c2.max_speed == pytest.approx(0.5, rel=1e-12)
    assert c2.reflected_mass == pytest.approx(m, rel=1e-12)
    assert c2.limit == pytest.approx(limit(m), rel=1e-12) and c2.min_limit == pytest.approx(limit(m), rel=1e-12)
    assert c2.ratio == pytest.approx(0.5 / limit(m), rel=1e-12)
    np.testing.assert_allclose(c2.direction, (0.6, -0.8, 0.0), atol=1e-12)
    c1 = out["carriage1"]
    assert c1.speed == pytest.approx(0.3, rel=1e-12) and c1.reflected_mass == pytest.approx(m12, rel=1e-12)
    assert c1.within and isinstance(c1, LinkSpeedLimit)
    # a given direction: the mass along it, the whole speed
    c2x = {x.link: x for x in link_speed_limits(gantry, q, dq, "hand", (0, 2, 0), samples=20)}["carriage2"]
    assert c2x.reflected_mass == pytest.approx(m2, rel=1e-12) and c2x.speed == pytest.approx(0.5, rel=1e-12)
    assert c2x.direction == (0.0, 1.0, 0.0)


def test_link_speed_limits_on_a_revolute_link_find_the_far_corner(arm):
    """The ratio grows with the distance from the axis: the worst point is the box corner farthest from it."""
    q, dq = np.array([0.4]), np.array([1.5])
    (entry,) = link_speed_limits(arm, q, dq, "forearm", samples=50)
    far = math.hypot(0.3 + ARM_BOX[0] / 2, ARM_BOX[1] / 2)
    assert math.hypot(entry.point[0], entry.point[1]) == pytest.approx(far, rel=1e-12)
    body = body_region("forearm")
    m = (ARM_IZZ + ARM_M * ARM_R**2) / far**2
    assert entry.speed == pytest.approx(1.5 * far, rel=1e-12)
    assert entry.reflected_mass == pytest.approx(m, rel=1e-12)
    assert entry.limit == pytest.approx(
        body.transient_force / math.sqrt(body.stiffness / (1.0 / m + 1.0 / body.effective_mass)), rel=1e-12)


@pytest.mark.parametrize("name", ["elbow3r", "panda"])
def test_link_speed_limits_agree_with_the_point_functions(name, elbow, panda):
    """Every link's entry is its worst point, with the limit of permissible_speed and the speed |J dq|."""
    robot = {"elbow3r": elbow, "panda": panda}[name]
    rng = np.random.default_rng(11)
    q, dq = _random_pose(robot, rng), rng.uniform(-1.0, 1.0, robot.n)
    limits = SurfaceSpeedLimits(robot, "hand", samples=30, seed=4)
    entries = limits(q, dq)
    assert [e.link for e in entries] == list(limits.links)
    for e in entries:
        points = limits.points(e.link)
        assert points.shape[1] == 3 and not points.flags.writeable
        ratios, lims = [], []
        for p in points:
            v = robot.point_jacobian(q, e.link, p) @ dq
            lim = permissible_speed(robot, q, e.link, p, v, "hand")
            ratios.append(np.linalg.norm(v) / lim)
            lims.append(lim)
        assert e.ratio == pytest.approx(max(ratios), rel=REL)
        assert e.min_limit == pytest.approx(min(lims), rel=REL)
        v = robot.point_jacobian(q, e.link, e.point) @ dq
        assert e.speed == pytest.approx(np.linalg.norm(v), rel=REL)
        np.testing.assert_allclose(e.direction, v / np.linalg.norm(v), atol=1e-12)
        assert e.limit == pytest.approx(permissible_speed(robot, q, e.link, e.point, v, "hand"), rel=REL)
        assert e.reflected_mass == pytest.approx(reflected_mass(robot, q, e.link, e.point, v), rel=REL)
        assert e.ratio == pytest.approx(e.speed / e.limit, rel=1e-12)


def test_link_speed_limits_at_rest_take_the_heaviest_direction(elbow):
    q = np.array([np.pi / 2, -0.823, 1.982])
    rng = np.random.default_rng(2)
    for e in SurfaceSpeedLimits(elbow, "skull_forehead", samples=20)(q, np.zeros(3)):
        assert e.speed == 0.0 and e.ratio == 0.0 and e.max_speed == 0.0
        assert e.limit == e.min_limit
        heaviest = reflected_mass(elbow, q, e.link, e.point, e.direction)
        for _ in range(20):
            assert reflected_mass(elbow, q, e.link, e.point, _unit(rng)) <= heaviest * (1.0 + 1e-9)


def test_link_speed_limits_with_a_payload_and_the_motors(panda):
    rng = np.random.default_rng(8)
    q, dq = _random_pose(panda, rng), rng.uniform(-1.0, 1.0, panda.n)
    load = Payload("panda_hand", 2.0, (0.0, 0.0, 0.1))
    u = (0.0, 0.0, -1.0)
    for kwargs in ({"payload": load}, {"include_motors": True}):
        for e in link_speed_limits(panda, q, dq, "chest", u, samples=10, **kwargs):
            assert e.limit == pytest.approx(permissible_speed(panda, q, e.link, e.point, u, "chest", **kwargs), rel=REL)


# --------------------------------------------------------------- bad input
def test_bad_input_is_refused_naming_the_value(elbow, gantry):
    q = np.array([np.pi / 2, -0.823, 1.982])
    with pytest.raises(ParameterError, match="nose") as err:
        permissible_speed(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), "nose")
    assert "hand" in str(err.value) and "skull_forehead" in str(err.value)
    for bad in ((0.0, 0.0, 0.0), (np.nan, 0.0, 1.0), (1.0, np.inf, 0.0), (1.0, 0.0)):
        with pytest.raises(ParameterError, match="direction") as err:
            reflected_mass(elbow, q, "tool_tip", (0, 0, 0), bad)
        assert err.value.name == "direction"
    with pytest.raises(ModelError, match="no_such_link") as err:
        reflected_mass(elbow, q, "no_such_link", (0, 0, 0), (1, 0, 0))
    assert "link2" in str(err.value)
    with pytest.raises(ModelError):
        reflected_mass(elbow, q, None, (0, 0, 0), (1, 0, 0))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"payload\.mass=-1\.0"):
        reflected_mass(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), Payload("tool_tip", -1.0, (0, 0, 0)))
    with pytest.raises(ParameterError, match=r"payload\.mass=nan"):
        reflected_mass(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), Payload("tool_tip", math.nan, (0, 0, 0)))
    with pytest.raises(ParameterError, match=r"payload\.com"):
        reflected_mass(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), Payload("tool_tip", 1.0, (0, math.nan, 0)))
    with pytest.raises(ModelError, match="gripper"):
        reflected_mass(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), Payload("gripper", 1.0, (0, 0, 0)))
    with pytest.raises(ParameterError, match="payload"):
        reflected_mass(elbow, q, "tool_tip", (0, 0, 0), (1, 0, 0), (1.0, (0, 0, 0)))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"^q="):
        reflected_mass(elbow, q[:2], "tool_tip", (0, 0, 0), (1, 0, 0))
    with pytest.raises(ParameterError, match=r"^point="):
        reflected_mass(elbow, q, "tool_tip", (0, math.nan, 0), (1, 0, 0))
    with pytest.raises(ParameterError, match="nose"):
        SurfaceSpeedLimits(gantry, "nose")
    with pytest.raises(ParameterError, match="samples=0"):
        SurfaceSpeedLimits(gantry, "hand", samples=0)
    limits = SurfaceSpeedLimits(gantry, "hand", samples=2)
    with pytest.raises(ParameterError, match=r"^dq="):
        limits(np.zeros(2), np.array([0.0, math.nan]))
    with pytest.raises(ParameterError, match="direction"):
        limits(np.zeros(2), np.zeros(2), (0, 0, 0))
    with pytest.raises(ParameterError, match="base"):
        limits.points("base")


def test_a_robot_without_collision_geometry_is_refused(elbow):
    bare = ElasticRobot(elbow.model, motor_inertia=elbow.motor_inertia, joint_stiffness=elbow.joint_stiffness,
                        name="bare")
    with pytest.raises(ModelError, match="bare"):
        SurfaceSpeedLimits(bare, "hand")
    # the point functions need no geometry
    assert reflected_mass(bare, np.zeros(3), "tool_tip", (0, 0, 0), (0, 0, 1)) > 0.0
