"""Tests of elasticjoint.plotting: panels, plotted data, the eps band, PNG writing, lazy import."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure  # noqa: E402

from elasticjoint import load_robot  # noqa: E402
from elasticjoint.errors import ParameterError  # noqa: E402
from elasticjoint.experiments import SCENARIOS, ScenarioRun, run_scenario  # noqa: E402
from elasticjoint.plotting import (  # noqa: E402
    FIGURES,
    plot_elastic_torque,
    plot_friction_compare,
    plot_friction_zoom,
    plot_ideal_trajectory,
    plot_overview,
    plot_robot,
    plot_tool_tip,
    write_figures,
)
from elasticjoint.plotting.figure import DPI, FIGSIZE  # noqa: E402
from elasticjoint.plotting.report_figures import ZOOM_WINDOWS, measurements  # noqa: E402
from elasticjoint.plotting.robot import robot_geometry  # noqa: E402
from elasticjoint.trajectories import ReportPath  # noqa: E402

EXAMPLES = Path(__file__).parents[2] / "examples"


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


def assert_png(path: Path, size_inches=FIGSIZE, dpi=DPI) -> np.ndarray:
    """A PNG of the figure's size in pixels with something drawn on it; its pixels."""
    from matplotlib.image import imread

    pixels = imread(path)
    assert pixels.shape[:2] == (round(size_inches[1] * dpi), round(size_inches[0] * dpi))
    ink = (pixels[..., :3] < 0.9).any(axis=-1)  # not near-white
    assert 0.01 < ink.mean() < 0.6, ink.mean()  # neither blank nor a filled rectangle
    return pixels


def test_write_figures(run, tmp_path):
    paths = write_figures({"ideal": run}, tmp_path / "figs")
    assert [p.name for p in paths] == ["fig05_ideal.png", "fig06_ideal_tool_tip.png"]
    for p in paths:
        assert_png(p)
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


def test_every_figure_of_the_report_has_its_script():
    """Figs. 3-18 (1 and 2 are diagrams): one examples/figNN_*.py each."""
    numbers = sorted(int(p.name[3:5]) for p in EXAMPLES.glob("fig[0-9][0-9]_*.py"))
    assert numbers == list(range(3, 19))


#: the elbow3r at the start of the report's path (t = 0), the robot of Fig. 3 [rad]
Q_START = np.array([np.pi / 2, -0.8230, 1.9823])


@pytest.fixture(scope="module")
def elbow():
    return load_robot("elbow3r")


def _gid_lines(ax, prefix):
    return {(ln.get_gid() or "")[len(prefix):]: ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith(prefix)}


def test_robot_figure_draws_the_links_between_the_joints(elbow):
    fig = plot_robot(elbow, Q_START, kind="collision")
    (ax,) = fig.axes
    axes = _gid_lines(ax, "axis:")
    assert sorted(axes) == ["link1_0", "link2_0", "link3_0"]
    # each link cylinder runs from its joint to the next (link 1 from the base), as Pinocchio places them
    chain = {"link1_0": ("base_link", "link2"), "link2_0": ("link2", "link3"), "link3_0": ("link3", "tool_tip")}
    for name, (a, b) in chain.items():
        drawn = np.column_stack([axes[name].get_data_3d()[i] for i in range(3)])
        np.testing.assert_allclose(drawn, [elbow.point_position(Q_START, a), elbow.point_position(Q_START, b)],
                                   atol=1e-12, err_msg=name)
    # the report's closed form (x, y, z of the tool tip): the start point of eq. 15, (0, 0.5, 0.5) m
    tip = _gid_lines(ax, "tip")[""]
    np.testing.assert_allclose(np.ravel(tip.get_data_3d()), [0.0, 0.5, 0.5], atol=2e-4)
    joints = np.column_stack(_gid_lines(ax, "joints")[""].get_data_3d())
    np.testing.assert_allclose(joints[1], [0.0, 0.0, 0.5], atol=1e-12)  # joint 2 at L1 above the base
    assert ax.get_xlabel() == "x [m]" and ax.get_zlabel() == "z [m]"


def test_robot_figure_cylinders_have_the_urdf_radii(elbow):
    fig = plot_robot(elbow, Q_START)  # visual: the base disc too
    (ax,) = fig.axes
    surfaces = {c.get_gid(): c for c in ax.collections if (c.get_gid() or "").startswith("geometry:")}
    assert sorted(surfaces) == ["geometry:base_link_0", "geometry:link1_0", "geometry:link2_0", "geometry:link3_0"]
    shapes = {s["name"]: s for s in robot_geometry(elbow, Q_START)}
    radii = {"base_link_0": (0.3, 0.05), "link1_0": (0.2, 0.5), "link2_0": (0.1, 0.5), "link3_0": (0.1, 0.4)}
    for name, (radius, length) in radii.items():
        assert (shapes[name]["type"], shapes[name]["radius"], shapes[name]["length"]) == ("cylinder", radius, length)
    # the rims of link 2 drawn at 0.1 m around the segment joint 2 - joint 3, at its two ends
    a, b = elbow.point_position(Q_START, "link2"), elbow.point_position(Q_START, "link3")
    u = (b - a) / np.linalg.norm(b - a)
    rims = _gid_lines(ax, "rim:link2_0:")
    for side, offset in (("lower", 0.0), ("upper", 0.5)):
        rel = np.column_stack(rims[side].get_data_3d()) - a
        along = rel @ u
        np.testing.assert_allclose(along, offset, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(rel - np.outer(along, u), axis=1), 0.1, atol=1e-12)


