"""Tests of elasticjoint.simulation.point_forces: point forces, their profiles and schedule (eqs. 18-19).

tau_ext = J_p(q)^T F (eq. 19) is checked against virtual work by finite
differences of the contact points, the report's contacts against eq. 18 and
PARAMETERS.md (signs of D and G, open intervals), and the refusals.
"""

from __future__ import annotations

import numpy as np
import pytest
from _runs import ideal_robot, ideal_run
from elasticjoint.trajectories.report import elbow3r_forward_kinematics

from elasticjoint import ElasticJointError
from elasticjoint.errors import ScheduleError
from elasticjoint.simulation.point_forces import ContactSchedule, PointForce, contact_labels, report_contacts

POSES = [np.array([0.4, -0.6, 1.3]), np.array([np.pi / 2, -0.8230, 1.9823]), np.array([-1.0, 0.3, 0.7])]
#: a time inside each of the report's contacts B, D, F, G
INSIDE = {"B": 4.0, "D": 13.0, "F": 20.5, "G": 27.0}


@pytest.fixture(scope="module")
def bound():
    return report_contacts().bind(ideal_robot())


def test_report_contacts_are_eq18_with_the_models_signs():
    by_label = {c.label: c for c in report_contacts()}
    assert list(by_label) == ["B", "D", "F", "G"]
    b, d, f, g = (by_label[k] for k in "BDFG")
    assert (b.link, b.force, b.start, b.end, b.profile) == ("tool_tip", (-30.0, -20.0, 0.0), 3.0, 6.0, "constant")
    # PARAMETERS.md: the model applies -15 N on link 3 at 0.2 m (the text says +15)
    assert (d.link, d.force, d.offset, d.start, d.end) == ("link3", (0.0, 0.0, -15.0), (0.2, 0.0, 0.0), 12.0, 16.0)
    assert (f.link, f.profile, f.start, f.end) == ("tool_tip", "ramp", 18.0, 23.0)
    assert (g.link, g.force, g.offset, g.start, g.end) == ("link2", (0.0, 0.0, -35.0), (0.35, 0.0, 0.0), 26.0, 29.0)
    assert contact_labels(report_contacts()) == ["B", "D", "F", "G"]


@pytest.mark.parametrize("t", [18.5, 20.0, 20.5, 22.0, 22.999])
def test_ramp_is_half_F_times_t_minus_18(t):
    """Eq. 18: F_ext = 0.5 [10, -20, 0] (t - 18) N; at 20.5 s that is [12.5, -25, 0] N."""
    (ramp,) = [c for c in report_contacts() if c.label == "F"]
    np.testing.assert_allclose(ramp.value(t), 0.5 * np.array([10.0, -20.0, 0.0]) * (t - 18.0), rtol=1e-12, atol=1e-12)


