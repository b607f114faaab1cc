"""Running a campaign: chunks of runs through the batch engine, spread over a Dask cluster.

A campaign runs in two phases, each a list of chunks (``config.chunk`` runs,
one :func:`~elasticjoint.simulation.simulate_runs` batch, one Dask task):

1. the collision-free runs (the twins, or every run with ``contacts="none"``):
   each chunk returns the window peaks of every residual component, saved as
   ``DIR/.campaign/free-NNNNN.npz``; from all of them the thresholds are
   calibrated (:func:`~elasticjoint.campaigns.threshold_calibration.calibrate_thresholds`), or read
   from an earlier campaign's ``calibration.json``;
2. the runs with contacts, evaluated on the workers at those thresholds: each
   chunk's rows are written as ``DIR/runs.parquet/contact-NNNNN.parquet`` as
   it finishes; the twins' rows follow from their peaks.

``DIR/runs.parquet`` is a Parquet dataset (a directory of files,
``pandas.read_parquet`` reads it whole). A campaign started again with the same
settings resumes: the chunks whose files exist are not run again. What the
numbers depend on is kept in ``DIR/campaign.json`` (the settings, the package's
version, the calibration file's and the robot's content:
:func:`~elasticjoint.campaigns.integrity.campaign_record`); a resume with any of
it changed is refused, naming what changed. One process at a time writes a
directory (:func:`~elasticjoint.campaigns.integrity.campaign_lock`), and every
chunk file carries a SHA-256 checked before it is read.

The cluster: ``scheduler="local"`` starts a :class:`distributed.LocalCluster`
of ``workers`` processes (one thread each) on this machine;
``"tcp://HOST:PORT"`` sends the chunks to a running scheduler
(``dask scheduler``, then ``dask worker tcp://HOST:PORT`` on each machine);
``"sync"`` runs them in this process (no Dask).
"""

from __future__ import annotations

import copy
import io
import json
import os
import shutil
import time
import zipfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..detection.thresholds import window_maxima
from ..errors import CalibrationError, ParameterError
from ..experiments.run import prepare_run
from ..model.loading import load_robot
from ..simulation.loop import simulate_runs
from .detectors import component_matrix, parse_detector
from .evaluation import COLUMNS, contact_run_rows, free_run_rows
from .generator import (
    CampaignConfig,
    base_scenario,
    campaign_robot,
    draw_run,
    run_scenario_of,
    run_seeds,
    torque_level,
)
from .integrity import (
    campaign_lock,
    campaign_record,
    read_checked,
    record_changes,
    refused_content,
    remove_stale_temporaries,
    robot_identity,
    write_checked,
)
from .threshold_calibration import (
    ThresholdCalibration,
    calibrate_thresholds,
    check_runs,
    load_threshold_calibration,
)

__all__ = ["CampaignResult", "run_campaign", "simulate_chunk", "open_client", "read_runs"]

