"""Tests of elasticjoint.logs: column names, segments at gaps and NaN rows, refused logs, chunking."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from elasticjoint.errors import LogError
from elasticjoint.logs.reader import LogReader, parse_column_map, resolve_columns

DATA = Path(__file__).parents[1] / "data"
EXCERPT = DATA / "iiwa14_J2_chirp_excerpt.csv.gz"


def _log(tmp_path: Path, t, n: int = 2, style: str = "{s}_{j1}", name: str = "log.csv", nan_rows=()) -> Path:
    t = np.asarray(t, dtype=float)
    cols: dict[str, np.ndarray] = {"t": t}
    for s in ("q", "dq", "tau_J"):
        for j in range(n):
            cols[style.format(s=s, j1=j + 1, j0=j)] = np.sin(t * (j + 1)) + (0.0 if s == "q" else 1.0)
    df = pd.DataFrame(cols)
    for k in nan_rows:
        df.iloc[k, 1] = np.nan
    path = tmp_path / name
    if name.endswith(".parquet"):
        df.to_parquet(path)
    else:
        df.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("style", ["{s}{j1}", "{s}_{j1}", "{s}[{j0}]", "{s}_{j0}"])
def test_every_index_style_gives_the_joints_in_order(style):
    names = ["t"] + [style.format(s="q", j1=j + 1, j0=j) for j in reversed(range(3))]
    time_col, found = resolve_columns(names, 3)
    assert time_col == "t"
    assert found["q"] == tuple(style.format(s="q", j1=j + 1, j0=j) for j in range(3))
    assert "dq" not in found


def test_dq_does_not_match_q_and_tau_J_d_does_not_match_tau_J():
    names = ["t", "dq1", "dq2", "tau_J_d1", "tau_J_d2", "tau_J1", "tau_J2"]
    _, found = resolve_columns(names, 2)
    assert set(found) == {"dq", "tau_J_d", "tau_J"}
    assert found["tau_J"] == ("tau_J1", "tau_J2")


def test_a_column_map_renames_a_signal():
    _, found = resolve_columns(["t", "tau_measured_raw1", "tau_measured_raw2"], 2, parse_column_map("tau_J=tau_measured_raw"))
    assert found["tau_J"] == ("tau_measured_raw1", "tau_measured_raw2")
    with pytest.raises(LogError, match="unknown signal 'torque'"):
        parse_column_map("torque=x")


def test_wrong_joint_count_is_refused_naming_both(tmp_path):
    path = _log(tmp_path, np.arange(10) * 1e-3, n=3)
    with pytest.raises(LogError, match="the log has 3 joints .* the robot has 7"):
        LogReader(path, 7)


def test_time_going_backwards_is_refused_with_its_row(tmp_path):
    t = np.arange(20) * 1e-3
    t[12] = t[10]
    path = _log(tmp_path, t)
    with pytest.raises(LogError, match="row 13") as err:
        list(LogReader(path, 2).chunks())
    assert err.value.row == 13 and err.value.column == "t"


@pytest.mark.parametrize("chunk_rows", [7, 1000])
@pytest.mark.parametrize("name", ["log.csv", "log.parquet"])
def test_gaps_and_nan_rows_split_segments_whatever_the_chunking(tmp_path, chunk_rows, name):
    t = np.r_[np.arange(30), np.arange(40, 70)] * 1e-3  # a 11 ms gap after row 30
    path = _log(tmp_path, t, name=name, nan_rows=(45, 46))
    reader = LogReader(path, 2, chunk_rows=chunk_rows)
    chunks = list(reader.chunks())
    seg = np.concatenate([c.segment for c in chunks])
    rows = np.concatenate([c.row for c in chunks])
    assert seg.size == 58 and 46 not in rows and 47 not in rows
    assert np.unique(seg).tolist() == [0, 1, 2]
    report = reader.scan
    assert [g.kind for g in report.gaps] == ["gap", "nan"]
    assert report.gaps[0].row == 31 and report.gaps[0].duration == pytest.approx(0.011)
    assert report.gaps[1].row == 46 and report.gaps[1].rows == 2
    assert [s[2] for s in report.segments] == [30, 15, 13]
    assert report.median_period == pytest.approx(1e-3)


def test_the_iiwa_excerpt_reads_with_its_sign_and_one_gap():
    reader = LogReader(EXCERPT, 7, columns="tau_J=tau_measured_raw", torque_sign=-1)
    chunks = list(reader.chunks())
    raw = pd.read_csv(EXCERPT)
    tau = np.vstack([c.signals["tau_J"] for c in chunks])
    np.testing.assert_array_equal(tau, -raw[[f"tau_measured_raw{j}" for j in range(1, 8)]].to_numpy())
    assert reader.signals == ("q", "dq", "tau_J")
    assert len(reader.scan.gaps) == 1 and reader.scan.gaps[0].start == pytest.approx(2.923)


def test_a_log_cut_inside_its_last_number_is_refused_with_the_row(tmp_path):
    path = _log(tmp_path, np.arange(20) * 1e-3)
    text = path.read_text()
    path.write_text(text[:-3])  # the last row's last number cut after a digit, no line end
    with pytest.raises(LogError, match="row 20") as err:
        LogReader(path, 2)
    assert err.value.row == 20 and "without a line end" in str(err.value)
    path.write_text(text)
    assert sum(len(c) for c in LogReader(path, 2).chunks()) == 20