def test_ramp_value_at_20_5_s_through_the_schedule(bound):
    points, forces = bound.points_and_forces(20.5, POSES[0])
    np.testing.assert_allclose(forces[2], [12.5, -25.0, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(forces[[0, 1, 3]], np.zeros((3, 3)))


@pytest.mark.parametrize("label, start, end", [("B", 3.0, 6.0), ("D", 12.0, 16.0), ("F", 18.0, 23.0), ("G", 26.0, 29.0)])
def test_forces_act_on_open_intervals(bound, label, start, end):
    """The model switches forces on 3 < t < 6 and so on: no force at exactly start or end."""
    c = next(c for c in report_contacts() if c.label == label)
    q = POSES[0]
    for t in (start, end, start - 1e-3, end + 1e-3):
        assert not c.active(t)
        np.testing.assert_array_equal(c.value(t), np.zeros(3))
    assert c.active(start + 1e-9) and c.active(end - 1e-9)
    np.testing.assert_array_equal(bound(start, q), np.zeros(3))
    np.testing.assert_array_equal(bound(end, q), np.zeros(3))
    assert np.any(bound(0.5 * (start + end), q) != 0.0)


def test_logged_external_torque_is_zero_at_the_switching_instants():
    """In the ideal run's log (one row per ms) tau_ext is zero at t = 3.000 and 6.000 s and
    not at 3.001 and 5.999 s."""
    result = ideal_run().result
    row = {round(float(t), 3): k for k, t in enumerate(result.t) if round(float(t), 3) in (3.0, 3.001, 5.999, 6.0)}
    np.testing.assert_array_equal(result.tau_ext[row[3.0]], np.zeros(3))
    np.testing.assert_array_equal(result.tau_ext[row[6.0]], np.zeros(3))
    assert np.linalg.norm(result.tau_ext[row[3.001]]) > 1.0
    assert np.linalg.norm(result.tau_ext[row[5.999]]) > 1.0


@pytest.mark.parametrize("label", list(INSIDE))
@pytest.mark.parametrize("pose", range(len(POSES)))
def test_joint_torque_is_J_transpose_F_by_virtual_work(bound, label, pose):
    """tau_ext . delta_q = F . (p(q + delta_q) - p(q)) to first order: central differences of
    the contact point, per joint, match tau_ext to 1e-6 Nm."""
    t, q = INSIDE[label], POSES[pose]
    j = "BDFG".index(label)
    tau = bound(t, q)
    points, forces = bound.points_and_forces(t, q)
    assert np.linalg.norm(forces[j]) > 1.0
    h = 1e-6
    virtual = np.empty(3)
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        plus, _ = bound.points_and_forces(t, q + dq)
        minus, _ = bound.points_and_forces(t, q - dq)
        virtual[i] = forces[j] @ (plus[j] - minus[j]) / (2 * h)
    np.testing.assert_allclose(tau, virtual, rtol=0, atol=1e-6)
    # and a random small displacement, to first order
    dq = np.array([0.3, -0.7, 0.5]) * 1e-7
    moved, _ = bound.points_and_forces(t, q + dq)
    assert tau @ dq == pytest.approx(forces[j] @ (moved[j] - points[j]), rel=1e-5, abs=1e-12)


@pytest.mark.parametrize("pose", range(len(POSES)))
def test_points_and_forces(bound, pose):
    """Points: the tool tip; 0.2 m from joint 3 along link 3; 0.35 m from joint 2 along link 2
    (the elbow's forward kinematics with shortened links); forces: each contact's value."""
    q = POSES[pose]
    for t in (1.0, 4.0, 13.0, 20.5, 27.0):
        points, forces = bound.points_and_forces(t, q)
        assert points.shape == forces.shape == (4, 3)
        np.testing.assert_allclose(points[0], elbow3r_forward_kinematics(q), atol=1e-12)
        np.testing.assert_allclose(points[1], elbow3r_forward_kinematics(q, (0.5, 0.5, 0.2)), atol=1e-12)
        np.testing.assert_allclose(points[2], points[0], atol=1e-15)
        np.testing.assert_allclose(points[3], elbow3r_forward_kinematics(q, (0.5, 0.35, 0.0)), atol=1e-12)
        for j, c in enumerate(report_contacts()):
            np.testing.assert_array_equal(forces[j], c.value(t))
    _, forces = bound.points_and_forces(4.0, q)
    np.testing.assert_array_equal(forces, [[-30.0, -20.0, 0.0], [0, 0, 0], [0, 0, 0], [0, 0, 0]])


def test_active_between(bound):
    assert bound.active_between(2.999, 3.0) is False  # [t0, t1) ends at the open start
    assert bound.active_between(2.999, 3.0001) is True
    assert bound.active_between(6.0, 7.0) is False
    assert bound.active_between(16.5, 17.5) is False
    assert bound.active_between(4.0, 4.0) is True
    assert bound.active_between(3.0, 3.0) is False


# ------------------------------------------------------------------ refusals
def test_unknown_link_is_refused_when_the_schedule_is_bound():
    schedule = ContactSchedule([PointForce("link9", (0.0, 0.0, 1.0), 1.0, 2.0, label="X")])  # construction is fine
    with pytest.raises(ScheduleError) as info:
        schedule.bind(ideal_robot())
    assert "link9" in str(info.value)
    assert info.value.value == "link9"
    assert isinstance(info.value, ElasticJointError)


@pytest.mark.parametrize("start, end", [(3.0, 3.0), (6.0, 3.0), (float("nan"), 3.0), (0.0, float("inf"))])
def test_bad_interval_is_refused(start, end):
    with pytest.raises(ScheduleError) as info:
        PointForce("tool_tip", (1.0, 0.0, 0.0), start, end)
    assert isinstance(info.value, ElasticJointError)
    assert "interval" in str(info.value)


@pytest.mark.parametrize("force", [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), (1.0, float("nan"), 0.0), ((1.0, 2.0, 3.0),)])
def test_force_must_be_a_finite_3_vector(force):
    with pytest.raises(ScheduleError) as info:
        PointForce("tool_tip", force, 1.0, 2.0)
    assert "force" in str(info.value)


def test_bad_offset_profile_and_items_are_refused():
    with pytest.raises(ScheduleError, match="offset"):
        PointForce("link3", (0.0, 0.0, 1.0), 1.0, 2.0, offset=(0.2, 0.0))
    with pytest.raises(ScheduleError, match="profile"):
        PointForce("link3", (0.0, 0.0, 1.0), 1.0, 2.0, profile="sine")
    with pytest.raises(ScheduleError):
        ContactSchedule([("link3", (0.0, 0.0, 1.0), 1.0, 2.0)])


def test_point_force_normalises_its_fields():
    c = PointForce("link3", np.array([0, 0, -15]), 12, 16, offset=[0.2, 0, 0])
    assert c.force == (0.0, 0.0, -15.0) and all(isinstance(x, float) for x in c.force)
    assert c.offset == (0.2, 0.0, 0.0)
    assert isinstance(c.start, float) and isinstance(c.end, float)