_STATE = ".campaign"
_RUNS = "runs.parquet"


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`run_campaign` produced.

    Attributes:
        config: the settings.
        out: the output directory.
        calibration: the thresholds evaluated.
        rows: ``runs.parquet`` as a frame.
        simulated_seconds: simulated time of the runs this call simulated [s].
        wall_time: this call's wall time [s]; sim_wall_time: of its simulation phases.
        workers: Dask workers used (0: in this process).
    """

    config: CampaignConfig
    out: Path
    calibration: ThresholdCalibration
    rows: pd.DataFrame
    simulated_seconds: float
    wall_time: float
    sim_wall_time: float
    workers: int

    @property
    def throughput(self) -> float:
        """Simulated seconds per wall second of the simulation phases."""
        return self.simulated_seconds / self.sim_wall_time if self.sim_wall_time > 0 else float("nan")


def chunks(config: CampaignConfig) -> list[list[int]]:
    """The runs of each chunk, in order."""
    return [list(range(i, min(i + config.chunk, config.runs))) for i in range(0, config.runs, config.chunk)]


def _momentum_settling(config: CampaignConfig) -> float:
    return base_scenario(config).monitor.momentum.settling_time


def simulate_chunk(
    config: CampaignConfig, phase: str, runs: Sequence[int], thresholds: dict[str, list[float]] | None = None,
    robot_sha256: str | None = None,
) -> dict[str, Any]:
    """Simulate one chunk (on a worker): its collision-free runs (``"free"``) or its runs with contacts (``"contact"``).

    ``robot_sha256``: the digest of the robot the campaign was started with
    (:func:`~elasticjoint.campaigns.integrity.robot_identity`); a worker whose robot differs
    (files changed since it loaded them: loaded again; other files on its machine: refused)
    does not simulate.

    Returns:
        ``"free"``: ``{"runs", "seeds", "counts", "peaks" (sum(counts), 1 + 2n), "wall", "simulated"}``;
        ``"contact"``: ``{"rows": list of row dicts, "wall", "simulated"}``.

    Raises:
        ModelError: the robot here is not the one of ``robot_sha256``.
    """
    start = time.perf_counter()
    robot = campaign_robot(config.robot, expect=robot_sha256)
    n = robot.n
    draws = [draw_run(config, i) for i in runs]
    twin = phase == "free"
    loaded = {config.robot: robot}
    prepared = [prepare_run(run_scenario_of(config, d, twin=twin), _loaded=loaded) for d in draws]
    level = torque_level(config, robot)
    results = simulate_runs([replace(p.spec, monitors=(*p.spec.monitors, copy.copy(level))) for p in prepared])
    simulated = len(draws) * config.duration
    if twin:
        peaks = [window_maxima(r.t, component_matrix(r.signals, n), config.window) for r in results]
        return {
            "runs": np.asarray(runs, dtype=np.int64),
            "seeds": np.asarray([d.noise_seed for d in draws], dtype=np.int64),
            "counts": np.asarray([p.shape[0] for p in peaks], dtype=np.int64),
            "peaks": np.concatenate(peaks) if peaks else np.zeros((0, 1 + 3 * n)),
            "wall": time.perf_counter() - start,
            "simulated": simulated,
        }
    if thresholds is None:
        raise ParameterError("thresholds", None, "the runs with contacts need the calibrated thresholds")
    eps = {k: np.asarray(v, dtype=float) for k, v in thresholds.items()}
    settling = _momentum_settling(config)
    rows: list[dict] = []
    for d, r in zip(draws, results, strict=True):
        rows.extend(contact_run_rows(config, d, r.t, r.signals, r.q, robot, eps, settling))
    return {"rows": rows, "wall": time.perf_counter() - start, "simulated": simulated}


# ------------------------------------------------------------------ the cluster
@contextmanager
def open_client(scheduler: str = "local", workers: int | None = None) -> Iterator[Any]:
    """A Dask client: a LocalCluster of ``workers`` processes, or one connected to ``tcp://HOST:PORT``.

    ``"sync"`` yields None (the chunks run in this process).

    Raises:
        ImportError: dask.distributed is not installed (the ``campaign`` extra).
        ParameterError: the scheduler cannot be reached, or the value is unknown.
    """
    if scheduler == "sync":
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "campaigns on a cluster need dask.distributed: pip install 'elasticjoint[campaign]'"
        ) from exc
    if scheduler == "local":
        count = int(workers) if workers is not None else (os.cpu_count() or 1)
        if count < 1:
            raise ParameterError("workers", workers, "must be >= 1")
        cluster = LocalCluster(
            n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=40, env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
        )
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()
        return
    if not scheduler.startswith("tcp://"):
        raise ParameterError("scheduler", scheduler, "must be 'local', 'sync' or tcp://HOST:PORT")
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError("scheduler", scheduler, f"cannot be reached ({type(exc).__name__}: {exc})") from exc
    try:
        yield client
    finally:
        client.close()


def _worker_count(client: Any) -> int:
    return 0 if client is None else len(client.scheduler_info().get("workers", {}))


def _map(client: Any, tasks: list[tuple[int, tuple]], done: Callable[[int, dict], None]) -> None:
    """Run ``simulate_chunk(*args)`` for each (chunk, args), calling ``done`` as each finishes."""
    if client is None:
        for chunk, args in tasks:
            done(chunk, simulate_chunk(*args))
        return
    from distributed import as_completed

    futures = {client.submit(simulate_chunk, *args, pure=False, key=f"campaign-{args[1]}-{chunk}-{time.time_ns()}"): chunk
               for chunk, args in tasks}
    for fut in as_completed(futures):
        done(futures[fut], fut.result())


# ------------------------------------------------------------------ files
def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")  # hidden: a Parquet dataset skips it
    write(tmp)
    os.replace(tmp, path)


def _write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` atomically, unless ``path`` holds it already (a finished campaign run again)."""
    try:
        if path.read_text() == text:
            return
    except (OSError, UnicodeDecodeError):
        pass
    _atomic_write(path, lambda p: p.write_text(text))


