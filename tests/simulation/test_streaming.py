"""Runs streamed to Parquet in chunks: the same numbers, read back lazily, in memory that does not grow with the run."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import elasticjoint as ej
from elasticjoint import ParameterError
from elasticjoint.simulation.loop import RunSpec, simulate_runs
from elasticjoint.simulation.result import open_log
from elasticjoint.trajectories import joint_trajectory

Q0 = np.array([1.57, -0.82, 1.98])
WAYPOINTS = [Q0, Q0 + [0.4, 0.3, -0.3], Q0]


def _run(robot, duration, chunk=10000, **kwargs):
    traj = joint_trajectory(WAYPOINTS * 40, np.arange(120) * 1.5, tabulate=False, duration=duration)
    monitors = [
        ej.EnergyResidual(robot, 900.0, robot.motor_friction),
        ej.MomentumResidual(robot),
        ej.MomentumResidual(robot, variant="total", friction=robot.motor_friction, name="r_total"),
    ]
    return ej.simulate(
        robot, duration, robot.equilibrium_state(Q0), controller=ej.MotorPDController(robot, traj, chunk=chunk),
        sensors=ej.SensorModel(torque=0.01, seed=4), monitors=monitors, **kwargs,
    )


def test_a_streamed_run_is_the_run_read_back_lazily(tmp_path):
    robot = ej.load_robot("elbow3r", torque_limit="urdf")
    a = _run(robot, 2.0)
    b = _run(robot, 2.0, log=tmp_path / "run.parquet", log_chunk=333)
    assert "q" not in vars(b)  # nothing read yet
    for name in ("t", "q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext", "energy"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
    assert set(b.signals) == set(a.signals) == {"sigma", "r", "r_total"}
    for name in a.signals:
        np.testing.assert_array_equal(b.signals[name], a.signals[name], err_msg=name)
    np.testing.assert_array_equal(b.columns["saturated"], a.columns["saturated"])
    assert b.wall_time > 0.0 and b.robot_name == "elbow3r"
    assert open_log(tmp_path / "run.parquet").signals["r"].shape == (2001, 3)
    b.to_csv(tmp_path / "streamed.csv")
    a.to_csv(tmp_path / "memory.csv")
    assert (tmp_path / "streamed.csv").read_text() == (tmp_path / "memory.csv").read_text()


def _peak(robot, duration, path) -> int:
    tracemalloc.start()
    try:
        _run(robot, duration, log=path, log_chunk=500, chunk=500)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_the_memory_of_a_streamed_run_does_not_grow_with_its_length(tmp_path):
    robot = ej.load_robot("elbow3r")
    _peak(robot, 1.0, tmp_path / "warm.parquet")  # one-time allocations (imports, caches) out of the way
    short = _peak(robot, 2.0, tmp_path / "short.parquet")
    long = _peak(robot, 8.0, tmp_path / "long.parquet")
    assert long < 1.25 * short, (short, long)
    # in memory the log of the long run alone is 8000 rows x ~30 columns of 8 bytes, more than the peak's growth
    assert long - short < 8000 * 30 * 8 / 4


def test_a_lazily_sampled_trajectory_drives_the_same_run():
    robot = ej.load_robot("elbow3r")
    lazy = joint_trajectory(WAYPOINTS, [0.0, 1.5, 3.0], law="septic", tabulate=False)
    table = joint_trajectory(WAYPOINTS, [0.0, 1.5, 3.0], law="septic")
    for feedforward in ("gravity", "full"):
        controller = ej.MotorPDController(robot, lazy, feedforward=feedforward, chunk=700)  # several chunks
        a = ej.simulate(robot, 3.0, robot.equilibrium_state(Q0), controller=controller)
        b = ej.simulate(robot, 3.0, robot.equilibrium_state(Q0), controller=ej.MotorPDController(robot, table, feedforward=feedforward))
        np.testing.assert_array_equal(a.tau_m, b.tau_m)
    with pytest.raises(ParameterError, match="before the run"):
        ej.simulate(robot, 3.5, robot.equilibrium_state(Q0), controller=ej.MotorPDController(robot, lazy))


def test_bad_streaming_settings_are_refused(tmp_path):
    robot = ej.load_robot("elbow3r")
    state = robot.equilibrium_state(Q0)
    with pytest.raises(ParameterError, match="Parquet"):
        ej.simulate(robot, 0.01, state, log=tmp_path / "run.csv")
    with pytest.raises(ParameterError, match="log_chunk"):
        ej.simulate(robot, 0.01, state, log=tmp_path / "run.parquet", log_chunk=0)
    specs = [RunSpec(robot, 0.01, state, log=tmp_path / f"r{i}.parquet") for i in range(2)]
    results = simulate_runs(specs)  # streamed runs run alone, each into its file
    assert [r.t.size for r in results] == [11, 11] and (tmp_path / "r1.parquet").is_file()
