"""Reading a run, a result or a CSV/Parquet/NPZ log into what a replay draws (:class:`ReplayData`),
with the :class:`~elasticjoint.errors.LogFormatError` checks of the columns."""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError, LogFormatError, ParameterError


@dataclass
class ReplayData:
    """What a replay draws, sample by sample (the log's rate).

    Attributes:
        t: sample times [s] (N,).
        q: link positions [rad] (N, n).
        detected: the detector's state, True while ``|sigma| > eps`` (N,).
        sigma: the residual [W] (N,), or None.
        threshold: ``eps`` [W], or None when unknown.
        tip: actual tool-tip position [m] (N, 3), or None (then computed from ``q``).
        tip_desired: desired tool-tip position [m] (N, 3), or None.
        contacts: label -> (points [m] (N, 3), forces [N] (N, 3)).
        robot_name: the robot the log names, or None.
        title: a line for the page title.
        bodies: obstacles drawn with the robot: (name, shape, colour, world poses (N, 4, 4)),
            the shape a :mod:`elasticjoint.bodies.obstacle` shape.
        labels: text shown above the robot -> the intervals [s] where it is shown (a reaction's state).
    """

    t: np.ndarray
    q: np.ndarray
    detected: np.ndarray
    sigma: np.ndarray | None = None
    threshold: float | None = None
    tip: np.ndarray | None = None
    tip_desired: np.ndarray | None = None
    contacts: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    robot_name: str | None = None
    title: str = "run"
    bodies: list[tuple[str, Any, int, np.ndarray]] = field(default_factory=list)
    labels: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.q.shape[1])


def _columns_of(source: Any) -> tuple[dict[str, np.ndarray], dict[str, Any], str]:
    """(columns, metadata, description) of a run, a result, a log path or a mapping of columns."""
    from ..simulation.result import SimulationResult

    meta: dict[str, Any] = {}
    result = getattr(source, "result", None)
    if isinstance(result, SimulationResult):  # a ScenarioRun
        scenario = getattr(source, "scenario", None)
        meta = {
            "robot_name": result.robot_name,
            "joint_names": list(result.joint_names),
            "metadata": dict(result.metadata),
        }
        if scenario is not None:
            meta["threshold"] = float(scenario.monitor.threshold)
            meta["title"] = f"{scenario.name}: {scenario.title}"
        return result.column_arrays(), meta, f"run {getattr(source, 'name', '')!s}".strip()
    if isinstance(source, SimulationResult):
        meta = {
            "robot_name": source.robot_name,
            "joint_names": list(source.joint_names),
            "metadata": dict(source.metadata),
        }
        return source.column_arrays(), meta, "the result"
    if isinstance(source, Mapping):
        return {str(k): np.asarray(v) for k, v in source.items()}, {}, "the columns"
    if isinstance(source, (str, os.PathLike)):
        return _read_log(Path(source))
    raise ParameterError(
        "run",
        type(source).__name__,
        "must be a ScenarioRun, a SimulationResult or a CSV/Parquet/NPZ log path",
    )


#: Suffixes read as CSV (pyarrow unzips ``.gz``) and as Parquet.
_CSV_SUFFIXES = (".csv", ".txt", ".gz")
_PARQUET_SUFFIXES = (".parquet", ".pq")


def _log_meta(header: Mapping[str, Any] | None) -> dict[str, Any]:
    """The replay's metadata of a Parquet log's header (robot, joints, run metadata); {} without one."""
    if header is None:
        return {}
    return {
        "robot_name": header["robot_name"],
        "joint_names": list(header["joint_names"]),
        "metadata": dict(header["metadata"]),
    }


def log_robot_name(path: Path) -> str | None:
    """The robot a Parquet or NPZ log names (None for a CSV log, which names none)."""
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _read_log(path)[1].get("robot_name") or None
    if suffix in _PARQUET_SUFFIXES:
        from ..simulation.result import read_log_header

        return _log_meta(read_log_header(path)).get("robot_name") or None
    return None


