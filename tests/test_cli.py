"""Tests of elasticjoint.cli: ``reproduce``, ``document``, ``list`` and ``--version``.

``reproduce --case ideal`` is run once for the module. So that the full ideal
case is simulated only once per session, the CLI's ``run_scenarios`` is served
the session's cached ideal run (tests/_runs.py) — the CLI still expands the
case names, writes the CSV log and summary.json itself.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from _runs import ideal_run

from elasticjoint import __version__
from elasticjoint.cli import main

PHASE_FIELDS = ("max_abs_sigma", "detected", "first_detection", "false_positive_time", "detection_delay")


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """(return code, output dir, stdout, the names run_scenarios was asked for)."""
    import elasticjoint.reproduction.run as experiments

    out = tmp_path_factory.mktemp("reproduce")
    asked: list[str] = []
    cached = ideal_run()

    def fake_run_scenarios(names, robot=None, *, progress=False):
        asked.extend(names)
        assert list(names) == ["ideal"]
        return [cached]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(experiments, "run_scenarios", fake_run_scenarios)
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = main(["reproduce", "--case", "ideal", "--out", str(out), "--no-figures", "--quiet"])
    return rc, out, buf.getvalue(), asked


def test_reproduce_returns_0_and_writes_the_log_and_summary(reproduced):
    rc, out, stdout, asked = reproduced
    assert rc == 0
    assert asked == ["ideal"]
    assert (out / "ideal.csv").is_file() and (out / "summary.json").is_file()
    assert not list(out.glob("*.png"))  # --no-figures
    assert "ideal" in stdout and "2/4" in stdout and "summary.json" in stdout


def test_csv_has_one_row_per_monitor_sample_and_the_columns(reproduced):
    _, out, _, _ = reproduced
    df = pd.read_csv(out / "ideal.csv")
    assert len(df) == 30001
    cols = list(df.columns)
    expected_start = ["t", "q_1", "q_2", "q_3", "dq_1", "dq_2", "dq_3", "theta_1", "theta_2", "theta_3"]
    assert cols[: len(expected_start)] == expected_start
    for name in ("dtheta_3", "tau_m_1", "tau_J_2", "tau_ext_3", "energy", "sigma", "collision", "tip_x"):
        assert name in cols
    assert cols.index("energy") < cols.index("sigma")
    np.testing.assert_allclose(df["t"], np.arange(30001) * 1e-3, rtol=0, atol=1e-12)
    result = ideal_run().result
    np.testing.assert_allclose(df["sigma"], result.signals["sigma"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(df["q_2"], result.q[:, 1], rtol=1e-9)
    np.testing.assert_array_equal(df["collision"], (np.abs(result.signals["sigma"]) > 2.0).astype(int))
    assert set(df["collision"].unique()) == {0, 1}


def test_summary_json_has_the_per_phase_fields(reproduced):
    _, out, _, _ = reproduced
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases_run"] == ["ideal"]
    assert [p["letter"] for p in summary["phases"]] == ["A", "B", "C", "D", "E", "F", "FG", "G", "H"]
    case = summary["cases"]["ideal"]
    assert case["contacts_detected"] == ["B", "F"]
    for letter, row in case["phases"].items():
        for field in PHASE_FIELDS:
            assert field in row, (letter, field)
    assert case["phases"]["B"]["detected"] is True
    assert case["phases"]["B"]["detection_delay"] <= 0.005
    assert case["phases"]["D"]["detected"] is False and case["phases"]["D"]["first_detection"] is None
    assert 21.0 < case["phases"]["F"]["first_detection"] < 22.5
    assert case["phases"]["A"]["max_abs_sigma"] == pytest.approx(ideal_run().phases["A"].max_abs_sigma, rel=1e-15)


def test_unknown_case_returns_2_and_names_it(tmp_path, capsys):
    rc = main(["reproduce", "--case", "nope", "--out", str(tmp_path / "o"), "--no-figures", "--quiet"])
    assert rc == 2
    captured = capsys.readouterr()
    assert "nope" in captured.err
    assert "error" in captured.err
    assert not (tmp_path / "o").exists()


def test_document_writes_the_case_table_with_the_summarys_numbers(reproduced, tmp_path, capsys):
    _, out, _, _ = reproduced
    md = tmp_path / "docs" / "REPRODUCTION.md"
    assert main(["document", str(out / "summary.json"), "-o", str(md)]) == 0
    assert str(md) in capsys.readouterr().out
    text = md.read_text()
    case = json.loads((out / "summary.json").read_text())["cases"]["ideal"]
    assert "### `ideal`" in text
    row_b = next(line for line in text.splitlines() if line.startswith("| B | 3-6 |"))
    # max |sigma| in B, 3 significant digits + 1 for values >= 1: "8.026"
    expected = f"{case['phases']['B']['max_abs_sigma']:.4g}"
    assert expected == "8.026"
    assert f"| {expected} |" in row_b
    assert "| yes |" in row_b and "agrees" in row_b
    assert f"| {case['phases']['F']['first_detection']:.5g} |" in text  # 21.503
    assert "| `ideal` | 2/4 (B, F) |" in text


def test_list_prints_the_cases(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("ideal", "encoder-noise", "torque-noise", "no-friction-model", "friction-sweep-10"):
        assert name in out


def test_python_m_elasticjoint_version():
    proc = subprocess.run(
        [sys.executable, "-m", "elasticjoint", "--version"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"elasticjoint {__version__}"
