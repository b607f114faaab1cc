"""Tests of elasticjoint.viz: the HTML replay (scene, animation, log reading), the live view's
pacing and its Meshcat server, and the errors on bad logs.

The runs are 4 s of the report's ideal case: contact B (3-6 s) acts from 3 s on and the
detector fires from 3.002 s on.
"""

from __future__ import annotations

import io
import re
import subprocess
import sys
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import umsgpack

from elasticjoint import ParameterError, load_robot, simulate, viz
from elasticjoint.cli import main as cli_main
from elasticjoint.errors import LogFormatError
from elasticjoint.experiments import SCENARIOS, run_scenario
from elasticjoint.monitors import EnergyResidual
from elasticjoint.viz import common as viz_common
from elasticjoint.viz import live as viz_live
from elasticjoint.viz import replay as viz_replay

ORANGE = int(0.95 * 255) * 65536 + int(0.45 * 255) * 256 + int(0.10 * 255)  # the URDF's rgba
ROBOT_VISUALS = "/meshcat/elasticjoint/robot/visuals/"


@pytest.fixture(scope="module")
def run():
    return run_scenario(SCENARIOS["ideal"].with_(duration=4.0))


@pytest.fixture(scope="module")
def logs(run, tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    return run.result.to_csv(d / "ideal.csv"), run.result.to_npz(d / "ideal.npz")


@pytest.fixture(scope="module")
def parquet_log(run, tmp_path_factory):
    return run.result.to_parquet(tmp_path_factory.mktemp("pq") / "ideal.parquet")


@pytest.fixture(scope="module")
def replay(run, tmp_path_factory):
    path = viz.write_replay(run, tmp_path_factory.mktemp("html") / "replay.html")
    return path, viz.scene_commands(path)


def animations(commands):
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {
        a["path"]: {tr["name"]: tr["keys"] for tr in a["clip"]["tracks"]} for a in anim["animations"]
    }, anim


def objects(commands, prefix):
    return {
        c["path"]: c["object"] for c in commands if c["type"] == "set_object" and c["path"].startswith(prefix)
    }


def moving(keys):
    values = [tuple(np.round(k["value"], 4)) for k in keys]
    return len(set(values)) > 1


# ------------------------------------------------------------------------ the page


def assert_replay_page(path: Path, robot: str) -> None:
    """A written replay: one self-contained MeshCat page titled with the robot, of a replay's size."""
    text = path.read_text()
    assert text.lstrip().startswith("<!DOCTYPE html>") and "new MeshCat.Viewer(" in text
    title = re.search(r"<title>elasticjoint replay: (.*)</title>", text)
    assert title is not None and title.group(1).endswith(f"({robot})"), title
    assert 0.3e6 < len(text) < 3e6


def test_replay_is_one_self_contained_page(replay):
    path, commands = replay
    text = path.read_text()
    assert text.lstrip().startswith("<!DOCTYPE html>")
    assert "<title>elasticjoint replay: ideal: Ideal conditions (elbow3r)</title>" in text
    assert "new MeshCat.Viewer(" in text and "handle_command_bytearray" in text
    # no file or network resource besides the embedded data
    assert not re.search(r'(src|href)\s*=\s*"(?!data:)', text)
    assert not re.search(r"https?://(?!www\.w3\.org)", text.split("var viewer = new MeshCat.Viewer")[1])
    assert 100 < len(commands) < 2000
    assert 0.3e6 < path.stat().st_size < 3e6


def test_replay_draws_the_robot_with_one_moving_link_per_joint(replay, run):
    _, commands = replay
    robot = objects(commands, ROBOT_VISUALS)
    names = sorted(p[len(ROBOT_VISUALS) :] for p in robot)
    assert names == ["base_link_0", "link1_0", "link2_0", "link3_0"]
    colors = {p[len(ROBOT_VISUALS) :]: o["materials"][0]["color"] for p, o in robot.items()}
    assert colors["link1_0"] == colors["link2_0"] == colors["link3_0"] == ORANGE
    assert all(o["geometries"][0]["type"] == "CylinderGeometry" for o in robot.values())
    tracks, _ = animations(commands)
    animated = [
        p
        for p in robot
        if p in tracks and (moving(tracks[p][".position"]) or moving(tracks[p][".quaternion"]))
    ]
    assert sorted(animated) == [ROBOT_VISUALS + f"link{i}_0" for i in (1, 2, 3)]
    assert len(animated) == run.result.n == 3


def test_animation_follows_the_run(replay, run):
    _, commands = replay
    tracks, anim = animations(commands)
    assert anim["options"] == {"play": True, "repetitions": 1}
    fps = anim["animations"][0]["clip"]["fps"]
    assert fps == 30
    link3 = tracks[ROBOT_VISUALS + "link3_0"][".position"]
    assert link3[0]["time"] == 0.0 and link3[-1]["time"] == pytest.approx(4.0 * fps)
    assert 100 <= len(link3) <= 4 * fps + 2  # subsampled to about 30 frames per second
    # every clip spans the whole run, so that scrubbing back and playing again works
    ends = {round(keys[-1]["time"], 3) for t in tracks.values() for keys in t.values()}
    assert ends == {round(4.0 * fps, 3)}
    # the link's last key is the log's last pose (link 3's visual sits 0.2 m along the link)
    robot = load_robot("elbow3r")
    expect = robot.point_position(run.result.q[-1], "link3", (0.2, 0.0, 0.0))
    np.testing.assert_allclose(link3[-1]["value"], expect, atol=1e-4)


def test_force_arrow_shows_contact_b_while_it_acts(replay, run):
    _, commands = replay
    tracks, anim = animations(commands)
    fps = anim["animations"][0]["clip"]["fps"]
    arrows = objects(commands, "/meshcat/elasticjoint/forces/")
    # within 4 s only B acts: D, F and G never appear
    assert {p.split("/")[4] for p in arrows} == {"B"}
    mats = [o["materials"][0]["color"] for p, o in arrows.items() if not p.endswith("label")]
    assert set(mats) == {viz.FORCE_COLOR} and viz.FORCE_COLOR != ORANGE
    visible = [(k["time"] / fps, k["value"]) for k in tracks["/meshcat/elasticjoint/forces/B"][".visible"]]
    assert visible[0] == (0.0, False)
    assert [v for _, v in visible[1:]] == [True, True]
    assert visible[1][0] == pytest.approx(3.001, abs=1e-6)  # the first sample with a force
    # the arrow ends at the point of application (it pushes), along the force, and its
    # length is the force's magnitude times the scale
    group = tracks["/meshcat/elasticjoint/forces/B"]
    point = [run.result.columns[f"contact_B_p{a}"][-1] for a in "xyz"]
    np.testing.assert_allclose(group[".position"][-1]["value"], point, atol=1e-4)
    x, y, z, w = group[".quaternion"][-1]["value"]  # rotates +y onto the force
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(R[:, 1], np.array([-30.0, -20.0, 0.0]) / np.hypot(30, 20), atol=1e-4)
    tail = tracks["/meshcat/elasticjoint/forces/B/tail"][".position"][-1]["value"]
    shaft = tracks["/meshcat/elasticjoint/forces/B/shaft"][".scale"][-1]["value"]
    length = -tail[1]
    assert length > 0.2 and shaft[1] < length
    scale = length / np.hypot(30, 20)
    assert 0.001 < scale < 0.05  # [m/N]


def test_detector_display_follows_the_collision_column(replay, run):
    _, commands = replay
    tracks, anim = animations(commands)
    fps = anim["animations"][0]["clip"]["fps"]
    on = [(round(k["time"] / fps, 6), k["value"]) for k in tracks[viz_common.HUD + "/on"][".visible"]]
    off = [(round(k["time"] / fps, 6), k["value"]) for k in tracks[viz_common.HUD + "/off"][".visible"]]
    t, col = run.result.t, run.result.columns["collision"]
    first = float(t[np.argmax(col > 0)])
    assert first == pytest.approx(3.002)
    assert on[0] == (0.0, False) and on[1] == (pytest.approx(first), True)
    assert off[0] == (0.0, True) and off[1] == (pytest.approx(first), False)
    lamp_colors = {
        o["materials"][0]["color"] for p, o in objects(commands, viz_common.HUD).items() if p.endswith("lamp")
    }
    assert lamp_colors == {viz.DETECTED_COLOR, viz.IDLE_COLOR}
    # the |sigma| gauge is full-rate max per frame, relative to 3 eps
    gauge = tracks[viz_common.HUD + "/gauge/fill"][".scale"]
    assert max(k["value"][0] for k in gauge) > 0


def test_tool_tip_paths(replay, run):
    _, commands = replay
    tracks, anim = animations(commands)
    fps = anim["animations"][0]["clip"]["fps"]
    tip = objects(commands, "/meshcat/elasticjoint/tip/")
    assert "/meshcat/elasticjoint/tip/desired" in tip
    assert tip["/meshcat/elasticjoint/tip/desired"]["materials"][0]["color"] == viz.DESIRED_COLOR
    trace = sorted(p for p in tip if "/trace/" in p)
    assert len(trace) > 10
    # the trace grows: each piece appears once, in order
    appear = [next(k["time"] for k in tracks[p][".visible"] if k["value"]) / fps for p in trace]
    assert appear == sorted(appear) and 0 < appear[0] < appear[-1] <= 4.0


def test_threshold_option_recomputes_the_detection(run, tmp_path):
    path = viz.write_replay(run.result, tmp_path / "r.html", threshold=1e6)
    tracks, _ = animations(viz.scene_commands(path))
    assert not any(k["value"] for k in tracks[viz_common.HUD + "/on"][".visible"])


# ---------------------------------------------------------------- logs and the CLI


def test_cli_replay_of_csv_and_npz_logs(logs, tmp_path, capsys):
    csv, npz = logs
    for log in (csv, npz):
        out = tmp_path / f"{log.suffix[1:]}.html"
        assert cli_main(["replay", str(log), "--html", str(out), "--fps", "20"]) == 0
        assert f"wrote {out}" in capsys.readouterr().out
        commands = viz.scene_commands(out)
        assert len(objects(commands, ROBOT_VISUALS)) == 4
        _, anim = animations(commands)
        assert anim["animations"][0]["clip"]["fps"] == 20


def test_cli_replay_of_a_parquet_log(logs, parquet_log, tmp_path, capsys):
    pages = {}
    for log in (logs[0], parquet_log):
        out = tmp_path / f"{log.suffix[1:]}.html"
        assert cli_main(["replay", str(log), "--html", str(out), "--fps", "20"]) == 0
        assert f"wrote {out}" in capsys.readouterr().out
        pages[log.suffix] = viz.scene_commands(out)
    commands = pages[".parquet"]
    assert len(objects(commands, ROBOT_VISUALS)) == 4
    tracks, anim = animations(commands)
    assert anim["animations"][0]["clip"]["fps"] == 20
    # the same animation as from the CSV log, but the |sigma| gauge: the Parquet log names its
    # scenario, whose threshold eps scales the gauge (a CSV's is the smallest flagged |sigma|)
    from_csv = animations(pages[".csv"])[0]
    gauge = [p for p in tracks if "/gauge/" in p]
    assert len(tracks) > 20 and len(gauge) == 1
    assert {p: k for p, k in tracks.items() if p not in gauge} == {
        p: k for p, k in from_csv.items() if p not in gauge
    }
    on = [k for k in tracks[viz_common.HUD + "/on"][".visible"] if k["value"]]
    assert on[0]["time"] / 20 == pytest.approx(3.002)
    # the Parquet log names its robot and its scenario's title
    text = (tmp_path / "parquet.html").read_text()
    assert "<title>elasticjoint replay: Ideal conditions (elbow3r)</title>" in text
    assert_replay_page(viz.replay_command(parquet_log, tmp_path / "p.html", robot="panda"), "elbow3r")


@pytest.mark.parametrize(
    ("drop", "missing"),
    [
        (["q_3"], ["q_3"]),
        (["t"], ["t"]),
        (["collision", "sigma"], ["collision", "sigma"]),
        (["tip_x"], ["tip_x"]),
    ],
)
def test_parquet_log_with_missing_columns(parquet_log, tmp_path, drop, missing):
    import pyarrow.parquet as pq

    bad = tmp_path / "bad.parquet"
    pq.write_table(pq.read_table(parquet_log).drop_columns(drop), bad)
    with pytest.raises(LogFormatError) as err:
        viz.replay_command(bad, tmp_path / "bad.html")
    for name in missing:
        assert name in str(err.value)
    assert err.value.missing == missing
    assert not (tmp_path / "bad.html").exists()


def test_python_m_viz_replay(logs, tmp_path):
    out = tmp_path / "m.html"
    proc = subprocess.run(
        [sys.executable, "-m", "elasticjoint.viz", "replay", str(logs[0]), str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert_replay_page(out, "elbow3r")


def test_result_without_scenario_columns(tmp_path):
    """A plain simulate() result: no tip, contact or collision columns; sigma and a threshold."""
    robot = load_robot("elbow3r")
    state = robot.equilibrium_state([np.pi / 2, -0.823, 1.982])
    res = simulate(
        robot,
        0.5,
        state,
        tau_m=robot.gravity(state.q),
        monitors=[EnergyResidual(robot, gain=900.0, friction=robot.motor_friction)],
        external=lambda t, q: np.array([0.0, 5.0, 0.0]) if t > 0.25 else np.zeros(3),
    )
    with pytest.raises(LogFormatError) as err:
        viz.write_replay(res, tmp_path / "a.html")
    assert "collision" in str(err.value) and err.value.missing == ["collision"]
    path = viz.write_replay(res, tmp_path / "b.html", threshold=0.5)
    commands = viz.scene_commands(path)
    assert objects(commands, "/meshcat/elasticjoint/forces/") == {}
    assert "/meshcat/elasticjoint/tip/desired" not in objects(commands, "/meshcat/elasticjoint/tip/")
    assert objects(commands, "/meshcat/elasticjoint/tip/trace/")  # from forward kinematics


@pytest.mark.parametrize(
    ("drop", "missing"),
    [
        (["q_2"], ["q_2"]),
        (["t"], ["t"]),
        (["collision"], None),  # sigma is there: the message says to pass a threshold
        (["collision", "sigma"], ["collision", "sigma"]),
        (["contact_B_fz"], ["contact_B_fz"]),
        (["tip_d_y"], ["tip_d_y"]),
    ],
)
def test_log_with_missing_columns(logs, tmp_path, drop, missing):
    df = pd.read_csv(logs[0]).drop(columns=drop)
    bad = tmp_path / "bad.csv"
    df.to_csv(bad, index=False)
    with pytest.raises(LogFormatError) as err:
        viz.replay_command(bad, tmp_path / "bad.html")
    for name in missing or ["collision"]:
        assert name in str(err.value)
    assert err.value.missing == (missing or ["collision"])
    assert not (tmp_path / "bad.html").exists()
    if drop == ["collision"]:  # with a threshold the log is fine
        assert_replay_page(viz.replay_command(bad, tmp_path / "ok.html", threshold=2.0), "elbow3r")


def test_log_for_a_robot_with_other_joints(logs, tmp_path, capsys):
    csv, npz = logs
    # a 3-joint log for the 7-joint Panda: q_4..q_7 are missing
    with pytest.raises(LogFormatError) as err:
        viz.replay_command(csv, tmp_path / "p.html", robot="panda")
    assert err.value.missing == ["q_4", "q_5", "q_6", "q_7"]
    assert "robot 'panda' has 7 joints" in str(err.value) and "--robot" in str(err.value)
    # a 7-joint log for the 3-joint elbow
    df = pd.read_csv(csv)
    for i in range(4, 8):
        df[f"q_{i}"] = 0.0
    seven = tmp_path / "seven.csv"
    df.to_csv(seven, index=False)
    with pytest.raises(LogFormatError) as err:
        viz.replay_command(seven, tmp_path / "s.html")
    assert "robot 'elbow3r' has 3 joints, the log has 7 joint columns (q_1..q_7)" in str(err.value)
    # the CLI prints it as an error, exit status 2
    assert cli_main(["replay", str(seven), "--html", str(tmp_path / "s.html")]) == 2
    assert "has 3 joints" in capsys.readouterr().err
    # an NPZ log names its robot: that wins over --robot
    assert_replay_page(viz.replay_command(npz, tmp_path / "n.html", robot="panda"), "elbow3r")


def test_unreadable_logs(tmp_path):
    with pytest.raises(LogFormatError, match="not found"):
        viz.write_replay(tmp_path / "nope.csv", tmp_path / "x.html")
    other = tmp_path / "log.json"
    other.write_text("{}")
    with pytest.raises(LogFormatError, match="expected a .csv, .parquet or .npz"):
        viz.write_replay(other, tmp_path / "x.html")
    broken = tmp_path / "log.parquet"
    broken.write_text("t,q_1\n0,0\n")
    with pytest.raises(LogFormatError, match="not a readable Parquet file") as err:
        viz.write_replay(broken, tmp_path / "x.html")
    assert err.value.path == broken


# ------------------------------------------------------------------- the live view


class FakeClock:
    def __init__(self, lag: float = 0.0) -> None:
        self.now = 0.0
        self.lag = lag  # seconds each reading costs (a slow viewer)
        self.slept = 0.0

    def clock(self) -> float:
        self.now += self.lag
        return self.now

    def sleep(self, dt: float) -> None:
        assert dt > 0
        self.slept += dt
        self.now += dt


def test_pacing_follows_scaled_wall_clock():
    times = np.arange(0, 121) / 30.0  # 4 s at 30 frames per second
    fake = FakeClock()
    shown = []
    for k in viz_live.paced(times, 2.0, fake.clock, fake.sleep):
        shown.append((k, fake.now))
    assert [k for k, _ in shown] == list(range(121))
    for k, at in shown:  # each frame when (t - t0) / speed has elapsed
        assert at == pytest.approx(times[k] / 2.0, abs=1e-9)
    assert fake.slept == pytest.approx(2.0)


def test_pacing_skips_frames_when_behind():
    times = np.arange(0, 121) / 30.0
    fake = FakeClock(lag=0.1)  # every clock reading costs 0.1 s: far slower than 30 fps
    shown = list(viz_live.paced(times, 1.0, fake.clock, fake.sleep))
    assert shown[-1] == 120 and shown == sorted(set(shown))
    assert len(shown) < 40
    assert fake.now == pytest.approx(4.0, abs=0.35)  # still finishes on time


def test_play_into_a_given_visualizer(run):
    import meshcat

    window = viz_replay.RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    out = io.StringIO()
    with redirect_stdout(out):
        assert viz.play(run, speed=400.0, vis=vis, wait=False) is vis
    assert "live view of ideal: Ideal conditions" in out.getvalue()
    # the last frame was sent: link 3 where the log ends
    from meshcat.servers.tree import find_node

    node = find_node(window.tree, (ROBOT_VISUALS + "link3_0").strip("/").split("/"))
    matrix = np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T
    expect = load_robot("elbow3r").point_position(run.result.q[-1], "link3", (0.2, 0.0, 0.0))
    np.testing.assert_allclose(matrix[:3, 3], expect, atol=1e-5)
    with pytest.raises(ParameterError, match="speed") as info:
        viz.play(run, speed=0.0, vis=vis)
    assert (info.value.name, info.value.value) == ("speed", 0.0)


def test_play_starts_meshcat_on_localhost(run, tmp_path):
    """The real thing: a Meshcat server on 127.0.0.1, its URL printed, the scene on the server."""
    short = run_scenario(SCENARIOS["ideal"].with_(duration=0.3))
    out = io.StringIO()
    try:
        with redirect_stdout(out):
            vis = viz.play(short, speed=3.0, wait=False)
        url = vis.url()
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", url)
        assert url in out.getvalue()
        page = tmp_path / "server.html"
        page.write_text(vis.static_html())  # the server's own static page of the live scene
        paths = {c["path"] for c in viz.scene_commands(page)}
        assert {ROBOT_VISUALS + f"link{i}_0" for i in (1, 2, 3)} <= paths
        # a second call reuses the server
        with redirect_stdout(io.StringIO()):
            assert viz.play(short, speed=3.0, wait=False) is vis
    finally:
        viz_live.close_live()


# ------------------------------------------------------------------------- imports


def test_import_does_not_load_meshcat():
    code = "import elasticjoint, elasticjoint.viz, sys; print('meshcat' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "False"


def test_missing_meshcat_says_what_to_install(run, tmp_path, monkeypatch):
    for name in [m for m in sys.modules if m == "meshcat" or m.startswith("meshcat.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)  # makes `import meshcat` fail
    with pytest.raises(ImportError, match="pip install meshcat"):
        viz.write_replay(run, tmp_path / "x.html")
    with pytest.raises(ImportError, match="pip install meshcat"):
        viz.play(run)
    assert not Path(tmp_path / "x.html").exists()