def _read_free(path: Path, runs: Sequence[int], seeds: Sequence[int], width: int) -> dict[str, np.ndarray]:
    """A collision-free chunk's window peaks, checked: its checksum, its arrays, its runs and their seeds.

    Raises:
        LogError: a corrupted or truncated file, or one that is not this chunk (the message names
            the file and says to delete it to recompute it).
    """
    data = read_checked(path)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            out = {k: np.asarray(z[k]) for k in ("runs", "seeds", "counts", "peaks")}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise refused_content(path, f"is not a chunk of window peaks ({type(exc).__name__}: {exc})") from exc
    if out["runs"].tolist() != list(runs) or out["seeds"].tolist() != list(seeds):
        raise refused_content(path, f"holds runs {out['runs'].tolist()} (seeds {out['seeds'].tolist()}), not this "
                                    f"chunk's runs {list(runs)} (seeds {list(seeds)})")
    peaks, counts = out["peaks"], out["counts"]
    if (peaks.ndim != 2 or peaks.shape[1] != width or counts.shape != (len(runs),)
            or int(counts.sum()) != peaks.shape[0]):
        raise refused_content(path, f"holds peaks of shape {peaks.shape} and counts {counts.tolist()}, not the "
                                    f"windows of {len(runs)} runs with {width} components")
    return out


def _read_rows(path: Path) -> pd.DataFrame:
    data = read_checked(path)
    try:
        return pd.read_parquet(io.BytesIO(data))
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise refused_content(path, f"is not a Parquet chunk of rows ({type(exc).__name__}: {exc})") from exc


def _chunk_files(out: Path) -> list[Path]:
    """The chunk files of a campaign directory: peaks, thresholds and rows."""
    state, runs = out / _STATE, out / _RUNS
    files = sorted(state.glob("free-*.npz")) if state.is_dir() else []
    if (state / "thresholds.json").is_file():
        files.append(state / "thresholds.json")
    if runs.is_dir():
        files += sorted(runs.glob("*.parquet"))
    return files


def _frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    df["detected"] = df["detected"].astype("boolean")
    df["isolation_correct"] = df["isolation_correct"].astype("boolean")
    return df


def read_runs(out: str | Path) -> pd.DataFrame:
    """``DIR/runs.parquet`` as one frame, sorted by run, twin, detector and contact.

    Raises:
        LogError: a chunk file whose content does not match its checksum (or has none).
    """
    path = Path(out) / _RUNS
    files = sorted(path.glob("*.parquet"))
    if not files:
        return _frame([])
    df = pd.concat([_read_rows(f) for f in files], ignore_index=True)
    return df.sort_values(["run", "twin", "detector", "contact"], kind="stable", ignore_index=True)


def _check_state(out: Path, record: dict[str, Any]) -> None:
    """Refuse a directory holding another campaign, or this one with other inputs (naming what changed)."""
    meta = out / "campaign.json"
    if not meta.exists():
        files = _chunk_files(out)
        if files:
            raise ParameterError(
                "out", str(out), f"holds campaign files ({files[0].name}, ...) but no campaign.json: what they were "
                "computed from is unknown; give a new directory",
            )
        return
    try:
        old = json.loads(meta.read_text())
    except (OSError, ValueError) as exc:
        raise ParameterError("out", str(out), f"holds an unreadable campaign.json ({exc})") from exc
    changes = record_changes(old, record)
    if changes:
        raise ParameterError(
            "out", str(out), f"holds another campaign, or this one with other inputs ({'; '.join(changes)}): a resume "
            "would mix the two; give a new directory, or resume with what it was started with",
        )


