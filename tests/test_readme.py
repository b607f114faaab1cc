"""The README's Python examples run as written, and its commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

README = Path(__file__).parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_examples_run(tmp_path, monkeypatch):
    blocks = python_blocks()
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "README.md[api]", "exec"), namespace)
    run = namespace["run"]
    assert run.t[-1] == 2.0
    log = pd.read_csv(tmp_path / "run.csv")  # the log written: one row per sample, the run's columns
    assert len(log) == run.t.size == 2001
    assert list(log.columns[:4]) == ["t", "q_1", "q_2", "q_3"] and {"energy", "sigma"} <= set(log.columns)
    np.testing.assert_allclose(log["t"], run.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log["sigma"], run.signals["sigma"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(log["q_2"], run.q[:, 1], rtol=1e-9, atol=1e-12)
    # the 5 Nm push from t = 1 s is seen by the energy residual, nothing before it
    sigma = run.signals["sigma"]
    assert np.abs(sigma[run.t < 1.0]).max() < 0.05
    assert np.abs(sigma[run.t > 1.0]).max() > 2.0
    exec(compile(blocks[1], "README.md[robot]", "exec"), namespace)
    study = namespace["run"]
    (detection,) = study.contacts
    assert detection.detected and detection.detection_delay <= 0.005


def test_readme_commands():
    text = README.read_text()
    assert 'pip install -e ".[test]" && pytest' in text
    assert "pip install -e . && elasticjoint reproduce --out out" in text
    ci = (Path(__file__).parents[1] / ".ci" / "run").read_text()
    assert "README.md" in ci and "pytest" in ci
