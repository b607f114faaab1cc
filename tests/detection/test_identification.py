"""Tests of elasticjoint.detection.identification: the contact force from r, and the contact point along a link.

Measured on the ideal run (tests/_runs.py): the tool-tip force of contact B,
F_hat = (J_tip^T)^+ r, is within 0.43 % (mean) and 0.97 % (max) of
[-30, -20, 0] N from 5/K_I = 0.1 s after the contact starts, and within 5 %
from 0.06 s on. Contact D's point on link 3 (0.2 m from joint 3) is found to
within 1 mm when the force's direction is known.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from elasticjoint import ParameterError, load_robot
from elasticjoint.detection.identification import (
    contact_force,
    contact_forces,
    force_errors,
    link_length,
    locate_contact,
)

try:
    from _runs import ideal_run
except ImportError:  # pragma: no cover
    from elasticjoint.experiments import run_scenario

    @lru_cache(maxsize=1)
    def ideal_run():
        return run_scenario("ideal")


Q = np.array([math.pi / 2, -0.8230, 1.9823])


@lru_cache(maxsize=1)
def elbow():
    return load_robot("elbow3r", motor_friction=None)


def test_contact_force_inverts_eq_19_at_the_tool_tip(rng):
    robot = elbow()
    for _ in range(5):
        q = Q + 0.3 * rng.normal(size=3)
        F = rng.normal(scale=20.0, size=3)
        tau = robot.point_jacobian(q).T @ F
        np.testing.assert_allclose(contact_force(robot, q, tau), F, atol=1e-9 * 20)
    with pytest.raises(ParameterError):
        contact_force(robot, Q, [1.0, np.nan, 0.0])


def test_contact_forces_batch_and_nan_where_not_detected(rng):
    robot = elbow()
    q = Q + 0.2 * rng.normal(size=(6, 3))
    F = rng.normal(scale=10.0, size=(6, 3))
    r = np.array([robot.point_jacobian(q[k]).T @ F[k] for k in range(6)])
    mask = np.array([1, 0, 1, 1, 0, 1], bool)
    out = contact_forces(robot, q, r, mask)
    assert np.all(np.isnan(out[~mask]))
    np.testing.assert_allclose(out[mask], F[mask], atol=1e-8)
    errs = force_errors(out, F)
    assert errs["samples"] == 4 and errs["max_rel"] < 1e-9


def test_force_error_of_contact_b_in_the_ideal_run():
    """B's tool-tip force from the logged F_hat columns, once r has settled: within 5 % (the
    issue's bound), in fact < 1.5 %; and the summary's numbers agree."""
    run = ideal_run()
    res = run.result
    t = res.t
    m = (t > 3.0 + 0.1) & (t < 6.0)
    F_hat = np.stack([res.columns[f"F_hat_{a}"][m] for a in "xyz"], axis=1)
    truth = np.array([-30.0, -20.0, 0.0])
    rel = np.linalg.norm(F_hat - truth, axis=1) / np.linalg.norm(truth)
    assert rel.max() < 0.015 and rel.mean() < 0.01
    ident = run.momentum.identification["B"]
    assert ident["contact_at_frame"] and ident["max_rel_error"] == pytest.approx(rel.max(), rel=1e-6)
    assert ident["settle_time"] < 0.1
    # recomputed from r here: the same force
    k = int(np.searchsorted(t, 5.0))
    np.testing.assert_allclose(contact_force(elbow(), res.q[k], res.signals["r"][k]), F_hat[k - np.flatnonzero(m)[0]])
    # the tool-tip hypothesis is wrong for D (link 3 at 0.2 m): a large error
    assert run.momentum.identification["D"]["mean_rel_error"] > 0.3


def test_link_length():
    robot = elbow()
    assert link_length(robot, "link2") == pytest.approx(0.5)
    assert link_length(robot, "link3") == pytest.approx(0.4)


def _tau(robot, q, link, d, F):
    return robot.point_jacobian(q, link, (d, 0.0, 0.0)).T @ F


def test_locate_on_link_3_with_a_known_direction():
    """Contact D's geometry: -15 N along z at 0.2 m on link 3. With the direction known the point
    and force come back exactly; with a 3-D force they are not identifiable (3 equations, 4 unknowns)."""
    robot = elbow()
    F = np.array([0.0, 0.0, -15.0])
    r = _tau(robot, Q, "link3", 0.2, F)
    est = locate_contact(robot, Q, r, "link3", direction=F)
    assert est.identifiable and est.constraint == "direction"
    assert est.distance == pytest.approx(0.2, abs=1e-4)
    np.testing.assert_allclose(est.force, F, atol=0.02)
    assert est.residual < 1e-3
    free = locate_contact(robot, Q, r, "link3")
    assert not free.identifiable and free.residual < 1e-6  # some force explains r at any point


def test_locate_on_link_3_with_a_force_normal_to_the_link(rng):
    robot = elbow()
    axis = robot.point_position(Q, "link3", (1.0, 0.0, 0.0)) - robot.point_position(Q, "link3")
    F = rng.normal(size=3) * 10.0
    F -= axis * np.dot(F, axis)  # orthogonal to link 3
    r = _tau(robot, Q, "link3", 0.27, F)
    est = locate_contact(robot, Q, r, "link3", direction="normal")
    assert est.identifiable
    assert est.distance == pytest.approx(0.27, abs=1e-3)
    np.testing.assert_allclose(est.force, F, rtol=1e-2, atol=0.05)


@pytest.mark.parametrize("F", [(0.0, 0.0, -35.0), (3.0, 10.0, -35.0)])
def test_link_2_point_is_never_identifiable(F):
    """Joint 2 lies on joint 1's axis: every torque a force on link 2 makes is proportional to d,
    so r fixes |F| d, not d (contact G), even with the direction known."""
    robot = elbow()
    F = np.asarray(F)
    r = _tau(robot, Q, "link2", 0.35, F)
    assert abs(r[2]) < 1e-12  # nothing on joint 3
    est = locate_contact(robot, Q, r, "link2", direction=F)
    assert not est.identifiable
    r_other = _tau(robot, Q, "link2", 0.175, 2.0 * F)  # twice the force at half the distance
    np.testing.assert_allclose(r_other, r, atol=1e-9)


def test_locate_refuses_bad_arguments():
    robot = elbow()
    r = np.array([0.0, -8.0, -2.5])
    with pytest.raises(ParameterError):
        locate_contact(robot, Q, r, "link3", direction="sideways")
    with pytest.raises(ParameterError):
        locate_contact(robot, Q, r, "link3", direction=(0.0, 0.0, 0.0))
    with pytest.raises(ParameterError):
        locate_contact(robot, Q, r, "link3", length=-1.0)
    with pytest.raises(ParameterError):
        locate_contact(robot, Q, r[:2], "link3")


def test_contact_points_in_the_ideal_run():
    """The summary's location of each contact on its isolated link: D at 0.2 m and the tool-tip
    contacts at 0.4 m within 5 mm (direction known); G not identifiable; none with a 3-D force."""
    loc = ideal_run().momentum.location
    assert loc["D"]["link"] == "link3" and loc["G"]["link"] == "link2"
    for label, d in (("B", 0.4), ("D", 0.2), ("F", 0.4)):
        known = loc[label]["direction_known"]
        assert known["identifiable_share"] == 1.0
        assert known["distance"] == pytest.approx(d, abs=5e-3)
        assert known["force_rel_error"] < 0.02
    assert loc["G"]["direction_known"]["distance"] is None
    assert all(loc[k]["direction_unknown"]["identifiable_share"] == 0.0 for k in "BDFG")


def test_the_one_column_pseudo_inverse_is_numpys():
    from elasticjoint.detection.identification import stacked_pinv

    rng = np.random.default_rng(7)
    A = rng.standard_normal((401, 7, 1))
    A[3] = 0.0  # a zero column: pinv 0
    np.testing.assert_allclose(stacked_pinv(A), np.linalg.pinv(A), rtol=1e-13, atol=1e-15)
    assert not stacked_pinv(A)[3].any()
    B = rng.standard_normal((5, 4, 3))
    np.testing.assert_array_equal(stacked_pinv(B), np.linalg.pinv(B))