def test_robot_figure_of_a_mesh_robot():
    ur5 = load_robot("ur5")
    q = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.1])
    shapes = robot_geometry(ur5, q)
    assert [s["type"] for s in shapes] == ["mesh"] * 7
    fig = plot_robot(ur5, q)
    (ax,) = fig.axes
    assert len([c for c in ax.collections if (c.get_gid() or "").startswith("geometry:")]) == 7
    # the wrist mesh surrounds its link frame: its vertices lie within 0.15 m of wrist_3_link
    wrist = next(s for s in shapes if s["name"].startswith("wrist_3_link"))
    centre = ur5.point_position(q, "wrist_3_link")
    assert np.linalg.norm(wrist["vertices"] - centre, axis=1).max() < 0.15


def test_robot_figure_refuses_bad_arguments(elbow):
    with pytest.raises(ParameterError, match="kind"):
        plot_robot(elbow, Q_START, kind="inertial")
    with pytest.raises(ParameterError, match="3 finite"):
        plot_robot(elbow, [0.0, 1.0])


def test_ideal_trajectory_figure():
    fig = plot_ideal_trajectory()
    ax3, axt = fig.axes
    lines = _gid_lines(ax3, "")
    start = np.ravel(lines["start"].get_data_3d())
    np.testing.assert_allclose(start, [0.0, 0.5, 0.5], atol=1e-15)  # x0 + r, y0, z0 (eq. 15 at t = 0)
    arc = np.column_stack(lines["arc"].get_data_3d())
    centre = np.array([-0.3, 0.5, 0.5])
    np.testing.assert_allclose(np.linalg.norm(arc - centre, axis=1), 0.3, atol=1e-12)  # radius r
    np.testing.assert_allclose(arc[:, 1], 0.5)  # in the plane y = y0
    theta = np.pi / 9 * 10.0  # w T1
    stop = centre + 0.3 * np.array([np.cos(theta), 0.0, np.sin(theta)])
    np.testing.assert_allclose(arc[-1], stop, atol=1e-12)
    np.testing.assert_allclose(np.ravel(lines["stop"].get_data_3d()), stop, atol=1e-12)
    line = np.column_stack(lines["line"].get_data_3d())
    np.testing.assert_allclose(line[0], stop, atol=1e-12)
    np.testing.assert_allclose(line[-1], stop + [-0.1, -0.4, 0.0], atol=1e-12)  # eq. 17: dx, dy
    np.testing.assert_allclose(np.ravel(lines["end"].get_data_3d()), stop + [-0.1, -0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(line[:, 2], stop[2])  # constant z
    # the time panel: z rises on the arc to z0 + r at w t = pi/2 (t = 4.5 s), then stays at the stop's z
    z = _gid_lines(axt, "")["z"]
    t, zt = z.get_xdata(), z.get_ydata()
    assert zt.max() == pytest.approx(0.8, abs=1e-6) and t[np.argmax(zt)] == pytest.approx(4.5, abs=0.01)
    np.testing.assert_allclose(zt[t >= 10.0], stop[2], atol=1e-12)
    assert "Fig. 4" in fig.get_suptitle()
    with pytest.raises(ParameterError, match="dt"):
        plot_ideal_trajectory(dt=0.0)
    shifted = plot_ideal_trajectory(ReportPath(y0=0.2))
    np.testing.assert_allclose(np.ravel(_gid_lines(shifted.axes[0], "")["start"].get_data_3d()), [0.0, 0.2, 0.5])


@pytest.mark.parametrize("script", ["fig03_robot.py", "fig04_ideal_trajectory.py"])
def test_figure_scripts_write_their_png(script, tmp_path):
    """The scripts run as written; their PNG is the figure's size and not blank."""
    import shutil

    shutil.copytree(EXAMPLES.parent / "robots", tmp_path / "robots")
    (tmp_path / "examples").mkdir()
    shutil.copy(EXAMPLES / script, tmp_path / "examples" / script)
    proc = subprocess.run([sys.executable, str(tmp_path / "examples" / script)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    png = tmp_path / "examples" / "output" / script.replace(".py", ".png")
    assert proc.stdout.strip() == str(png)
    assert_png(png)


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
