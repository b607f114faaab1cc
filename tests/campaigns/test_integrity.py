"""A campaign directory holds one campaign: one writer at a time, what it depends on recorded, chunks checked.

Every campaign here is small: a calibrating campaign of 20 collision-free runs of 2 s on a copy of the
3R's files (random motions: the copy is a sidecar path, not the catalogue name), and held-out campaigns
of 2 runs of 1 s evaluated at its thresholds, all with ``scheduler="sync"``. The lock is checked with
real processes: a process holding the lock (then killed with SIGKILL), and two ``elasticjoint campaign``
processes started together on one directory.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from elasticjoint.campaigns import CampaignConfig, load_threshold_calibration, read_runs, run_campaign
from elasticjoint.campaigns.generator import campaign_robot, run_seeds
from elasticjoint.campaigns.runner import simulate_chunk
from elasticjoint.cli import main
from elasticjoint.errors import LogError, ModelError, ParameterError

ROBOTS = Path(__file__).parents[2] / "robots"
CALIBRATING = {"runs": 20, "duration": 2.0, "chunk": 10, "contacts": "none", "target_false_alarms_per_hour": 50.0}
HELD_OUT = {"runs": 2, "duration": 1.0, "chunk": 1, "contacts": "none"}


def integrity():
    """:mod:`elasticjoint.campaigns.integrity` (imported where a test reads it)."""
    from elasticjoint.campaigns import integrity as module

    return module


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def robot(tmp_path_factory) -> str:
    """A copy of the 3R's URDF and sidecar; the robot is the sidecar's path."""
    folder = tmp_path_factory.mktemp("robot")
    for name in ("elbow3r.urdf", "elbow3r.toml"):
        shutil.copy(ROBOTS / name, folder / name)
    return str(folder / "elbow3r.toml")


@pytest.fixture(scope="module")
def calibrated(robot, tmp_path_factory) -> Path:
    """A finished calibrating campaign's directory."""
    out = tmp_path_factory.mktemp("cal") / "c"
    run_campaign(CampaignConfig(robot=robot, seed=1, **CALIBRATING), out, scheduler="sync", progress=False,
                 outputs=False)
    return out


def held_out(robot: str, calibrated: Path, out: Path, seed: int = 7, **kw):
    cfg = CampaignConfig(robot=robot, seed=seed, **{**HELD_OUT, **kw})
    return run_campaign(cfg, out, calibration=calibrated / "calibration.json", scheduler="sync", progress=False,
                        outputs=False)


def cli_args(robot: str, calibrated: Path, out: Path, seed: int = 7, runs: int = 2, duration: float = 1.0) -> list[str]:
    return ["campaign", "--robot", robot, "--runs", str(runs), "--duration", f"{duration:g}", "--seed", str(seed),
            "--contacts", "none", "--chunk", "1", "--calibration", str(calibrated / "calibration.json"), "--scheduler", "sync",
            "--quiet", "--out", str(out)]


def elasticjoint(*args: str) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "elasticjoint", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


# ------------------------------------------------------------------ 2. the lock
HOLDER = """
import sys
from elasticjoint.campaigns.integrity import campaign_lock
with campaign_lock(sys.argv[1]):
    print("locked", flush=True)
    sys.stdin.read()
"""


def test_a_second_process_fails_at_once_naming_the_pid_and_a_killed_ones_lock_does_not_block(
        robot, calibrated, tmp_path):
    out = tmp_path / "h"
    held_out(robot, calibrated, out)
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = snapshot(out)
        assert json.loads(before[".campaign/lock"])["pid"] == holder.pid
        start = time.perf_counter()
        second = elasticjoint(*cli_args(robot, calibrated, out))  # the same campaign: only the lock refuses it
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2, err
        assert err.startswith(f"elasticjoint: error: out={str(out)!r}: is being written by another campaign "
                              f"process (pid {holder.pid} on host "), err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert time.perf_counter() - start < 60  # the import and the robot's load; no simulation
        assert snapshot(out) == before  # nothing written: not the lock file, not a chunk
    finally:
        holder.send_signal(signal.SIGKILL)  # dies holding the lock: the kernel releases it
        holder.wait(timeout=30)
    assert holder.returncode == -signal.SIGKILL
    third = elasticjoint(*cli_args(robot, calibrated, out))
    _, err = third.communicate(timeout=120)
    assert third.returncode == 0, err
    assert json.loads((out / ".campaign" / "lock").read_text())["pid"] == third.pid


