"""Tests of the full feedforward of elasticjoint.simulation.control on a Panda trajectory."""


from __future__ import annotations

import numpy as np
import pytest
from _runs import READY

from elasticjoint import ParameterError
from elasticjoint.experiments import run_study
from elasticjoint.simulation.control import MotorPDController
from elasticjoint.simulation.gains import motor_pd_gains
from elasticjoint.trajectories import (
    joint_trajectory,
)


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
