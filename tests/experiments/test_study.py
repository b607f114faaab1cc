"""Tests of elasticjoint.experiments.run_study: the report's collision study on any robot in one call."""


from __future__ import annotations

import numpy as np
import pytest
from _runs import READY
from matplotlib.figure import Figure

from elasticjoint import ParameterError, load_robot
from elasticjoint.experiments import run_study
from elasticjoint.plotting import plot_study
from elasticjoint.simulation.point_forces import PointForce
from elasticjoint.trajectories import (
    PlannedTrajectory,
    joint_trajectory,
)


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
