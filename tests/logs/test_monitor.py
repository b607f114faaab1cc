"""Tests of elasticjoint.logs.monitor and ``elasticjoint monitor | calibrate``: the simulator's logs read back
to the same residuals, which monitors a log allows, injected contacts on the real excerpt."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from elasticjoint import load_robot, simulate
from elasticjoint.cli import main
from elasticjoint.logs.monitor import InjectedContact, available_monitors, calibrate_log, monitor_log
from elasticjoint.logs.reader import LogReader
from elasticjoint.monitors import MomentumResidual

DATA = Path(__file__).parents[1] / "data"
EXCERPT = DATA / "iiwa14_J2_chirp_excerpt.csv.gz"


def test_available_monitors_say_why():
    link = available_monitors(["q", "dq", "tau_J"])
    assert link["momentum_link"]["runs"] and not link["energy"]["runs"]
    assert "no theta, dtheta, tau_m" in link["momentum_total"]["reason"]
    full = available_monitors(["q", "dq", "theta", "dtheta", "tau_J", "tau_m"])
    assert all(v["runs"] for v in full.values())


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    robot = load_robot("elbow3r")
    state = robot.equilibrium_state(np.array([0.3, -0.5, 1.0]))
    tau = robot.gravity(state.q) + np.array([2.0, -3.0, 1.5])  # not at rest: the arm moves
    mon = MomentumResidual(robot, 50.0, name="r_sim")
    result = simulate(robot, 6.0, state, tau_m=tau, monitors=[mon])
    out = tmp_path_factory.mktemp("sim")
    return robot, result, result.to_parquet(out / "run.parquet"), result.to_csv(out / "run.csv")


def test_the_simulators_log_reads_back_to_the_same_residual(simulated, tmp_path):
    robot, result, parquet, csv = simulated
    reader = LogReader(parquet, robot.n)
    assert set(reader.signals) == {"q", "dq", "theta", "dtheta", "tau_J", "tau_m"}
    summary = monitor_log(reader, robot, tmp_path, rate_per_hour=10.0, figure=False)
    assert all(v["runs"] for v in summary["monitors"].values())
    got = pd.read_parquet(tmp_path / "residuals.parquet")
    ref = result.signals["r_sim"]
    scale = np.abs(ref).max()
    assert scale > 0.01
    for j in range(robot.n):
        np.testing.assert_allclose(got[f"r_{j + 1}"], ref[:, j], rtol=0, atol=1e-9 * scale)
    # the CSV's 10 significant digits change r only at that level
    summary_csv = monitor_log(LogReader(csv, robot.n), robot, tmp_path / "csv", rate_per_hour=10.0, figure=False)
    assert summary_csv["segments"] == summary["segments"]
    got_csv = pd.read_parquet(tmp_path / "csv" / "residuals.parquet")
    np.testing.assert_allclose(got_csv["r_1"], ref[:, 0], rtol=0, atol=1e-5 * scale + 1e-6)


def test_monitor_on_the_iiwa_excerpt_halves_the_floor_and_injects_a_contact(tmp_path):
    robot = load_robot(DATA / "iiwa14.urdf", motor_inertia=1.0, joint_stiffness=1.0, tip_frame="iiwa_link_ee")
    reader = LogReader(EXCERPT, 7, columns="tau_J=tau_measured_raw", torque_sign=-1)
    contact = InjectedContact(4.2, 0.1, "iiwa_link_7", torque=30.0)
    summary = monitor_log(reader, robot, tmp_path, calibrate_window=(1.5, 3.5), rate_per_hour=60.0, block=0.05,
                          inject=[contact], figure=True)
    assert len(summary["segments"]) == 2
    cal = summary["calibration"]
    assert cal["moving_joints"] == ["iiwa_joint_2"]
    assert summary["floor_p99"]["iiwa_joint_2"] < 0.6 * summary["floor_p99_uncalibrated"]["iiwa_joint_2"]
    (hit,) = summary["injected"]
    q = reader_q_at(reader, contact.onset)
    tau_ext = robot.point_jacobian(q, contact.frame).T @ np.array(hit["force"])
    assert np.max(np.abs(tau_ext)) == pytest.approx(30.0, rel=1e-9)  # "30 Nm-equivalent"
    # 2 s of a slow chirp's start give thresholds the faster motion after them exceeds: an alarm is
    # already on at the onset, and the report says so rather than count it as a detection
    assert hit["alarm_at_onset"] and not hit["detected"]
    table = pd.read_parquet(tmp_path / "residuals.parquet")
    assert {"t", "r_1", "r_7", "threshold_1", "detected", "isolated_link", "segment"} <= set(table.columns)
    assert (tmp_path / "residuals.png").is_file()


def reader_q_at(reader: LogReader, t: float) -> np.ndarray:
    for chunk in reader.chunks():
        k = np.searchsorted(chunk.t, t)
        if k < len(chunk):
            return chunk.signals["q"][k]
    raise AssertionError(t)


def test_cli_calibrate_writes_a_sidecar_and_monitor_reads_it(tmp_path, capsys):
    args = [str(EXCERPT), "--robot", str(DATA / "iiwa14.urdf"), "--columns", "tau_J=tau_measured_raw",
            "--torque-sign", "-1", "--quiet"]
    assert main(["calibrate", *args, "--calibrate", "1.5:4.5", "--out", str(tmp_path / "model.toml")]) == 0
    assert (tmp_path / "model.toml").is_file()
    robot = load_robot(tmp_path / "model.toml")
    assert not robot.link_friction.is_zero
    rc = main(["monitor", str(EXCERPT), "--robot", str(tmp_path / "model.toml"), "--columns", "tau_J=tau_measured_raw",
               "--torque-sign", "-1", "--target-false-alarms-per-hour", "60", "--block", "0.05", "--no-figure",
               "--quiet", "--out", str(tmp_path / "mon")])
    assert rc == 0
    summary = json.loads((tmp_path / "mon" / "summary.json").read_text())
    assert set(summary) >= {"segments", "floor_p99", "floor_max", "thresholds", "detections", "calibration"}
    assert "momentum_link   ran" in capsys.readouterr().out


def test_cli_errors_are_one_line_and_exit_2(tmp_path, capsys):
    rc = main(["monitor", str(EXCERPT), "--robot", str(DATA / "iiwa14.urdf"), "--quiet", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "the log has no tau_J" not in err or "no monitor can run" in err
    rc = main(["monitor", str(EXCERPT), "--robot", "elbow3r", "--quiet", "--out", str(tmp_path)])
    assert rc == 2 and "the robot has 3" in capsys.readouterr().err


def _tiled(source: Path, target: Path, duration: float) -> Path:
    """``source`` repeated end to end to ``duration`` [s] (each copy keeps its gap), as Parquet."""
    df = pd.read_csv(source)
    t = df["t"].to_numpy()
    span = t[-1] - t[0] + 1e-3
    copies = int(np.ceil(duration / span))
    parts = [df.assign(t=t - t[0] + k * span) for k in range(copies)]
    tiled = pd.concat(parts, ignore_index=True)
    tiled[tiled["t"] < duration].to_parquet(target, index=False)
    return target


def test_monitoring_memory_does_not_grow_with_the_logs_length(tmp_path):
    import tracemalloc

    import matplotlib.pyplot  # noqa: F401  (imported once before measuring)

    robot = load_robot(DATA / "iiwa14.urdf", motor_inertia=1.0, joint_stiffness=1.0, tip_frame="iiwa_link_ee")
    window = (1.5, 3.5)
    cal = calibrate_log(LogReader(EXCERPT, 7, columns="tau_J=tau_measured_raw", torque_sign=-1), robot, window)
    peaks, rows = {}, {}
    for duration in (15.0, 60.0):
        log = _tiled(EXCERPT, tmp_path / f"tiled_{duration:g}.parquet", duration)
        reader = LogReader(log, 7, columns="tau_J=tau_measured_raw", torque_sign=-1, chunk_rows=2_000)
        tracemalloc.start()
        try:
            summary = monitor_log(reader, robot, tmp_path / f"out_{duration:g}", calibrate_window=window,
                                  calibration=cal, rate_per_hour=60.0, block=0.05, figure=True)
            peaks[duration] = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        rows[duration] = reader.scan.valid
        assert len(pd.read_parquet(tmp_path / f"out_{duration:g}" / "residuals.parquet", columns=["t"])) == rows[duration]
        assert len(summary["segments"]) > duration / 3.0  # each copy's gap, and the joins, restart the residual
    assert rows[60.0] > 3.9 * rows[15.0]
    # keeping the residuals would add 45 k rows x 7 float64 (2.5 MB, a third of the peak): within 10 %
    assert peaks[60.0] < 1.1 * peaks[15.0], peaks