def _check_directory(out: Path, record: dict[str, Any]) -> None:
    """:func:`_check_state`, and every chunk file against its checksum (a corrupted one is refused before any work)."""
    _check_state(out, record)
    for path in _chunk_files(out):
        read_checked(path)


def preflight(config: CampaignConfig, calibration_file: str | Path | None) -> ThresholdCalibration | None:
    """Every check that can fail before anything is written: detectors, robot, rate, calibration file."""
    for d in config.detectors:
        parse_detector(d)
    base_scenario(config)
    torque_level(config, campaign_robot(config.robot))
    if calibration_file is not None:
        cal = load_threshold_calibration(calibration_file)
        cal.check_for(config.robot, config.case, config.detectors)
        return cal
    # the collision-free runs (the twins or the runs) are the fit's blocks; they must support the rate
    check_runs(config.runs, int(np.floor(config.duration / config.window + 1e-9)), config.window,
               config.target_false_alarms_per_hour, repeatable=config.motion_kind == "report")
    return None


def run_campaign(
    config: CampaignConfig,
    out: str | Path,
    *,
    calibration: str | Path | None = None,
    scheduler: str = "local",
    workers: int | None = None,
    progress: bool = True,
    outputs: bool = True,
) -> CampaignResult:
    """Run (or resume) a campaign into ``out`` (see the module docstring).

    Args:
        config: the settings.
        out: the output directory (created; an existing one must hold the same campaign).
        calibration: an earlier campaign's ``calibration.json`` to evaluate instead of calibrating.
        scheduler: ``"local"``, ``"sync"`` or ``"tcp://HOST:PORT"``.
        workers: processes of the local cluster (default: one per core).
        progress: a progress bar over the simulated runs.
        outputs: write ``roc.png``, ``delays.png`` and ``summary.md``.

    Raises:
        ParameterError: an unknown detector, an unreachable scheduler, a calibration for
            another robot or case or with thresholds that are not positive numbers, a directory
            holding another campaign or this one with other inputs (the robot's files, the
            package's version, the settings: the message names what changed), a directory
            another process is writing (the message names its pid).
        LogError: a chunk file that is corrupted or truncated (its checksum does not match).
        ModelError: a worker whose robot differs from the one the campaign was started with.
        CalibrationError: the runs cannot support the target rate.
    """
    t_start = time.perf_counter()
    out = Path(out)
    cal_file = None if calibration is None else str(Path(calibration).resolve())
    # the robot as its files are now (this process may hold one loaded before they changed)
    robot_id = robot_identity(load_robot(config.robot))
    robot_sha256 = robot_id["sha256"]
    n = campaign_robot(config.robot, expect=robot_sha256).n
    given = preflight(config, calibration)
    record = campaign_record(config, cal_file, robot_id)  # what the numbers depend on
    _check_directory(out, record)  # before anything is written
    fresh = not out.exists()  # made by this call: removed again if it fails before any chunk is written
    with campaign_lock(out):
        try:
            _check_directory(out, record)  # again, now that no other process writes here
            remove_stale_temporaries(out, out / _STATE, out / _RUNS)
            result = _run_locked(config, out, record, given, scheduler, workers, progress, n, robot_sha256, fresh)
        except BaseException:
            if fresh and out.exists() and not _chunk_files(out):  # still held: nobody else writes it
                shutil.rmtree(out, ignore_errors=True)
            raise
    result = replace(result, wall_time=time.perf_counter() - t_start)
    if outputs:
        from .outputs import write_outputs

        write_outputs(result)
    return result


