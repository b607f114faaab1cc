"""Tests of elasticjoint.trajectories.joint: rest-to-rest waypoint splines for any arm, and their limit checks."""


from __future__ import annotations

import numpy as np
import pytest
from _runs import READY, integration_defects

from elasticjoint import ParameterError
from elasticjoint.trajectories import (
    PlannedTrajectory,
    joint_limit_violations,
    joint_trajectory,
)
from elasticjoint.trajectories.joint import WaypointSpline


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
