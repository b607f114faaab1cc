"""Bad inputs: each refused with the package's error, naming the value, before any work where it can be.

The cases are data: :data:`BAD_INPUTS` lists every class of bad input with the
error it gets and the test that checks it (here or elsewhere in the suite);
``python tests/bad_input_table.py --write docs/BAD_INPUT.md`` turns the list
into the table of ``docs/BAD_INPUT.md``. Each test here looks its record up
with :func:`case` and asserts the exact error class and the record's message
excerpt, so the table says what the tests check.

"Before any work" is shown by counters: a monitor's ``update`` calls, a
controller's calls, an external torque's calls, the reads of a trajectory's
positions, the files in the output directory.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import elasticjoint as ej
from elasticjoint.cli import main
from elasticjoint.errors import (
    ElasticJointError,
    LogError,
    LogFormatError,
    MeasurementError,
    ModelError,
    ParameterError,
    ScheduleError,
    SimulationError,
)
from elasticjoint.experiments import SCENARIOS, prepare_run
from elasticjoint.monitors import EnergyResidual, MomentumResidual
from elasticjoint.trajectories import report_joint_trajectory
from elasticjoint.viz.data import load_replay_data

HERE = "tests/test_bad_input.py"


@dataclass(frozen=True)
class BadInput:
    """One class of bad input.

    Attributes:
        name: the input class, as a reader would describe it.
        error: the exception class it gets (a warning class for a warned run), or None for an
            input that is legal and is kept harmless (``excerpt`` then says how).
        excerpt: a piece of the message, as the test finds it; or, without an error, what the input gets.
        test_id: the pytest node of the test that checks it.
    """

    name: str
    error: type | None
    excerpt: str
    test_id: str

    @property
    def what_it_gets(self) -> str:
        if self.error is None:
            return f"accepted: {self.excerpt}"
        return f"`{self.error.__name__}`: “{self.excerpt}”"


def _here(test: str) -> str:
    return f"{HERE}::{test}"


#: Every class of bad input of the issue "Nothing silently wrong, nothing lost", in its order (1-7),
#: then those checked elsewhere in the suite.
BAD_INPUTS: tuple[BadInput, ...] = (
    # 1. monitors
    BadInput("two monitors with the same name", ParameterError,
             "monitors 0 and 1 are both called 'sigma'", _here("test_two_monitors_with_one_name")),
    # 2. overflowing samples
    BadInput("a finite sample whose products overflow (dq = 1e155), single or batch, every monitor",
             MeasurementError, "gives a non-finite", _here("test_a_sample_that_overflows_changes_nothing")),
    # 3. models and external torques
    BadInput("a URDF link with zero mass", ModelError, "zero mass",
             "tests/model/test_urdf_checks.py::test_pinocchio_alone_loads_a_zero_mass_link_silently"),
    BadInput("a URDF link with negative mass", ModelError, "-1.5 kg",
             "tests/model/test_urdf_checks.py::test_negative_mass_is_refused_and_named"),
    BadInput("a moving URDF link with no inertia", ModelError, "no <inertial>",
             "tests/model/test_urdf_checks.py::test_moving_link_without_inertial_is_refused"),
    BadInput("an external torque that returns NaN, the wrong shape or None", SimulationError,
             "the external torque", _here("test_a_bad_external_torque_names_the_function_and_the_time")),
    # 4. checks before the simulation
    BadInput("run_study(..., threshold=-1)", ParameterError,
             "monitor.threshold=-1: must be a finite number >= 0", _here("test_a_negative_threshold_is_refused_before_the_run")),
    BadInput("Scenario.monitor.threshold < 0", ParameterError,
             "monitor.threshold=-0.5: must be a finite number >= 0", _here("test_a_negative_scenario_threshold_is_refused_in_prepare_run")),
    BadInput("a controller trajectory shorter than the duration", ParameterError,
             "the controller's trajectory ends at t = 0.1 s", _here("test_a_trajectory_shorter_than_the_run")),
    BadInput("reproduce --doc that is a directory", ParameterError,
             "is a directory", _here("test_doc_that_is_a_directory_or_unwritable")),
    BadInput("reproduce --doc whose folder cannot be created", ParameterError,
             "cannot be created", _here("test_doc_that_is_a_directory_or_unwritable")),
    # 5. the command line
    BadInput("reproduce --out that is a file", ParameterError,
             "exists and is not a directory", _here("test_out_that_is_a_file")),
    BadInput("replay --html into a directory", IsADirectoryError,
             "Is a directory", _here("test_replay_into_a_directory")),
    BadInput("document on a missing summary", FileNotFoundError,
             "No such file or directory", _here("test_document_on_a_missing_file")),
    BadInput("reproduce --speed -1, replay --fps 0", SystemExit,
             "must be a finite number > 0", _here("test_speed_and_fps_must_be_positive")),
    # 6. replay
    BadInput("a NaN or empty sigma/collision row in a replayed log", LogFormatError,
             "is empty or not finite in 1 row(s), the first data row", _here("test_replay_refuses_nan_or_empty_detector_rows")),
    BadInput("a CSV log truncated mid-row", LogError,
             "is not a readable CSV log", _here("test_a_truncated_csv_names_its_row")),
    # 7. smaller
    BadInput("State.from_vector with a length not 4 n", ParameterError,
             "must be one vector [q, dq, theta, dtheta] of 4 n values", _here("test_state_from_a_vector_of_the_wrong_length")),
    BadInput("SensorModel(seed='abc'), OriginalModelNoise(seed=-1)", ParameterError,
             "must be an integer >= 0", _here("test_seeds_must_be_integers")),
    BadInput("a misspelt keyword to load_robot", ParameterError,
             "load_robot=['motor_inertai']: unknown keyword(s)", _here("test_a_misspelt_load_robot_keyword")),
    BadInput("a time t that is a bool (np.int64 is accepted)", MeasurementError,
             "measurement t=True: must be a finite time [s]", _here("test_integer_times_are_accepted_and_bools_refused")),
    BadInput("a URDF with no moving joint", ModelError,
             "has no moving joint", _here("test_a_urdf_without_a_moving_joint")),
    BadInput("two contacts with one label in a ContactSchedule", ScheduleError,
             "contact label(s) 'A' used more than once", _here("test_duplicate_contact_labels")),
    BadInput("a PD law whose sampled motor loop diverges (K_D T / B >= 2)", ParameterError,
             "K_D T / B = 2 >= 2 on joint 'joint3'", _here("test_a_diverging_sampled_motor_loop")),
    BadInput("a motor torque over twice the URDF effort limit", RuntimeWarning,
             "times its effort limit 80 Nm", _here("test_a_torque_over_twice_the_effort_limit_is_warned_and_recorded")),
    # elsewhere in the suite
    BadInput("a monitor sample with NaN, the wrong shape, or time not after the previous", MeasurementError,
             "must be after the previous sample",
             "tests/monitors/test_energy_residual.py::test_time_not_after_the_previous_sample_is_refused_and_changes_nothing"),
    BadInput("a robot log whose time goes backwards", LogError, "row 13",
             "tests/logs/test_reader.py::test_time_going_backwards_is_refused_with_its_row"),
    BadInput("a CSV log cut inside its last number (no line end)", LogError, "without a line end",
             "tests/simulation/test_result.py::test_a_csv_cut_inside_its_last_number_is_refused_not_read_as_another"),
    BadInput("a robot log cut inside its last number (no line end)", LogError, "without a line end",
             "tests/logs/test_reader.py::test_a_log_cut_inside_its_last_number_is_refused_with_the_row"),
    BadInput("a log that is not Parquet", LogError, "not a readable Parquet file",
             "tests/simulation/test_result.py::test_file_that_is_not_parquet"),
    BadInput("a CSV log with a text column or without the state", LogError, "not numeric",
             "tests/simulation/test_result.py::test_csv_with_a_text_column_or_without_state"),
    BadInput("bad streaming settings (a log that is not Parquet, log_chunk=0)", ParameterError, "log_chunk",
             "tests/simulation/test_streaming.py::test_bad_streaming_settings_are_refused"),
    BadInput("random invalid samples between valid ones (NaN, inf, overflow, shapes, time back)", MeasurementError,
             "must be finite", "tests/test_properties.py::test_refused_samples_leave_a_monitor_as_if_unseen"),
    BadInput("random corruptions of a run log (truncation, text field, header twice, renamed column)", LogError,
             "is not a readable CSV log", "tests/test_properties.py::test_a_corrupted_run_log_is_refused_or_read_as_written"),
    BadInput("random corruptions of a Parquet run log (truncation, header, renamed column)", LogError,
             "is not a readable Parquet file",
             "tests/test_properties.py::test_a_corrupted_parquet_log_is_refused_or_read_as_written"),
    BadInput("random corruptions of a robot log read by LogReader", LogError,
             "cannot read", "tests/test_properties.py::test_a_corrupted_robot_log_is_refused_or_read_as_written"),
    BadInput("random sidecar TOML values (wrong type, negative, NaN, missing, unknown key)", ParameterError,
             "must be a number", "tests/test_properties.py::test_a_sidecar_is_refused_naming_the_key_or_loaded_as_written"),
    # the issue "Trust on a user's own robot and data": scripts from names, campaigns that mix
    BadInput("a URDF robot name, link name or log contact label holding `</script><script>...` or `<img onerror>`",
             None, "written as text (HTML-escaped in the page, a `<`/`>`/`&`-escaped JSON string in its script): "
             "nothing runs in Chromium, the name shows as the title",
             "tests/viz/test_replay_security.py::test_in_chromium_no_script_runs_and_the_names_show_as_text"),
    BadInput("a URDF link name or robot name with `<`, `&` or `|` in a campaign's report.md", None,
             "written as Markdown text (`&lt;`, `&amp;`, `\\|`): no HTML, no extra table column",
             "tests/viz/test_replay_security.py::test_campaign_report_cells_are_text_not_html_nor_columns"),
    BadInput("a second `elasticjoint campaign` on a `--out` another process is writing (a killed one's lock "
             "does not block)", ParameterError, "is being written by another campaign process (pid",
             "tests/campaigns/test_integrity.py::"
             "test_a_second_process_fails_at_once_naming_the_pid_and_a_killed_ones_lock_does_not_block"),
    BadInput("a campaign resumed after its robot's sidecar changed (stiffness 9000 -> 3000)", ParameterError,
             "robot joint_stiffness: [9000, 9000, 9000] -> [3000, 3000, 3000]",
             "tests/campaigns/test_integrity.py::test_a_resume_after_the_sidecar_changed_is_refused_naming_what_changed"),
    BadInput("a campaign resumed with another URDF, package version or setting", ParameterError,
             "holds another campaign, or this one with other inputs",
             "tests/campaigns/test_integrity.py::test_a_resume_with_another_urdf_version_or_setting_is_refused"),
    BadInput("a campaign.json that does not record what the campaign depends on, or chunks without one",
             ParameterError, "what it depends on: not recorded",
             "tests/campaigns/test_integrity.py::"
             "test_a_campaign_json_without_the_record_or_chunks_without_a_campaign_json_are_refused"),
    BadInput("a Dask worker whose robot files differ from those the campaign was started with", ModelError,
             "is not the robot the campaign was started with",
             "tests/campaigns/test_integrity.py::test_a_worker_whose_robot_differs_does_not_simulate"),
    BadInput("a campaign chunk with 100 bytes overwritten, or a truncated .npz or .parquet chunk", LogError,
             "this campaign file is corrupted",
             "tests/campaigns/test_integrity.py::test_a_corrupted_or_truncated_chunk_is_refused_naming_the_file"),
    BadInput("a campaign chunk without its checksum, or another chunk's file in its place", LogError,
             "delete it to recompute it",
             "tests/campaigns/test_integrity.py::test_a_chunk_without_its_checksum_or_of_other_runs_is_refused"),
    BadInput("a finished campaign run again", None,
             "calibration.json kept as it was, with its `fit` blocks (tail parameters and intervals)",
             "tests/campaigns/test_integrity.py::test_a_finished_campaign_run_again_keeps_calibration_json_and_its_fits"),
    BadInput("`campaign --calibration` with a threshold NaN, -1, inf or 0", ParameterError,
             "every threshold must be a finite number > 0",
             "tests/campaigns/test_integrity.py::test_calibration_thresholds_that_are_not_positive_numbers_are_refused"),
    BadInput("`campaign --calibration` with a detector's threshold missing", ParameterError,
             "has no threshold",
             "tests/campaigns/test_integrity.py::test_calibration_thresholds_that_are_not_positive_numbers_are_refused"),
)

_BY_TEST: dict[str, list[BadInput]] = {}
for _record in BAD_INPUTS:
    _BY_TEST.setdefault(_record.test_id.split("::")[1], []).append(_record)


def case(test: str, index: int = 0) -> BadInput:
    """The record of the test ``test`` of this file (``index``: which, if it has several)."""
    return _BY_TEST[test][index]


def refused(record: BadInput, fn, *args, **kwargs) -> BaseException:
    """``fn(*args, **kwargs)`` raises exactly ``record.error`` with ``record.excerpt`` in its message."""
    with pytest.raises(record.error) as err:
        fn(*args, **kwargs)
    assert type(err.value) is record.error, f"{type(err.value).__name__} is not {record.error.__name__}"
    assert record.excerpt in str(err.value), str(err.value)
    if not issubclass(record.error, OSError | SystemExit | Warning):
        assert isinstance(err.value, ElasticJointError)
    return err.value


# ------------------------------------------------------------------ helpers
@pytest.fixture(scope="module")
def elbow() -> ej.ElasticRobot:
    return ej.load_robot("elbow3r")


class CountedEnergy(EnergyResidual):
    """The energy residual, counting its updates."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.calls = 0

    def update(self, t, measurement, tau_m):
        self.calls += 1
        return super().update(t, measurement, tau_m)


