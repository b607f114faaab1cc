"""Compliant-body contacts: closed forms of a mass against a spring, the torque J^T F, the step check."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from elasticjoint import ParameterError, load_robot, simulate
from elasticjoint.bodies import BODY_REGIONS, BodyContact, Box, Capsule, Obstacle, Sphere, body_region
from elasticjoint.bodies.body_contact import ContactLog


@pytest.fixture(scope="module")
def robot():
    return load_robot("elbow3r")


def _slider(mass: float) -> pin.Model:
    """A one-joint prismatic model along x carrying a sphere: a point mass on a line (no gravity)."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    model.appendBodyToJoint(jid, pin.Inertia.FromSphere(mass, 0.01), pin.SE3.Identity())
    model.addBodyFrame("ball", jid, pin.SE3.Identity(), 0)
    model.gravity = pin.Motion.Zero()
    return model


class _PointMassRobot:
    """The parts of an ElasticRobot a BodyContact uses, for a point mass on a slider."""

    def __init__(self, mass: float) -> None:
        import coal

        self.model = _slider(mass)
        self.name = "slider"
        self.n = 1
        gm = pin.GeometryModel()
        g = pin.GeometryObject("ball_0", 1, pin.SE3.Identity(), coal.Sphere(0.05))
        g.parentFrame = self.model.getFrameId("ball")
        gm.addGeometryObject(g)
        gm.geometryObjects[0].geometry.computeLocalAABB()
        self.geometry = gm


def _impact(mass: float, v0: float, k: float, h: float = 1e-5, **obstacle):
    """A point mass at speed v0 into a clamped wall of stiffness k, integrated by semi-implicit Euler."""
    pm = _PointMassRobot(mass)
    wall = Obstacle("wall", Box((0.1, 1.0, 1.0)), (0.05 + 0.05 + 0.001, 0.0, 0.0), stiffness=k,
                    damping_ratio=0.0, **obstacle)
    contact = BodyContact(pm, [wall], geometry=pm.geometry)
    q, v, t = np.zeros(1), np.array([v0]), 0.0
    forces = []
    for _ in range(int(0.2 / h)):
        tau = contact(t, q, v)
        forces.append(-tau[0])
        v = v + h * tau / mass
        q = q + h * v
        t += h
    return contact, np.array(forces), v[0]


def test_clamped_impact_peak_force_is_v_sqrt_km() -> None:
    m, v0, k = 2.0, 0.3, 4e4
    contact, forces, v_end = _impact(m, v0, k)
    st = contact.stats[0]
    assert st.peak_force == pytest.approx(v0 * math.sqrt(k * m), rel=2e-3)
    # undamped: the mass leaves at the speed it came with, after half a period pi sqrt(m / k)
    assert v_end == pytest.approx(-v0, rel=2e-3)
    assert st.duration == pytest.approx(math.pi * math.sqrt(m / k), rel=2e-3)
    # the energy transferred at the deepest point is the kinetic energy, F^2 / (2 k)
    assert st.peak_work == pytest.approx(0.5 * m * v0**2, rel=3e-3)
    assert st.peak_work == pytest.approx(st.peak_force**2 / (2 * k), rel=3e-3)
    assert st.episodes == 1
    assert np.all(forces >= 0.0)


def test_free_body_impact_uses_reduced_mass() -> None:
    m, v0, k, mb = 2.0, 0.3, 4e4, 0.6
    pm = _PointMassRobot(m)
    body = Obstacle("hand", Sphere(0.05), (0.1 + 0.001, 0.0, 0.0), region="hand", kind="transient", damping_ratio=0.0,
                    stiffness=k)
    contact = BodyContact(pm, [body], geometry=pm.geometry)
    q, v, t, h = np.zeros(1), np.array([v0]), 0.0, 1e-5
    for _ in range(int(0.1 / h)):
        tau = contact(t, q, v)
        v = v + h * tau / m
        q = q + h * v
        t += h
    mu = 1.0 / (1.0 / m + 1.0 / mb)
    assert contact.stats[0].peak_force == pytest.approx(v0 * math.sqrt(k * mu), rel=3e-3)
    # momentum is conserved; elastic: the body leaves at 2 m v0 / (m + mb)
    vb = contact._v[0, 0]
    assert m * v[0] + mb * vb == pytest.approx(m * v0, rel=1e-6)
    assert vb == pytest.approx(2 * m * v0 / (m + mb), rel=3e-3)