def test_two_campaign_processes_on_one_directory_one_writes_the_other_is_refused(robot, calibrated, tmp_path):
    """The issue's case: seeds 1 and 2 on one directory, each on its own local Dask cluster (whose start
    leaves seconds between the directory's check and its first write)."""
    out = tmp_path / "both"
    seeds = (1, 2)
    procs = []
    for s in seeds:
        args = cli_args(robot, calibrated, out, seed=s, runs=6, duration=2.0)
        args[args.index("--scheduler") + 1] = "local"
        procs.append(elasticjoint(*args, "--workers", "1"))
    results = [p.communicate(timeout=300) for p in procs]
    codes = [p.returncode for p in procs]
    assert sorted(codes) == [0, 2], (codes, [r[1] for r in results])
    winner, loser = (0, 1) if codes[0] == 0 else (1, 0)
    err = results[loser][1]
    assert err.startswith(f"elasticjoint: error: out={str(out)!r}: "), err
    assert (f"is being written by another campaign process (pid {procs[winner].pid} " in err
            or f"setting seed: {seeds[winner]} -> {seeds[loser]}" in err), err  # locked out, or came after
    # the directory is the winner's campaign alone: its settings, its runs' noise seeds in every chunk
    record = json.loads((out / "campaign.json").read_text())
    assert record["config"]["seed"] == seeds[winner]
    chunks = sorted((out / ".campaign").glob("free-*.npz"))
    assert len(chunks) == 6
    for c, path in enumerate(chunks):
        with np.load(path) as z:
            assert z["runs"].tolist() == [c]
            assert z["seeds"].tolist() == [run_seeds(seeds[winner], c)[2]]
    rows = read_runs(out)
    assert sorted(rows["run"].unique()) == list(range(6)) and len(rows) == 6 * 5
    assert (rows["seed"] == [run_seeds(seeds[winner], r)[2] for r in rows["run"]]).all()


def test_a_lock_in_this_process_refuses_a_second_writer_and_is_released_after(robot, calibrated, tmp_path):
    out = tmp_path / "t"
    with integrity().campaign_lock(out):
        with pytest.raises(ParameterError, match=f"pid {os.getpid()} on host"):
            held_out(robot, calibrated, out)
        assert not (out / "campaign.json").exists()
    held_out(robot, calibrated, out)  # released: the same process writes it now
    assert (out / "campaign.json").is_file()


# ------------------------------------------------------------------ 3. what a campaign depends on
def test_a_resume_after_the_sidecar_changed_is_refused_naming_what_changed(robot, calibrated, tmp_path):
    out = tmp_path / "r"
    first = held_out(robot, calibrated, out)
    record = json.loads((out / "campaign.json").read_text())
    depends = record["depends"]
    assert depends["elasticjoint"] == integrity()._version("elasticjoint")
    assert depends["robot"]["sidecar"]["path"] == robot
    assert depends["robot"]["parameters"]["joint_stiffness"] == [9000.0, 9000.0, 9000.0]
    assert len(depends["robot"]["model_sha256"]) == len(depends["robot"]["sha256"]) == 64
    before = snapshot(out)
    sidecar = Path(robot)
    text = sidecar.read_text()
    try:
        sidecar.write_text(text.replace("stiffness = 9000.0", "stiffness = 3000.0"))
        with pytest.raises(ParameterError) as err:
            held_out(robot, calibrated, out)
        msg = str(err.value)
        assert msg.startswith(f"out={str(out)!r}: holds another campaign, or this one with other inputs (")
        assert "robot joint_stiffness: [9000, 9000, 9000] -> [3000, 3000, 3000]" in msg
        assert f"robot sidecar {robot!r} content (sha256): {depends['robot']['sidecar']['sha256'][:12]} -> " in msg
        assert "elasticjoint version" not in msg and "setting" not in msg  # only what changed
        assert snapshot(out) == before  # refused before anything is written
        # a new directory takes the new robot, also in this process (its robot cache is refreshed)
        other = held_out(robot, calibrated, tmp_path / "new")
        assert other.simulated_seconds == pytest.approx(2.0)
        assert campaign_robot(robot).joint_stiffness.tolist() == [3000.0] * 3
    finally:
        sidecar.write_text(text)
    again = held_out(robot, calibrated, out)  # the sidecar as it was: resumed, nothing to simulate
    assert again.simulated_seconds == 0.0
    pd.testing.assert_frame_equal(again.rows, first.rows)


