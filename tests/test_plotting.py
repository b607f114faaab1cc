"""Tests of elasticjoint.plotting: panels, plotted data, the eps band, PNG writing, lazy import."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402

from elasticjoint.errors import ParameterError  # noqa: E402
from elasticjoint.experiments import SCENARIOS, ScenarioRun, run_scenario  # noqa: E402
from elasticjoint.plotting import (  # noqa: E402
    FIGURES,
    ZOOM_WINDOWS,
    measurements,
    plot_elastic_torque,
    plot_friction_compare,
    plot_friction_zoom,
    plot_overview,
    plot_tool_tip,
    write_figures,
)

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(scope="module")
def run() -> ScenarioRun:
    """The ideal case cut to 4 s: phase A, the first second of B (3-6 s); C to H lie beyond the data."""
    return run_scenario(SCENARIOS["ideal"].with_(duration=4.0))


@pytest.fixture(scope="module")
def sweep_run() -> ScenarioRun:
    """D_v = 0.8 to 6.5 s: logs sigma_report and covers the first window of Fig. 18."""
    return run_scenario(SCENARIOS["friction-sweep-0.8"].with_(duration=6.5))


def _line(ax, gid):
    found = [ln for ln in ax.get_lines() if ln.get_gid() == gid]
    assert len(found) == 1, f"expected one line with gid {gid!r}, found {len(found)}"
    return found[0]


def _labelled(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def test_overview_panels_and_data(run):
    fig = plot_overview(run)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2
    ax_f, ax_s = fig.axes
    res = run.result
    sigma = _line(ax_s, "sigma")
    np.testing.assert_array_equal(sigma.get_xdata(), res.t)
    np.testing.assert_array_equal(sigma.get_ydata(), res.signals["sigma"])
    # one force line per contact, B's magnitude is |(-30, -20, 0)| N while it acts
    forces = _labelled(ax_f)
    assert [ln.get_label()[0] for ln in forces] == ["B", "D", "F", "G"]
    fb = forces[0].get_ydata()
    assert fb.max() == pytest.approx(np.hypot(30.0, 20.0))
    assert fb[res.t < 3.0].max() == 0.0
    # detections are exactly the samples with |sigma| > eps
    det = _line(ax_s, "detections")
    np.testing.assert_array_equal(det.get_xdata(), res.t[np.abs(res.signals["sigma"]) > 2.0])
    assert det.get_xdata().size > 0  # contact B (3-4 s) is detected
    # no sigma_report in the ideal case
    assert not [ln for ln in ax_s.get_lines() if ln.get_gid() == "sigma_report"]
    assert "Fig. 5" in fig.get_suptitle() and "ideal" in fig.get_suptitle()
    assert ax_s.get_ylabel() == "σ [W]" and ax_s.get_xlabel() == "t [s]"


def test_eps_band_is_two_watts(run):
    ax_s = plot_overview(run).axes[1]
    bands = [p for p in ax_s.patches if p.get_gid() == "eps_band"]
    assert len(bands) == 1
    y0 = bands[0].get_y()
    assert (y0, y0 + bands[0].get_height()) == pytest.approx((-2.0, 2.0))
    levels = sorted(float(ln.get_ydata()[0]) for ln in ax_s.get_lines() if ln.get_gid() == "eps")
    assert levels == pytest.approx([-2.0, 2.0])


def test_phase_letters_only_inside_the_data(run):
    ax_f = plot_overview(run).axes[0]
    letters = [t.get_text() for t in ax_f.texts]
    assert letters == ["A", "B"]  # C (from 6 s) to H lie beyond the 4 s of data
    # B's letter sits in the middle of the part of B that has data, [3, 4] s
    assert ax_f.texts[1].get_position()[0] == pytest.approx(3.5)
    # one separator per phase start inside the data (B at 3 s; none at t = 0)
    seps = [ln.get_xdata()[0] for ln in ax_f.get_lines() if ln.get_label().startswith("_")]
    assert seps == [3.0]


def test_tool_tip(run):
    fig = plot_tool_tip(run)
    assert len(fig.axes) == 6
    cols = run.result.columns
    for ax, key in zip(fig.axes, ["tip_x", "tip_y", "tip_z", "tip_v_x", "tip_v_y", "tip_v_z"], strict=True):
        actual, desired = (ln for ln in _labelled(ax) if ln.get_label() in ("actual", "desired"))
        np.testing.assert_array_equal(actual.get_ydata(), cols[key])
        np.testing.assert_array_equal(
            desired.get_ydata(), cols[key.replace("tip_", "tip_d_").replace("d_v_", "vd_")]
        )
        assert desired.get_linestyle() == "--"
    assert not any(ln.get_label().startswith("measured") for ax in fig.axes for ln in ax.get_lines())
    assert "Fig. 6" in fig.get_suptitle()


def test_elastic_torque(run):
    fig = plot_elastic_torque(run, number=12)
    assert len(fig.axes) == 2
    joints = _labelled(fig.axes[0])
    assert len(joints) == 3
    for j, ln in enumerate(joints):
        np.testing.assert_array_equal(ln.get_ydata(), run.result.tau_J[:, j])
    np.testing.assert_array_equal(_line(fig.axes[1], "sigma").get_ydata(), run.result.signals["sigma"])
    assert "Fig. 12" in fig.get_suptitle()


def test_friction_compare_same_scale(run, sweep_run):
    fig = plot_friction_compare([sweep_run, run])
    assert len(fig.axes) == 4
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 2
    assert visible[0].get_ylim() == visible[1].get_ylim()
    rep = _line(visible[0], "sigma_report")
    assert rep.get_label() == "report's friction sign" and rep.get_linestyle() == "--"
    np.testing.assert_array_equal(rep.get_ydata(), sweep_run.result.signals["sigma_report"])
    np.testing.assert_array_equal(_line(visible[1], "sigma").get_ydata(), run.result.signals["sigma"])
    with pytest.raises(ParameterError):
        plot_friction_compare([])
    with pytest.raises(ParameterError):
        plot_friction_compare([run] * 5)


def test_friction_zoom_windows(run, sweep_run):
    fig = plot_friction_zoom(sweep_run, run)
    assert len(fig.axes) == 2 * len(ZOOM_WINDOWS)
    first = fig.axes[0]  # row 0, left: D_v = 0.8 in [5.9, 6.4] s
    t = sweep_run.result.t
    m = (t >= 5.9) & (t <= 6.4)
    np.testing.assert_array_equal(_line(first, "sigma").get_xdata(), t[m])
    np.testing.assert_array_equal(_line(first, "sigma").get_ydata(), sweep_run.result.signals["sigma"][m])
    np.testing.assert_array_equal(
        _line(first, "sigma_report").get_ydata(), sweep_run.result.signals["sigma_report"][m]
    )
    assert first.get_xlim() == pytest.approx((5.9, 6.4))
    # windows beyond the data say so instead of failing
    later = fig.axes[2]  # row 1, left: [15.9, 16.4] s
    assert [tx.get_text() for tx in later.texts] == ["no data"]


def test_measurements_replay_the_sensors(run):
    ideal = measurements(run)
    np.testing.assert_array_equal(ideal["tau_J"], run.result.tau_J)
    noisy = run_scenario(SCENARIOS["torque-noise"].with_(duration=1.0))
    meas = measurements(noisy)["tau_J"]
    ok = np.abs(noisy.result.tau_J) > 1.0
    rel = meas[ok] / noisy.result.tau_J[ok] - 1.0
    assert rel.size > 1000
    assert np.std(rel) == pytest.approx(0.01, rel=0.1)  # gamma = 1 %
    np.testing.assert_array_equal(measurements(noisy)["tau_J"], meas)  # repeatable


def test_write_figures(run, tmp_path):
    paths = write_figures({"ideal": run}, tmp_path / "figs")
    assert [p.name for p in paths] == ["fig05_ideal.png", "fig06_ideal_tool_tip.png"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 10_000
    assert sorted(x.name for x in (tmp_path / "figs").iterdir()) == [p.name for p in paths]
    assert write_figures({"ideal": run}, tmp_path / "none", numbers=[17, 18]) == []
    assert [p.name for p in write_figures({"ideal": run}, tmp_path / "one", numbers=[6])] == [
        "fig06_ideal_tool_tip.png"
    ]
    with pytest.raises(ParameterError):
        write_figures({"ideal": run}, tmp_path, numbers=[4])


def test_figures_table():
    assert sorted(FIGURES) == list(range(5, 19))
    for number, (stem, names, build) in FIGURES.items():
        assert stem.startswith(f"fig{number:02d}_")
        assert all(n in SCENARIOS for n in names)
        assert callable(build)
        assert (EXAMPLES / f"{stem}.py").is_file(), stem
    assert FIGURES[5][1] == ("ideal",)
    assert FIGURES[17][1] == tuple(n for n in SCENARIOS if n.startswith("friction-sweep-"))


def test_import_is_lazy():
    code = (
        "import sys, elasticjoint.plotting\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported at import time'\n"
        "from elasticjoint.experiments import SCENARIOS, run_scenario\n"
        "fig = elasticjoint.plotting.plot_overview(run_scenario(SCENARIOS['ideal'].with_(duration=0.2)))\n"
        "assert 'matplotlib' in sys.modules\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_missing_matplotlib_says_how_to_install():
    code = (
        "import sys\n"
        "sys.modules['matplotlib'] = None; sys.modules['matplotlib.figure'] = None\n"
        "from elasticjoint.plotting import plot_overview\n"
        "try:\n"
        "    plot_overview(None)\n"
        "except ImportError as exc:\n"
        "    assert 'pip install matplotlib' in str(exc), exc\n"
        "else:\n"
        "    raise SystemExit('no ImportError')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
