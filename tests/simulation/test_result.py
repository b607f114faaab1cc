"""Tests of a run's log files (elasticjoint.simulation.result): Parquet and CSV through pyarrow, read back
bit for bit, and the errors on files that are not logs.

The run is 0.2 s of the 3R elbow held at rest with a 5 Nm joint-2 torque from 0.1 s on (the
README's "API in ten lines", shorter), logged with the energy residual sigma and a 3-vector
signal r; further columns of other types (int8, int16, NaN/-0/inf floats, a 2-wide vector)
and numpy values in the metadata are added to it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import elasticjoint as ej
from elasticjoint.errors import ElasticJointError, LogError, LogFormatError, ParameterError
from elasticjoint.monitors import EnergyResidual
from elasticjoint.simulation.result import (
    HEADER_KEY,
    STATE_COLUMNS,
    SimulationResult,
    read_log,
    read_log_columns,
    read_log_header,
)

ARRAYS = ("t", *STATE_COLUMNS, "energy")


class Vector:
    """A 3-vector signal: the time, the commanded joint-2 torque and a negative zero."""

    name = "r"

    def update(self, t: float, measurement: ej.Measurement, tau_m: np.ndarray) -> np.ndarray:
        return np.array([t, tau_m[1], -0.0])


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    robot = ej.load_robot("elbow3r")
    state = robot.equilibrium_state([np.pi / 2, -0.823, 1.982])
    res = ej.simulate(
        robot,
        0.2,
        state,
        tau_m=robot.gravity(state.q),
        monitors=[EnergyResidual(robot, gain=900.0, friction=robot.motor_friction), Vector()],
        external=lambda t, q: np.array([0.0, 5.0, 0.0]) if t > 0.1 else np.zeros(3),
    )
    sigma = res.signals["sigma"]
    on = np.abs(sigma) > np.quantile(np.abs(sigma), 0.8)
    gap = np.arange(res.t.size) * 0.1
    gap[::3] = np.nan
    gap[[1, 2, 4, 5]] = [-0.0, np.inf, -np.inf, 5e-324]
    columns = {
        "collision": on.astype(np.int8),
        "isolated_link": np.where(on, 2, -1).astype(np.int16),
        "gap": gap,
        "F_hat": np.column_stack([sigma * 3.0, -sigma / 7.0]),
        "force": np.where(res.t > 0.1, 5.0, 0.0),  # whole numbers in a float column
    }
    for arr in columns.values():
        arr.setflags(write=False)
    metadata = {
        "scenario": "probe",
        "gain": np.float64(900.0),
        "steps": np.int64(200),
        "q0": np.array([np.pi / 2, -0.823, 1.982]),
        "labels": ("B", "D"),
        "nested": {"flag": np.bool_(True), "path": None},
    }
    return dataclasses.replace(res, columns=columns, metadata=metadata, wall_time=0.125)


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Same type, shape and bytes (NaN payloads and the sign of zero included)."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


# ---------------------------------------------------------------- Parquet


def test_parquet_round_trip_is_bit_identical(result, tmp_path):
    path = result.to_parquet(tmp_path / "sub" / "run.parquet")
    assert path == tmp_path / "sub" / "run.parquet" and path.is_file()
    back = SimulationResult.read_parquet(path)
    for name in ARRAYS:
        assert same(getattr(back, name), getattr(result, name)), name
        assert not getattr(back, name).flags.writeable, name
    assert back.q.shape == (201, 3)
    assert list(back.signals) == ["sigma", "r"] and back.signals["r"].shape == (201, 3)
    assert list(back.columns) == ["collision", "isolated_link", "gap", "F_hat", "force"]
    for mapping, original in ((back.signals, result.signals), (back.columns, result.columns)):
        for name, arr in mapping.items():
            assert same(arr, original[name]), name
            assert not arr.flags.writeable, name
    assert back.columns["collision"].dtype == np.int8 and back.columns["isolated_link"].dtype == np.int16
    assert back.columns["collision"].sum() == result.columns["collision"].sum() > 0
    assert np.signbit(back.signals["r"][:, 2]).all()
    assert (back.robot_name, back.joint_names) == ("elbow3r", ("joint1", "joint2", "joint3"))
    assert (back.plant_step, back.control_period, back.wall_time) == (1e-4, 1e-3, 0.125)
    assert back.metadata == {
        "scenario": "probe",
        "gain": 900.0,
        "steps": 200,
        "q0": [np.pi / 2, -0.823, 1.982],
        "labels": ["B", "D"],
        "nested": {"flag": True, "path": None},
    }
    assert type(back.metadata["steps"]) is int
    assert list(back.column_arrays()) == list(result.column_arrays())


def test_parquet_schema_carries_types_units_and_layout(result, tmp_path):
    path = result.to_parquet(tmp_path / "run.pq")
    schema = pq.read_schema(path)
    assert schema.names == list(result.column_arrays())
    assert len(schema.names) == 1 + 7 * 3 + 1 + 4 + 6
    types = {f.name: str(f.type) for f in schema}
    assert types["t"] == types["r_3"] == types["F_hat_2"] == "double"
    assert (types["collision"], types["isolated_link"]) == ("int8", "int16")
    header = json.loads(schema.metadata[HEADER_KEY])
    assert header == read_log_header(path)
    assert (header["format"], header["version"]) == ("elasticjoint-log", 1)
    assert header["units"] == {
        "t": "s",
        "q": "rad",
        "dq": "rad/s",
        "theta": "rad",
        "dtheta": "rad/s",
        "tau_m": "Nm",
        "tau_J": "Nm",
        "tau_ext": "Nm",
        "energy": "J",
    }
    assert header["signals"] == [{"name": "sigma", "width": None}, {"name": "r", "width": 3}]
    assert header["columns"][3] == {"name": "F_hat", "width": 2}
    assert header["joint_names"] == ["joint1", "joint2", "joint3"]
    # any Parquet reader sees the log's columns
    pd.testing.assert_frame_equal(pd.read_parquet(path), result.to_dataframe(), check_exact=True)


def test_parquet_without_header_reads_like_csv(result, tmp_path):
    path = tmp_path / "plain.parquet"
    result.to_dataframe().to_parquet(path)
    assert read_log_header(path) is None
    back = read_log(path)
    assert same(back.q, result.q) and same(back.energy, result.energy)
    assert (back.robot_name, back.joint_names, back.metadata, back.signals) == ("", (), {}, {})
    assert list(back.columns)[:3] == ["sigma", "r_1", "r_2"]
    assert same(back.columns["collision"], result.columns["collision"])  # Parquet keeps the int8


def test_parquet_refuses_metadata_it_cannot_write(result, tmp_path):
    bad = dataclasses.replace(result, metadata={"scenario": "x", "robot": object()})
    with pytest.raises(ParameterError) as err:
        bad.to_parquet(tmp_path / "bad.parquet")
    assert err.value.name == "metadata" and "object" in str(err.value)
    assert not (tmp_path / "bad.parquet").exists()


@pytest.mark.parametrize(
    ("columns", "name", "text"),
    [
        ({"q_2": np.zeros(201)}, "columns['q_2']", "names the log column 'q_2'"),
        ({"r": np.zeros((201, 1))}, "columns['r']", "'r_1' of 'r'"),
        ({"short": np.zeros(200)}, "columns['short']", "N = 201 samples"),
        ({"label": np.array(["a"] * 201)}, "columns['label']", "numeric"),
    ],
)
def test_writers_refuse_columns_that_are_not_a_log(result, tmp_path, columns, name, text):
    bad = dataclasses.replace(result, columns=columns)
    for write, suffix in ((bad.to_parquet, "parquet"), (bad.to_csv, "csv")):
        with pytest.raises(ParameterError) as err:
            write(tmp_path / f"bad.{suffix}")
        assert err.value.name == name and text in str(err.value)
        assert not (tmp_path / f"bad.{suffix}").exists()


# ---------------------------------------------------------------- CSV


def test_csv_round_trip_gives_the_same_floats(result, tmp_path):
    back = SimulationResult.read_csv(result.to_csv(tmp_path / "run.csv"))
    for name in ARRAYS:
        assert same(getattr(back, name), getattr(result, name)), name
        assert not getattr(back, name).flags.writeable, name
    original = result.column_arrays()
    read = back.column_arrays()
    assert list(read) == list(original)
    for name, arr in original.items():  # a CSV has no types: every number reads as float64
        assert same(read[name], np.asarray(arr, dtype=np.float64)), name
    gap = back.columns["gap"]
    assert np.isnan(gap[::3]).all() and np.isnan(gap).sum() == 67
    assert np.signbit(gap[1]) and gap[1] == 0.0 and gap[2] == np.inf and gap[5] == 5e-324
    assert np.signbit(back.columns["r_3"]).all()
    # what a CSV does not carry: defaults, and no signal or vector layout
    assert (back.robot_name, back.joint_names, back.wall_time, back.metadata) == ("", (), 0.0, {})
    assert math.isnan(back.plant_step) and math.isnan(back.control_period)
    assert back.signals == {} and back.columns["sigma"].shape == (201,)
    assert back.columns["collision"].dtype == np.float64


def test_csv_file_is_plain_text_pandas_reads(result, tmp_path):
    path = result.to_csv(tmp_path / "run.csv")
    names = list(result.column_arrays())
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == names and len(rows) == 202
    assert all(len(row) == len(names) for row in rows)
    gap = names.index("gap")
    assert [row[gap] for row in rows[1:7]] == ["", "-0", "inf", "", "-inf", "5e-324"]
    assert {row[names.index("collision")] for row in rows[1:]} == {"0", "1"}  # integers as integers
    t = np.array([float(row[0]) for row in rows[1:]])
    assert same(t, result.t)
    df = pd.read_csv(path)
    assert list(df.columns) == names
    pd.testing.assert_frame_equal(df, result.to_dataframe(), check_dtype=False, rtol=1e-15, atol=1e-300)


def test_read_log_dispatches_on_the_suffix(result, tmp_path):
    assert read_log(result.to_parquet(tmp_path / "a.parquet")).robot_name == "elbow3r"
    assert read_log(result.to_parquet(tmp_path / "a.PQ")).signals["r"].shape == (201, 3)
    from_csv = read_log(result.to_csv(tmp_path / "a.csv"))
    assert from_csv.robot_name == "" and same(from_csv.tau_J, result.tau_J)


# ---------------------------------------------------------------- bad files


def check_log_error(err: pytest.ExceptionInfo, path, *words: str) -> None:
    assert isinstance(err.value, LogFormatError) and isinstance(err.value, ElasticJointError)
    assert err.value.path == path
    assert repr(str(path)) in str(err.value)
    for word in words:
        assert word in str(err.value)


def test_unknown_suffix(result, tmp_path):
    path = tmp_path / "run.json"
    path.write_text("{}")
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "'.json'", ".parquet", ".csv")
    with pytest.raises(ParameterError, match="'xml'"):
        read_log_columns(result.to_csv(tmp_path / "a.csv"), format="xml")


@pytest.mark.parametrize("name", ["nope.parquet", "nope.csv"])
def test_missing_file(tmp_path, name):
    with pytest.raises(LogError) as err:
        read_log(tmp_path / name)
    check_log_error(err, tmp_path / name, "not found")
    assert err.value.missing == [str(tmp_path / name)]


def test_parquet_without_t(tmp_path):
    path = tmp_path / "no_t.parquet"
    pq.write_table(pa.table({"q_1": [0.0, 1.0], "energy": [1.0, 2.0]}), path)
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "no time column t")
    assert err.value.missing == ["t"]


def test_parquet_lacking_columns_its_header_names(result, tmp_path):
    path = result.to_parquet(tmp_path / "run.parquet")
    table = pq.read_table(path)
    pq.write_table(table.drop_columns(["tau_J_2", "r_3"]), path)
    with pytest.raises(LogError) as err:
        SimulationResult.read_parquet(path)
    check_log_error(err, path, "tau_J_2, r_3")
    assert err.value.missing == ["tau_J_2", "r_3"]


def test_parquet_header_of_a_newer_version(result, tmp_path):
    path = result.to_parquet(tmp_path / "run.parquet")
    table = pq.read_table(path)
    header = json.loads(table.schema.metadata[HEADER_KEY]) | {"version": 2}
    pq.write_table(table.replace_schema_metadata({HEADER_KEY: json.dumps(header)}), path)
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "version 2")


def test_file_that_is_not_parquet(result, tmp_path):
    path = tmp_path / "run.parquet"
    path.write_bytes(result.to_csv(tmp_path / "run.csv").read_bytes())
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "not a readable Parquet file")


def test_truncated_csv(result, tmp_path):
    path = result.to_csv(tmp_path / "run.csv")
    text = path.read_text()
    cut = text.index(",", len(text) // 2)  # in the middle of a row
    path.write_text(text[:cut])
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "not a readable CSV log", "without a line end")
    assert err.value.row == text[:cut].count("\n")  # the row it ends inside


def test_csv_with_a_text_column_or_without_state(result, tmp_path):
    df = result.to_dataframe()
    df["note"] = "x"
    path = tmp_path / "note.csv"
    df.to_csv(path, index=False)
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "'note'", "not numeric")
    path = tmp_path / "partial.csv"
    result.to_dataframe().drop(columns=["dtheta_3", "energy"]).to_csv(path, index=False)
    with pytest.raises(LogError) as err:
        read_log(path)
    check_log_error(err, path, "dtheta_3, energy")
    assert err.value.missing == ["dtheta_3", "energy"]
    path.write_text("t,x\n0,1\n")
    with pytest.raises(LogError) as err:
        read_log(path)
    assert err.value.missing == ["q_1"]


def test_a_csv_cut_inside_its_last_number_is_refused_not_read_as_another(result, tmp_path):
    # "...,-0.4634|3472" read as -0.4634 before: every field is there, only the line end is missing
    path = result.to_csv(tmp_path / "run.csv")
    text = path.read_text()
    rows = text.count("\n") - 1
    path.write_text(text[:-4])  # the last row's last number loses 3 digits and the line end
    with pytest.raises(LogError) as err:
        read_log(path)
    assert err.value.row == rows and f"row {rows}" in str(err.value) and "without a line end" in str(err.value)
    path.write_text(text)  # the whole file reads
    assert read_log(path).t.size == rows