def test_a_resume_with_another_urdf_version_or_setting_is_refused(robot, calibrated, tmp_path, monkeypatch):
    out = tmp_path / "v"
    held_out(robot, calibrated, out)
    before = snapshot(out)
    with pytest.raises(ParameterError, match=r"holds another campaign, or this one with other inputs \(setting seed: "
                                             r"7 -> 8\): a resume would mix the two"):
        held_out(robot, calibrated, out, seed=8)
    real = integrity()._version
    monkeypatch.setattr(integrity(), "_version", lambda p: "9.9.9" if p == "elasticjoint" else real(p))
    with pytest.raises(ParameterError, match=rf"elasticjoint version: {real('elasticjoint')} -> 9\.9\.9"):
        held_out(robot, calibrated, out)
    monkeypatch.undo()
    urdf = Path(robot).with_suffix(".urdf")
    text = urdf.read_text()
    try:
        urdf.write_text(text.replace('<mass value="5.0"/>', '<mass value="5.5"/>', 1))
        with pytest.raises(ParameterError) as err:
            held_out(robot, calibrated, out)
        assert f"robot URDF {str(urdf)!r} content (sha256)" in str(err.value)
        assert "robot Pinocchio model (model.saveToString(), sha256)" in str(err.value)
    finally:
        urdf.write_text(text)
    assert snapshot(out) == before


def test_a_campaign_json_without_the_record_or_chunks_without_a_campaign_json_are_refused(robot, calibrated, tmp_path):
    out = tmp_path / "o"
    held_out(robot, calibrated, out)
    record = json.loads((out / "campaign.json").read_text())
    del record["depends"]  # as an earlier version wrote it
    (out / "campaign.json").write_text(json.dumps(record))
    with pytest.raises(ParameterError, match="what it depends on: not recorded"):
        held_out(robot, calibrated, out)
    (out / "campaign.json").unlink()
    with pytest.raises(ParameterError, match=r"holds campaign files \(free-00000.npz, ...\) but no campaign.json"):
        held_out(robot, calibrated, out)


def test_a_worker_whose_robot_differs_does_not_simulate(robot):
    cfg = CampaignConfig(robot=robot, seed=3, **HELD_OUT)
    with pytest.raises(ModelError, match="is not the robot the campaign was started with"):
        simulate_chunk(cfg, "free", [0], robot_sha256="0" * 64)
    digest = integrity().robot_identity(campaign_robot(robot))["sha256"]
    assert simulate_chunk(cfg, "free", [0], robot_sha256=digest)["peaks"].shape == (4, 10)