def _read_log(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any], str]:
    if not path.is_file():
        raise LogError("log file not found", path, missing=[str(path)])
    suffix = path.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                cols = {k: np.asarray(z[k]) for k in z.files if k != "__meta__"}
                meta_raw = str(z["__meta__"]) if "__meta__" in z.files else ""
        except (OSError, ValueError) as exc:
            raise LogFormatError(f"cannot read NPZ log {str(path)!r}: {exc}") from exc
        meta: dict[str, Any] = {}
        if meta_raw:
            try:
                meta = json.loads(meta_raw)
            except json.JSONDecodeError as exc:
                raise LogFormatError(f"{str(path)!r}: its __meta__ is not JSON: {exc}", ["__meta__"]) from exc
        return cols, meta, str(path)
    if suffix in _CSV_SUFFIXES or suffix in _PARQUET_SUFFIXES:
        from ..simulation.result import read_log_columns

        cols, header = read_log_columns(path, format="parquet" if suffix in _PARQUET_SUFFIXES else "csv")
        return dict(cols), _log_meta(header), str(path)
    raise LogFormatError(
        f"{str(path)!r}: unknown log format {suffix or '(no extension)'!r}; expected a .csv, .parquet "
        "or .npz file written by 'elasticjoint reproduce'"
    )


def _group(cols: Mapping[str, np.ndarray], names: Sequence[str], what: str, src: str) -> np.ndarray | None:
    """Stack columns into (N, k); None if none is present, LogFormatError if only some are."""
    present = [c for c in names if c in cols]
    if not present:
        return None
    missing = [c for c in names if c not in cols]
    if missing:
        raise LogFormatError(
            f"{src}: the log has part of the {what} but lacks the column(s) {', '.join(missing)}",
            missing=missing,
        )
    return np.column_stack([np.asarray(cols[c], dtype=float) for c in names])


def load_replay_data(
    source: Any,
    n: int | None = None,
    *,
    threshold: float | None = None,
    robot_name: str | None = None,
) -> ReplayData:
    """Read what a replay needs from a run, a result, a CSV/Parquet/NPZ log or a mapping of columns.

    Required: ``t``, ``q_1 .. q_n`` (``n`` the robot's joint count, when
    given) and the detector's state: the ``collision`` column, or ``sigma``
    with a ``threshold``. Optional, each group all or nothing: ``tip_x/y/z``,
    ``tip_d_x/y/z``, and per contact ``contact_<L>_px/py/pz/fx/fy/fz``.

    Raises:
        LogFormatError: a required column is missing, a group is incomplete,
            the joint count differs from ``n``, or the values are not usable;
            ``.missing`` lists the columns looked for and not found.
    """
    return _replay_data(_columns_of(source), n, threshold, robot_name)