def _run_locked(
    config: CampaignConfig, out: Path, record: dict[str, Any], given: ThresholdCalibration | None, scheduler: str,
    workers: int | None, progress: bool, n: int, robot_sha256: str, fresh: bool,
) -> CampaignResult:
    """The campaign, in a directory this process holds (:func:`run_campaign`)."""
    plan = chunks(config)
    with open_client(scheduler, workers) as client:
        nworkers = _worker_count(client)
        state, runs_dir = out / _STATE, out / _RUNS
        state.mkdir(parents=True, exist_ok=True)
        runs_dir.mkdir(exist_ok=True)
        _write_if_changed(out / "campaign.json", json.dumps(record, indent=2) + "\n")
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=config.simulations, unit="run", desc=f"campaign {config.robot}/{config.case}")
        simulated, sim_wall = 0.0, 0.0

        def advance(k: int) -> None:
            if bar is not None:
                bar.update(k)

        # phase 1: collision-free runs
        free_path = lambda c: state / f"free-{c:05d}.npz"  # noqa: E731
        todo = [(c, (config, "free", runs, None, robot_sha256)) for c, runs in enumerate(plan)
                if not free_path(c).exists()]
        advance(sum(len(plan[c]) for c in range(len(plan)) if free_path(c).exists()))

        def save_free(c: int, res: dict) -> None:
            nonlocal simulated
            def write(p: Path) -> None:
                with open(p, "wb") as fh:
                    np.savez(fh, runs=res["runs"], seeds=res["seeds"], counts=res["counts"], peaks=res["peaks"])
            write_checked(free_path(c), write)
            simulated += res["simulated"]
            advance(len(res["runs"]))

        t0 = time.perf_counter()
        _map(client, todo, save_free)
        sim_wall += time.perf_counter() - t0 if todo else 0.0
        free = [_read_free(free_path(c), runs, [run_seeds(config.seed, i)[2] for i in runs], 1 + 3 * n)
                for c, runs in enumerate(plan)]
        peaks = np.concatenate([f["peaks"] for f in free])
        counts = np.concatenate([f["counts"] for f in free])

        # the thresholds
        cal_path = state / "thresholds.json"
        if given is not None:
            cal = given
        elif cal_path.exists():  # resumed: the thresholds the finished chunks were evaluated at
            read_checked(cal_path)
            cal = load_threshold_calibration(cal_path)
        else:
            try:
                cal = calibrate_thresholds(peaks, config.detectors, counts=counts, n=n,
                                rate_per_hour=config.target_false_alarms_per_hour, window=config.window,
                                robot=config.robot, case=config.case)
            except CalibrationError:  # what the runs hold cannot give the thresholds: leave no campaign behind
                if bar is not None:
                    bar.close()
                if fresh:
                    shutil.rmtree(out, ignore_errors=True)
                raise
            write_checked(cal_path, cal.write)
        eps = {k: list(v.thresholds) for k, v in cal.detectors.items()}
        eps_arr = {k: np.asarray(v) for k, v in eps.items()}

        # the collision-free runs' rows
        for c, f in enumerate(free):
            path = runs_dir / f"free-{c:05d}.parquet"
            if path.exists():
                continue
            rows: list[dict] = []
            offsets = np.r_[0, np.cumsum(f["counts"])]
            for i, run in enumerate(f["runs"]):
                draw = draw_run(config, int(run))
                rows.extend(free_run_rows(config, draw, f["peaks"][offsets[i] : offsets[i + 1]], n, eps_arr))
            write_checked(path, lambda p, rows=rows: _frame(rows).to_parquet(p, index=False))

        # phase 2: runs with contacts
        if config.contacts == "random":
            contact_path = lambda c: runs_dir / f"contact-{c:05d}.parquet"  # noqa: E731
            todo = [(c, (config, "contact", runs, eps, robot_sha256)) for c, runs in enumerate(plan)
                    if not contact_path(c).exists()]
            advance(sum(len(plan[c]) for c in range(len(plan)) if contact_path(c).exists()))

            def save_contact(c: int, res: dict) -> None:
                nonlocal simulated
                write_checked(contact_path(c), lambda p: _frame(res["rows"]).to_parquet(p, index=False))
                simulated += res["simulated"]
                advance(len(plan[c]))

            t0 = time.perf_counter()
            _map(client, todo, save_contact)
            sim_wall += time.perf_counter() - t0 if todo else 0.0
        if bar is not None:
            bar.close()
    rows = read_runs(out)
    # unchanged (a finished campaign run again): not rewritten; the fits' blocks are kept either way
    _write_if_changed(out / "calibration.json", json.dumps(cal.to_dict(), indent=2) + "\n")
    return CampaignResult(config, out, cal, rows, simulated, 0.0, sim_wall, nworkers)