# ------------------------------------------------------------------ 4. chunk integrity
def corrupt(path: Path, seed: int = 0) -> None:
    """Overwrite 100 bytes in the middle of ``path`` with seeded random bytes."""
    data = bytearray(path.read_bytes())
    at = len(data) // 2 - 50
    data[at : at + 100] = np.random.default_rng(seed).integers(0, 256, 100, dtype=np.uint8).tobytes()
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", ["overwrite 100 bytes", "truncate"])
@pytest.mark.parametrize("chunk", [".campaign/free-00001.npz", "runs.parquet/free-00001.parquet"])
def test_a_corrupted_or_truncated_chunk_is_refused_naming_the_file(robot, calibrated, tmp_path, chunk, damage):
    out = tmp_path / "k"
    first = held_out(robot, calibrated, out)
    path = out / chunk
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    else:
        corrupt(path)
    before = snapshot(out)
    with pytest.raises(LogError) as err:
        held_out(robot, calibrated, out)
    msg = str(err.value)
    assert msg.startswith(f"{str(path)!r}: this campaign file is corrupted: the SHA-256 of its ")
    assert msg.endswith("; delete it to recompute it (the campaign resumes without it)")
    assert err.value.path == path and snapshot(out) == before  # refused before any work
    if chunk.startswith("runs"):
        with pytest.raises(LogError, match="is corrupted"):
            read_runs(out)
    path.unlink()  # as the message says
    again = held_out(robot, calibrated, out)
    assert again.simulated_seconds == pytest.approx(1.0 if chunk.startswith(".campaign") else 0.0)
    pd.testing.assert_frame_equal(again.rows, first.rows)
    digest, name = (path.parent / f".{path.name}.sha256").read_text().split()  # sha256sum's format
    assert name == path.name and digest == hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_truncated_chunk_on_the_command_line_is_one_line_naming_the_file(robot, calibrated, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(cli_args(robot, calibrated, out)) == 0
    path = out / ".campaign" / "free-00000.npz"
    path.write_bytes(path.read_bytes()[:200])
    capsys.readouterr()
    assert main(cli_args(robot, calibrated, out)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"elasticjoint: error: {str(path)!r}: this campaign file is corrupted")
    assert "BadZipFile" not in err and err.count("\n") == 1


def test_a_chunk_without_its_checksum_or_of_other_runs_is_refused(robot, calibrated, tmp_path):
    out = tmp_path / "m"
    held_out(robot, calibrated, out)
    state = out / ".campaign"
    (state / ".free-00001.npz.sha256").unlink()
    with pytest.raises(LogError, match=r"free-00001.npz': this campaign file has no checksum") as err:
        held_out(robot, calibrated, out)
    assert str(err.value).endswith("; delete it to recompute it (the campaign resumes without it)")
    # a chunk file whose checksum holds but which is another chunk (copied over it)
    shutil.copy(state / "free-00000.npz", state / "free-00001.npz")
    shutil.copy(state / ".free-00000.npz.sha256", state / ".free-00001.npz.sha256")
    with pytest.raises(LogError, match=r"holds runs \[0\] .*not this chunk's runs \[1\]") as err:
        held_out(robot, calibrated, out)
    assert str(err.value).endswith("; delete it to recompute it (the campaign resumes without it)")
    (state / "free-00001.npz").unlink()
    assert held_out(robot, calibrated, out).simulated_seconds == pytest.approx(1.0)


# ------------------------------------------------------------------ 5. a finished campaign run again
def test_a_finished_campaign_run_again_keeps_calibration_json_and_its_fits(robot, calibrated, tmp_path):
    path = calibrated / "calibration.json"
    text = path.read_text()
    fits = {k: v["fit"] for k, v in json.loads(text)["detectors"].items()}
    assert len(fits) == 5 and all({"distribution", "params", "ci_low", "ci_high"} <= set(f) for f in fits.values())
    again = run_campaign(CampaignConfig(robot=robot, seed=1, **CALIBRATING), calibrated, scheduler="sync",
                         progress=False, outputs=False)
    assert again.simulated_seconds == 0.0
    assert path.read_text() == text  # the fit blocks kept, the file as it was
    # a held-out campaign's copy of the thresholds keeps them too
    held_out(robot, calibrated, tmp_path / "h")
    copied = json.loads((tmp_path / "h" / "calibration.json").read_text())
    assert {k: v["fit"] for k, v in copied["detectors"].items()} == fits
    assert load_threshold_calibration(path).detectors["sigma"].fit == fits["sigma"]


# ------------------------------------------------------------------ 6. --calibration thresholds
@pytest.mark.parametrize(
    "detector, value, shown",
    [("sigma", float("nan"), "threshold nan for sigma"), ("sigma", -1.0, "threshold -1.0 for sigma"),
     ("r", float("inf"), "threshold inf for r_2"), ("any(sigma,r)", 0.0, "threshold 0.0 for r_2"),
     ("sigma", None, "detector 'sigma' has no threshold"), ("any(sigma,r)", "no r", "has no threshold for r")],
    ids=["nan", "negative", "inf", "zero", "missing", "missing-leaf"],
)
def test_calibration_thresholds_that_are_not_positive_numbers_are_refused(
        robot, calibrated, tmp_path, capsys, detector, value, shown):
    d = json.loads((calibrated / "calibration.json").read_text())
    entry = d["detectors"][detector]
    if value is None:
        del entry["threshold"]
    elif value == "no r":
        del entry["threshold"]["r"]
    elif detector == "sigma":
        entry["threshold"] = value
    else:
        target = entry["threshold"]["r"] if detector.startswith("any") else entry["threshold"]
        target[1] = value
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))  # NaN and inf as Python's json writes them (NaN, Infinity)
    with pytest.raises(ParameterError) as err:
        load_threshold_calibration(bad)
    assert f"calibration={str(bad)!r}" in str(err.value) and shown in str(err.value), str(err.value)
    if value is not None and value != "no r":
        assert f"detector {detector!r}" in str(err.value)
        assert "every threshold must be a finite number > 0" in str(err.value)
    out = tmp_path / "c"
    args = cli_args(robot, calibrated, out)
    args[args.index("--calibration") + 1] = str(bad)
    assert main(args) == 2
    assert shown in capsys.readouterr().err
    assert not out.exists()  # refused before anything is written