def _replay_data(
    read: tuple[dict[str, np.ndarray], dict[str, Any], str],
    n: int | None,
    threshold: float | None,
    robot_name: str | None,
) -> ReplayData:
    cols, meta, src = read
    if "t" not in cols:
        raise LogFormatError(f"{src}: the log lacks the time column t", missing=["t"])
    t = np.asarray(cols["t"], dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise LogFormatError(f"{src}: the time column t is empty", missing=["t"])
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise LogFormatError(f"{src}: the time column t must be finite and increasing")
    q_idx = sorted(int(m.group(1)) for c in cols if (m := re.fullmatch(r"q_(\d+)", c)))
    if n is None:
        n = len(q_idx)
        if n == 0:
            raise LogFormatError(f"{src}: the log has no joint position columns q_1, q_2, ...", ["q_1"])
    missing_q = [f"q_{i}" for i in range(1, n + 1) if i not in q_idx]
    extra_q = [f"q_{i}" for i in q_idx if i > n]
    who = f"robot {robot_name!r}" if robot_name else "the robot"
    if missing_q or extra_q:
        found = f"q_1..q_{max(q_idx)}" if q_idx else "no q_ column"
        raise LogFormatError(
            f"{src}: {who} has {n} joints, the log has {len(q_idx)} joint columns ({found}); "
            + (f"missing {', '.join(missing_q)}; " if missing_q else "")
            + "replay it with the robot it was written for (elasticjoint replay --robot NAME)",
            missing=missing_q,
        )
    names = meta.get("joint_names")
    if robot_name and names and len(names) != n:
        raise LogFormatError(f"{src}: the log's joints {names} are not those of {who}", missing=[])
    q = np.column_stack([np.asarray(cols[f"q_{i}"], dtype=float) for i in range(1, n + 1)])
    if q.shape[0] != t.size or not np.all(np.isfinite(q)):
        raise LogFormatError(f"{src}: the joint positions q_1..q_{n} must be finite, one per sample of t")

    sigma = np.asarray(cols["sigma"], dtype=float) if "sigma" in cols else None
    # a NaN or empty detector field would be drawn as "no collision": refuse it, naming the row
    for name in ("sigma", "collision"):
        if name in cols:
            values = np.asarray(cols[name], dtype=float)
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise LogFormatError(
                    f"{src}: column {name} is empty or not finite in {bad.size} row(s), the first data row "
                    f"{int(bad[0]) + 1} (t = {float(np.asarray(cols['t'])[bad[0]]):g} s): the replay cannot tell "
                    "whether the detector fired there",
                    [name],
                )
    scenario_name = (meta.get("metadata") or {}).get("scenario")
    if threshold is None and meta.get("threshold") is not None:
        known_threshold: float | None = float(meta["threshold"])
    else:
        known_threshold = None if threshold is None else float(threshold)
        if known_threshold is None and scenario_name:
            from ..experiments.presets import SCENARIOS

            if scenario_name in SCENARIOS:
                known_threshold = float(SCENARIOS[scenario_name].monitor.threshold)
    if threshold is not None:
        if not (math.isfinite(float(threshold)) and float(threshold) > 0):
            raise ParameterError("threshold", threshold, "must be a positive number [W]")
        if sigma is None:
            raise LogFormatError(
                f"{src}: a threshold was given but the log lacks the residual column sigma", missing=["sigma"]
            )
        detected = np.abs(sigma) > float(threshold)
    elif "collision" in cols:
        detected = np.nan_to_num(np.asarray(cols["collision"], dtype=float)) != 0
        if known_threshold is None and sigma is not None and detected.any():
            # the smallest |sigma| the log flags: just above eps at the log's rate
            known_threshold = float(np.min(np.abs(sigma[detected])))
    elif sigma is not None and known_threshold is not None:
        detected = np.abs(sigma) > known_threshold
    else:
        raise LogFormatError(
            f"{src}: the log lacks the detector state: the column collision "
            "(or sigma, with a threshold: elasticjoint replay --threshold EPS)",
            missing=["collision"] if sigma is not None else ["collision", "sigma"],
        )

    tip = _group(cols, ["tip_x", "tip_y", "tip_z"], "actual tool-tip columns", src)
    tip_d = _group(cols, ["tip_d_x", "tip_d_y", "tip_d_z"], "desired tool-tip columns", src)
    labels: list[str] = []
    for c in cols:
        m = re.fullmatch(r"contact_(.+)_[pf][xyz]", c)
        if m and m.group(1) not in labels:
            labels.append(m.group(1))
    contacts: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for lab in labels:
        p = _group(cols, [f"contact_{lab}_p{a}" for a in "xyz"], f"contact {lab} columns", src)
        f = _group(cols, [f"contact_{lab}_f{a}" for a in "xyz"], f"contact {lab} columns", src)
        assert p is not None and f is not None
        contacts[lab] = (np.nan_to_num(p), np.nan_to_num(f))
    for name, arr in (("tip", tip), ("tip_d", tip_d)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise LogFormatError(f"{src}: the {name}_x/y/z columns must be finite")
    title = meta.get("title") or (meta.get("metadata") or {}).get("title") or Path(src).stem
    return ReplayData(
        t=t,
        q=q,
        detected=np.asarray(detected, dtype=bool),
        sigma=sigma,
        threshold=known_threshold,
        tip=tip,
        tip_desired=tip_d,
        contacts=contacts,
        robot_name=meta.get("robot_name"),
        title=str(title),
    )


def _resolve_robot(robot: Any, meta: Mapping[str, Any]) -> Any:
    """The ElasticRobot to draw: the one given, the one named, or the one the log names."""
    from ..model.loading import load_robot
    from ..model.robot import ElasticRobot

    if isinstance(robot, ElasticRobot):
        return robot
    return load_robot(robot or meta.get("robot_name") or "elbow3r")


def prepare_replay(source: Any, robot: Any, threshold: float | None) -> tuple[ReplayData, Any]:
    if isinstance(source, ReplayData):  # already what a replay draws
        return source, _resolve_robot(robot if robot is not None else source.robot_name, {})
    read = _columns_of(source)
    robot_obj = _resolve_robot(robot, read[1])
    data = _replay_data(read, robot_obj.n, threshold, robot_obj.name)
    return data, robot_obj
