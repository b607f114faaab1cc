"""Motor torque saturation (ElasticRobot.torque_limit): applied before the plant, seen by the monitors, logged."""

from __future__ import annotations

import math

import numpy as np
import pytest

import elasticjoint as ej
from elasticjoint import ParameterError
from elasticjoint.simulation.loop import simulate_batch

Q_START = np.array([math.pi / 2, -0.8230, 1.9823])
PUSH = np.array([0.0, 200.0, -5.0])  # joint 2 far above the elbow's 80 Nm effort limit


def test_urdf_effort_limits_and_explicit_values():
    assert np.array_equal(ej.load_robot("elbow3r", torque_limit="urdf").torque_limit, [80.0, 80.0, 80.0])
    lim = ej.load_robot("elbow3r", torque_limit=[np.inf, 30.0, 50.0]).torque_limit
    assert np.array_equal(lim, [np.inf, 30.0, 50.0]) and not lim.flags.writeable
    assert ej.load_robot("elbow3r").torque_limit is None
    assert ej.load_robot("elbow3r", torque_limit=np.inf).torque_limit is None
    for bad in (0.0, -1.0, [1.0, np.nan, 1.0], "effort"):
        with pytest.raises(ParameterError, match="torque_limit"):
            ej.load_robot("elbow3r", torque_limit=bad)


def test_the_plant_gets_the_clipped_torque_and_the_log_says_so():
    robot = ej.load_robot("elbow3r", torque_limit="urdf")
    free = ej.load_robot("elbow3r")
    state = robot.equilibrium_state(Q_START)
    res = ej.simulate(robot, 0.1, state, tau_m=PUSH, monitors=[ej.EnergyResidual(robot, 900.0, robot.motor_friction)])
    clipped = ej.simulate(
        free, 0.1, state, tau_m=np.clip(PUSH, -80.0, 80.0), monitors=[ej.EnergyResidual(free, 900.0, free.motor_friction)]
    )
    np.testing.assert_array_equal(res.q, clipped.q)
    np.testing.assert_array_equal(res.tau_m, np.tile([0.0, 80.0, -5.0], (res.t.size, 1)))
    np.testing.assert_array_equal(res.columns["saturated"], np.tile([0, 1, 0], (res.t.size, 1)))
    # the monitor saw the torque that acted; fed the commanded 200 Nm instead it would read a collision
    np.testing.assert_array_equal(res.signals["sigma"], clipped.signals["sigma"])
    wrong = ej.EnergyResidual(robot, 900.0, robot.motor_friction)
    peak = 0.0
    for k in range(res.t.size):
        m = ej.Measurement(float(res.t[k]), res.q[k], res.dq[k], res.theta[k], res.dtheta[k], res.tau_J[k])
        peak = max(peak, abs(wrong.update(float(res.t[k]), m, PUSH if k else np.zeros(3))))
    assert peak > 10.0 * np.abs(res.signals["sigma"]).max()
    unsaturated = ej.simulate(robot.with_parameters(torque_limit=None), 0.1, state, tau_m=PUSH)
    assert "saturated" not in unsaturated.columns
    assert np.abs(unsaturated.q - res.q).max() > 1e-3


def test_a_batch_with_and_without_limits_equals_its_runs():
    limited = ej.load_robot("elbow3r", torque_limit=[np.inf, 60.0, np.inf])
    free = limited.with_parameters(torque_limit=None)
    state = limited.equilibrium_state(Q_START)
    a, b = simulate_batch([limited, free], 0.05, state, tau_m=PUSH)
    np.testing.assert_allclose(a.q, ej.simulate(limited, 0.05, state, tau_m=PUSH).q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.q, ej.simulate(free, 0.05, state, tau_m=PUSH).q, rtol=0, atol=1e-12)
    assert a.columns["saturated"][:, 1].sum() == a.t.size and "saturated" not in b.columns


def test_sidecar_torque_limit(tmp_path):
    from pathlib import Path

    source = Path(__file__).resolve().parents[2] / "robots"
    (tmp_path / "elbow3r.urdf").write_text((source / "elbow3r.urdf").read_text())
    text = (source / "elbow3r.toml").read_text()
    assert "torque_limit" not in text
    side = tmp_path / "elbow3r.toml"
    side.write_text(text.replace("viscous = 0.8", "viscous = 0.8\ntorque_limit = 55.0", 2))
    assert np.array_equal(ej.load_robot(side).torque_limit, [55.0, 55.0, np.inf])
    side.write_text(text.replace("viscous = 0.8", "viscous = 0.8\ntorque_limit = -1.0", 1))
    with pytest.raises(ParameterError, match="torque_limit"):
        ej.load_robot(side)


def test_a_scenario_run_says_where_the_limits_acted():
    low = ej.SCENARIOS["ideal"].with_(duration=3.5, torque_limit=[np.inf, 40.0, np.inf])
    run = ej.run_scenario(low)
    sat = run.summary()["torque_saturation"]
    assert sat["acted"] and sat["joints"] == ["joint2"] and sat["time"] > 0.1
    assert np.abs(run.result.tau_m[:, 1]).max() == 40.0
    assert "torque_saturation" not in ej.run_scenario(low.with_(torque_limit=None)).summary()
    urdf = ej.run_scenario(ej.SCENARIOS["ideal"].with_(duration=1.0, torque_limit="urdf")).summary()
    assert urdf["torque_saturation"] == {"acted": False, "time": 0.0, "first": None, "joints": []}