class CountedController:
    """A motor PD controller called through ``__call__``, counting its calls."""

    def __init__(self, inner: ej.MotorPDController) -> None:
        self.inner = inner
        self.t_end = inner.t_end
        self.calls = 0

    def __call__(self, t, measurement):
        self.calls += 1
        return self.inner(t, measurement)


class WatchedTrajectory:
    """A trajectory that counts the reads of its positions ``q`` (a controller or a run reads them)."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self.q_reads = 0

    def __getattr__(self, name: str) -> Any:
        if name == "q":
            self.q_reads += 1
        return getattr(self._inner, name)


def measurements(robot: ej.ElasticRobot, rows: int = 4) -> list[ej.Measurement]:
    """Consecutive measurements of a short run of ``robot`` at rest under gravity."""
    res = ej.simulate(robot, (rows - 1) * 1e-3, robot.equilibrium_state(np.array([0.3, -0.5, 0.9])))
    return [
        ej.Measurement(float(res.t[k]), *(np.array(getattr(res, f)[k]) for f in ("q", "dq", "theta", "dtheta", "tau_J")))
        for k in range(rows)
    ]


def batch(ms: list[ej.Measurement], V: int) -> ej.Measurement:
    """The measurement ``ms`` as a batch of ``V`` equal rows."""
    return ej.Measurement(ms.t, *(np.tile(getattr(ms, f), (V, 1)) for f in ("q", "dq", "theta", "dtheta", "tau_J")))


def files_under(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.exists() else []


# ------------------------------------------------------------------ 1. monitors
def test_two_monitors_with_one_name(elbow):
    monitors = [CountedEnergy(elbow), CountedEnergy(elbow)]
    err = refused(case("test_two_monitors_with_one_name"), ej.simulate, elbow, 0.01, monitors=monitors)
    assert err.name == "monitors" and err.value == "sigma"
    assert [m.calls for m in monitors] == [0, 0]  # refused before the first sample
    # the same two with their own names run, each updated once per sample
    monitors = [CountedEnergy(elbow), CountedEnergy(elbow, name="sigma_b")]
    res = ej.simulate(elbow, 0.01, monitors=monitors)
    assert [m.calls for m in monitors] == [11, 11]
    np.testing.assert_array_equal(res.signals["sigma"], res.signals["sigma_b"])


# ------------------------------------------------------------------ 2. overflowing samples
MONITORS = {
    "energy": lambda r: EnergyResidual(r),
    "momentum-link": lambda r: MomentumResidual(r, variant="link"),
    "momentum-total": lambda r: MomentumResidual(r, variant="total"),
}


def _same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if a[key] is None or b[key] is None:
            assert a[key] is None and b[key] is None, key
        else:
            np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)


@pytest.mark.parametrize("rows", [None, 3], ids=["single", "batch"])
@pytest.mark.parametrize("kind", list(MONITORS))
@pytest.mark.parametrize("first", [True, False], ids=["first sample", "later sample"])
def test_a_sample_that_overflows_changes_nothing(elbow, kind, rows, first):
    ms = measurements(elbow)
    feed = [ms[k] if rows is None else batch(ms[k], rows) for k in range(len(ms))]
    zero = np.zeros(3) if rows is None else np.zeros((rows, 3))
    mon, ref = MONITORS[kind](elbow), MONITORS[kind](elbow)
    if not first:
        for m in (mon, ref):
            m.update(feed[0].t, feed[0], zero)
    k = 0 if first else 1
    big = dataclasses.replace(feed[k], dq=np.full_like(feed[k].dq, 1e155))  # finite; dq^T M dq overflows
    assert np.all(np.isfinite(big.dq))
    before = mon.snapshot()
    err = refused(case("test_a_sample_that_overflows_changes_nothing"), mon.update, big.t, big, zero)
    assert err.field == "measurement"
    _same_state(mon.snapshot(), before)
    # the next valid samples give finite output, equal to a monitor that never saw the refused one
    for j in range(k, len(feed)):
        out, want = mon.update(feed[j].t, feed[j], zero), ref.update(feed[j].t, feed[j], zero)
        assert np.all(np.isfinite(out))
        np.testing.assert_array_equal(out, want)
    _same_state(mon.snapshot(), ref.snapshot())


# ------------------------------------------------------------------ 3. external torques
@pytest.mark.parametrize(
    "returned, detail",
    [(np.full(3, np.nan), "non-finite torque"), (np.zeros(2), "shape (2,), expected (3,)"), (None, "expected (3,): None")],
    ids=["nan", "shape", "none"],
)
def test_a_bad_external_torque_names_the_function_and_the_time(elbow, returned, detail):
    calls = []

    def push_at_half(t, q):
        calls.append(t)
        return np.zeros(3) if t < 0.005 else returned

    err = refused(
        case("test_a_bad_external_torque_names_the_function_and_the_time"), ej.simulate, elbow, 0.01, external=push_at_half
    )
    msg = str(err)
    assert "push_at_half" in msg and detail in msg and "plant step" not in msg
    assert err.time == calls[-1] >= 0.005 and err.time == pytest.approx(0.005, abs=1e-4)
    assert msg.startswith(f"at t = {err.time:.6g} s")


# ------------------------------------------------------------------ 4. checks before the simulation
def test_a_negative_threshold_is_refused_before_the_run(elbow):
    traj = WatchedTrajectory(report_joint_trajectory(np.arange(201) * 1e-3))
    err = refused(case("test_a_negative_threshold_is_refused_before_the_run"), ej.run_study, elbow, traj, threshold=-1)
    assert err.name == "monitor.threshold" and err.value == -1
    assert traj.q_reads == 0  # no controller built, nothing simulated


def test_a_negative_scenario_threshold_is_refused_in_prepare_run():
    traj = WatchedTrajectory(report_joint_trajectory(np.arange(201) * 1e-3))
    s = SCENARIOS["ideal"]
    bad = s.with_(duration=0.2, trajectory=traj, phases=(), monitor=dataclasses.replace(s.monitor, threshold=-0.5))
    err = refused(case("test_a_negative_scenario_threshold_is_refused_in_prepare_run"), prepare_run, bad)
    assert err.value == -0.5 and traj.q_reads == 0


def test_a_trajectory_shorter_than_the_run(elbow):
    traj = report_joint_trajectory(np.arange(101) * 1e-3)  # 0.1 s
    controller = CountedController(ej.MotorPDController(elbow, traj))
    monitor = CountedEnergy(elbow)
    err = refused(
        case("test_a_trajectory_shorter_than_the_run"),
        ej.simulate, elbow, 0.2, elbow.equilibrium_state(traj.q[0]), controller=controller, monitors=[monitor],
    )
    assert err.name == "duration" and err.value == 0.2
    assert controller.calls == 0 and monitor.calls == 0
    ej.simulate(elbow, 0.1, elbow.equilibrium_state(traj.q[0]), controller=controller, monitors=[monitor])
    assert controller.calls == monitor.calls == 101  # the trajectory's own length runs


def _one_line_exit_2(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("elasticjoint: error:") and err.count("\n") == 1
    return err


def test_doc_that_is_a_directory_or_unwritable(tmp_path, capsys):
    out = tmp_path / "out"
    err = _one_line_exit_2(capsys, ["reproduce", "--case", "ideal", "--quiet", "--out", str(out), "--doc", str(tmp_path)])
    r = case("test_doc_that_is_a_directory_or_unwritable", 0)
    assert r.error.__name__ == "ParameterError" and r.excerpt in err and f"--doc={str(tmp_path)!r}" in err
    assert not out.exists()  # nothing simulated, written, nor created
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where a folder should be")
    doc = blocker / "docs" / "REPRODUCTION.md"
    err = _one_line_exit_2(capsys, ["reproduce", "--case", "ideal", "--quiet", "--out", str(out), "--doc", str(doc)])
    r = case("test_doc_that_is_a_directory_or_unwritable", 1)
    assert r.excerpt in err and f"--doc={str(blocker / 'docs')!r}" in err
    assert not out.exists() and blocker.read_text() == "a file where a folder should be"


# ------------------------------------------------------------------ 5. the command line
def test_out_that_is_a_file(tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("keep me")
    err = _one_line_exit_2(capsys, ["reproduce", "--case", "ideal", "--quiet", "--out", str(out)])
    assert case("test_out_that_is_a_file").excerpt in err and f"--out={str(out)!r}" in err
    assert out.read_text() == "keep me" and files_under(tmp_path) == [out]


@pytest.fixture(scope="module")
def small_log(elbow, tmp_path_factory) -> Path:
    """A 20 ms run's CSV log, with the energy residual's sigma."""
    res = ej.simulate(elbow, 0.02, monitors=[EnergyResidual(elbow)])
    return res.to_csv(tmp_path_factory.mktemp("log") / "run.csv")


def test_replay_into_a_directory(small_log, tmp_path, capsys):
    target = tmp_path / "html"
    target.mkdir()
    err = _one_line_exit_2(capsys, ["replay", str(small_log), "--html", str(target), "--threshold", "2"])
    assert case("test_replay_into_a_directory").excerpt in err and repr(str(target)) in err
    assert files_under(target) == []
    assert main(["replay", str(small_log), "--html", str(target / "run.html"), "--threshold", "2"]) == 0
    assert files_under(target) == [target / "run.html"]


def test_document_on_a_missing_file(tmp_path, capsys):
    missing, output = tmp_path / "summary.json", tmp_path / "REPRODUCTION.md"
    err = _one_line_exit_2(capsys, ["document", str(missing), "--output", str(output)])
    assert case("test_document_on_a_missing_file").excerpt in err and repr(str(missing)) in err
    assert files_under(tmp_path) == []


@pytest.mark.parametrize(
    "argv, value",
    [(["reproduce", "--speed", "-1"], "'-1'"), (["replay", "log.csv", "--html", "x.html", "--fps", "0"], "'0'")],
    ids=["speed", "fps"],
)
def test_speed_and_fps_must_be_positive(argv, value, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert f"{value} {case('test_speed_and_fps_must_be_positive').excerpt}" in err
    assert files_under(tmp_path) == []


# ------------------------------------------------------------------ 6. replay
@pytest.mark.parametrize("column", ["sigma", "collision"])
@pytest.mark.parametrize("bad", ["nan", "empty"])
def test_replay_refuses_nan_or_empty_detector_rows(small_log, tmp_path, column, bad):
    df = pd.read_csv(small_log)
    df["collision"] = (df["sigma"].abs() > 2.0).astype(float)
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    row = 7  # the 7th data row, t = 0.006 s
    fields = lines[row].split(",")
    fields[header.index(column)] = "nan" if bad == "nan" else ""
    lines[row] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    err = refused(case("test_replay_refuses_nan_or_empty_detector_rows"), load_replay_data, path, 3, threshold=2.0)
    assert f"column {column} is empty or not finite" in str(err) and "first data row 7 (t = 0.006 s)" in str(err)
    assert err.missing == [column]


def test_a_truncated_csv_names_its_row(small_log, tmp_path):
    text = small_log.read_text()
    lines = text.splitlines(keepends=True)
    cut = len("".join(lines[:12])) + lines[12].index(",", 10)  # inside data row 12 (lines[0] is the header)
    path = tmp_path / "cut.csv"
    path.write_text(text[:cut] + "\n" + "".join(lines[13:]))  # a short row 12, then the rest
    err = refused(case("test_a_truncated_csv_names_its_row"), ej.SimulationResult.read_csv, path)
    assert err.row == 12 and "row 12" in str(err)
    path.write_text(text[:cut])  # the file ends inside row 12
    err = refused(case("test_a_truncated_csv_names_its_row"), ej.SimulationResult.read_csv, path)
    assert err.row == 12


# ------------------------------------------------------------------ 7. smaller
@pytest.mark.parametrize("length", [0, 7, 13])
def test_state_from_a_vector_of_the_wrong_length(length):
    err = refused(case("test_state_from_a_vector_of_the_wrong_length"), ej.State.from_vector, np.zeros(length))
    assert err.value == (length,)
    assert ej.State.from_vector(np.arange(12.0)).dtheta.tolist() == [9.0, 10.0, 11.0]


def test_seeds_must_be_integers():
    r = case("test_seeds_must_be_integers")
    err = refused(r, ej.SensorModel, seed="abc")
    assert err.name == "seed" and err.value == "abc" and "seed='abc'" in str(err)
    err = refused(r, ej.OriginalModelNoise, seed=-1)
    assert err.value == -1 and "seed=-1" in str(err)
    assert ej.SensorModel(seed=np.int64(3)).seed == 3


def test_a_misspelt_load_robot_keyword():
    err = refused(case("test_a_misspelt_load_robot_keyword"), ej.load_robot, "elbow3r", motor_inertai=1)
    assert err.value == ["motor_inertai"] and "'motor_inertia'" in str(err)  # the allowed ones are listed


def test_integer_times_are_accepted_and_bools_refused(elbow):
    ms = measurements(elbow, 3)
    for make in MONITORS.values():
        mon, ref = make(elbow), make(elbow)
        for k in range(3):
            out = mon.update(np.int64(k), ms[k], np.zeros(3))  # times 0, 1, 2 s
            np.testing.assert_array_equal(out, ref.update(float(k), ms[k], np.zeros(3)))
        fresh = make(elbow)
        err = refused(case("test_integer_times_are_accepted_and_bools_refused"), fresh.update, True, ms[0], np.zeros(3))
        assert err.field == "t" and fresh.snapshot()["t"] is None


def test_a_urdf_without_a_moving_joint(tmp_path):
    path = tmp_path / "still.urdf"
    path.write_text(
        '<?xml version="1.0"?><robot name="still"><link name="base"/>'
        '<joint name="bolt" type="fixed"><parent link="base"/><child link="plate"/></joint>'
        '<link name="plate"><inertial><mass value="1"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link></robot>'
    )
    err = refused(case("test_a_urdf_without_a_moving_joint"), ej.ElasticRobot.from_urdf, path,
                  motor_inertia=0.1, joint_stiffness=1e3)
    assert "'still'" in str(err) and str(path) in str(err) and err.source == path


def test_duplicate_contact_labels():
    a = ej.PointForce("tool_tip", (1.0, 0.0, 0.0), 0.1, 0.2, label="A")
    b = ej.PointForce("link3", (0.0, 1.0, 0.0), 0.3, 0.4, label="A")
    err = refused(case("test_duplicate_contact_labels"), ej.ContactSchedule, [a, b])
    assert err.value == ["A"]
    assert len(ej.ContactSchedule([a, dataclasses.replace(b, label="B")])) == 2


def test_a_diverging_sampled_motor_loop(elbow):
    traj = report_joint_trajectory(np.arange(101) * 1e-3)
    # joint 3: B = 0.1199 kg m^2, T = 1 ms: K_D T / B = 240 * 1e-3 / 0.1199 = 2.0017 >= 2
    assert 240.0 * 1e-3 / elbow.motor_inertia[2] >= 2.0 > 239.0 * 1e-3 / elbow.motor_inertia[2]
    err = refused(case("test_a_diverging_sampled_motor_loop"), ej.MotorPDController, elbow, traj, ej.ControlGains(kd=240))
    assert err.name == "kd" and err.value == 240
    ej.MotorPDController(elbow, traj, ej.ControlGains(kd=239))  # just below: accepted


def test_a_torque_over_twice_the_effort_limit_is_warned_and_recorded(elbow):
    r = case("test_a_torque_over_twice_the_effort_limit_is_warned_and_recorded")
    with pytest.warns(r.error) as record:
        res = ej.simulate(elbow, 0.01, tau_m=np.array([170.0, 0.0, 0.0]))  # 2.125 times 80 Nm
    (msg,) = [str(w.message) for w in record if issubclass(w.category, RuntimeWarning)]
    assert r.excerpt in msg and "reached 170 Nm on joint 'joint1', 2.12 times" in msg
    assert res.metadata["warnings"] == [msg.removeprefix("elbow3r: ")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = ej.simulate(elbow, 0.01, tau_m=np.array([159.0, 0.0, 0.0]))  # under twice the limit
    assert "warnings" not in quiet.metadata


def test_every_record_points_at_a_test_that_exists():
    import ast

    root = Path(__file__).parents[1]
    for record in BAD_INPUTS:
        path, name = record.test_id.split("::")
        tree = ast.parse((root / path).read_text())
        names = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        assert name in names, record.test_id
    assert len({r.name for r in BAD_INPUTS}) == len(BAD_INPUTS)


def test_the_committed_table_is_up_to_date():
    import importlib.util

    root = Path(__file__).parents[1]
    spec = importlib.util.spec_from_file_location("_bad_input_table", root / "tests" / "bad_input_table.py")
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    text = table.render()
    assert text.count("\n| ") == len(BAD_INPUTS) + 2  # the header, its rule and one row per record
    assert (root / "docs" / "BAD_INPUT.md").read_text() == text, (
        "docs/BAD_INPUT.md is out of date: python tests/bad_input_table.py --write docs/BAD_INPUT.md"
    )