def test_static_clamping_force_is_k_delta(robot) -> None:
    q = np.array([math.pi / 2, 0.6, -1.6])
    pin.framesForwardKinematics(robot.model, robot.data, q)
    contact = BodyContact(robot, [Obstacle("probe", Sphere(0.05), (0.0, 0.0, 0.0), stiffness=1e4, damping_ratio=0.0)])
    # put the sphere so that it overlaps link 3's cylinder by 5 mm
    tip = robot.point_position(q, None)
    elbow = robot.point_position(q, "link3")
    axis = (tip - elbow) / np.linalg.norm(tip - elbow)
    side = np.cross(axis, [1.0, 0.0, 0.0])
    centre = 0.5 * (tip + elbow) + side * (0.1 + 0.05 - 0.005)
    contact = BodyContact(robot, [Obstacle("probe", Sphere(0.05), tuple(centre), stiffness=1e4, damping_ratio=0.0)])
    tau = contact(0.0, q, np.zeros(3))
    assert contact.stats[0].peak_force == pytest.approx(1e4 * 0.005, rel=1e-6)
    f = contact.sample()[0, 1:4]
    assert np.linalg.norm(f) == pytest.approx(50.0, rel=1e-6)
    assert f @ side == pytest.approx(-50.0, rel=1e-6)  # pushes the link away from the body
    assert np.abs(tau).max() > 1.0


def test_contact_torque_is_the_gradient_of_the_spring_energy(robot) -> None:
    """tau = J^T F with F = -k delta n is -dV/dq of V = k delta^2 / 2: finite differences of the work."""
    q = np.array([math.pi / 2, 0.6, -1.6])
    tip = robot.point_position(q, None)
    elbow = robot.point_position(q, "link3")
    axis = (tip - elbow) / np.linalg.norm(tip - elbow)
    side = np.cross(axis, [1.0, 0.0, 0.0])
    side2 = np.cross(axis, side)
    u = (0.6 * side + 0.8 * side2) / np.linalg.norm(0.6 * side + 0.8 * side2)
    centre = 0.5 * (tip + elbow) + 0.1 * axis + u * (0.1 + 0.06 - 0.01)
    body = Obstacle("probe", Sphere(0.06), tuple(centre), stiffness=2e4, damping_ratio=0.0)
    contact = BodyContact(robot, [body])
    tau = contact(0.0, q, np.zeros(3))
    assert np.linalg.norm(tau) > 0.1

    def energy(qq: np.ndarray) -> float:
        contact.reset()
        contact(0.0, qq, np.zeros(3))
        return 0.5 * 2e4 * contact.sample()[0, 10] ** 2

    eps = 1e-6
    grad = np.array([(energy(q + eps * e) - energy(q - eps * e)) / (2 * eps) for e in np.eye(3)])
    np.testing.assert_allclose(tau, -grad, rtol=1e-4, atol=1e-6)


def test_no_pull_and_damping(robot) -> None:
    m, v0, k = 2.0, 0.3, 4e4
    pm = _PointMassRobot(m)
    wall = Obstacle("wall", Box((0.1, 1.0, 1.0)), (0.101, 0.0, 0.0), stiffness=k, mass=1.0, damping_ratio=0.5)
    contact = BodyContact(pm, [wall], geometry=pm.geometry)
    q, v, t, h = np.zeros(1), np.array([v0]), 0.0, 1e-5
    while t < 0.1:
        tau = contact(t, q, v)
        assert tau[0] <= 0.0  # the wall only pushes
        v = v + h * tau / m
        q = q + h * v
        t += h
    assert 0.0 < -v[0] < v0  # the damper took energy


def test_step_check_refuses_a_coarse_step(robot) -> None:
    q = np.array([math.pi / 2, 0.6, -1.6])
    head = Obstacle("head", Sphere(0.09), (0.0, 0.7, 0.4), region="skull_forehead", kind="clamped")
    contact = BodyContact(robot, [head])
    limit = contact.max_plant_step(q)
    assert 1e-4 < limit < 1e-2
    contact.check_step(limit * 0.99, q)
    with pytest.raises(ParameterError, match="largest admissible plant step") as info:
        BodyContact(robot, [head], plant_step=limit * 1.5, q0=q)
    assert info.value.name == "plant_step"
    assert f"{limit:.3g}" in str(info.value)


def test_step_check_at_onset_in_a_run(robot) -> None:
    """A stiff body struck during a run with a coarse step: refused at the onset, naming the step."""
    q0 = np.array([math.pi / 2, 0.6, -1.6])
    tip = robot.point_position(q0, None)
    stiff = Obstacle("block", Box((0.2, 0.2, 0.2)), tuple(tip + [0.0, 0.0, -0.21]), stiffness=5e7, damping_ratio=0.0)
    state = robot.equilibrium_state(q0)
    contact = BodyContact(robot, [stiff])
    with pytest.raises(ParameterError, match="largest admissible plant step"):
        simulate(robot, 0.5, state, tau_m=np.zeros(3) + robot.gravity(q0) * 0.0, external=contact, plant_step=1e-3,
                 control_period=1e-3)


def test_far_bodies_skip_periods_without_changing_the_result(robot) -> None:
    """active_between lets the loop step without the contact; the forces match a run that never skips."""
    from elasticjoint import MotorPDController
    from elasticjoint.trajectories import ReportPath, report_joint_trajectory

    path = ReportPath()
    p, v = path.evaluate(0.6, 1)
    arm = Obstacle("forearm", Capsule(0.04, 0.25), tuple(p + 0.03 * v / np.linalg.norm(v)), (math.pi / 2, 0, 0),
                   region="forearm", kind="transient")
    traj = report_joint_trajectory(np.arange(1201) * 1e-3)
    out = []
    for skip in (True, False):
        contact = BodyContact(robot, [arm])
        if not skip:
            contact.active_between = lambda t0, t1: True  # type: ignore[method-assign]
        res = simulate(robot, 1.2, robot.equilibrium_state(traj.q[0]), controller=MotorPDController(robot, traj),
                       external=contact, monitors=[ContactLog(contact)])
        out.append((contact.stats[0].peak_force, res.signals["body"][:, 0], res.q))
    assert out[0][0] > 1.0
    assert out[0][0] == pytest.approx(out[1][0], rel=1e-9)
    np.testing.assert_allclose(out[0][2], out[1][2], atol=1e-12)


def test_regions_table() -> None:
    hand = body_region("hand")
    assert hand.stiffness == 75e3 and hand.effective_mass == 0.6
    assert hand.permissible_force("clamped") == 140.0 and hand.permissible_force("transient") == 280.0
    head = body_region("skull_forehead")
    assert head.transient_force is None and head.permissible_force("transient") == 130.0
    assert all(r.transient_force is None or r.transient_force == 2 * r.quasi_static_force for r in BODY_REGIONS.values())
    # the admissible speed gives exactly the permissible force v sqrt(mu k)
    v = hand.permissible_speed(5.0)
    assert v * math.sqrt(hand.reduced_mass(5.0) * hand.stiffness) == pytest.approx(280.0)
    with pytest.raises(ParameterError, match="unknown region"):
        body_region("tail")
    with pytest.raises(ParameterError, match="stiffness"):
        Obstacle("table", Box((1, 1, 0.1)), (0, 0, 0))
