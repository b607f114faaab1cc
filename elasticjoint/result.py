"""The result of a run: time-stamped arrays at the control rate, how they were made, and their files."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SimulationResult", "STATE_COLUMNS"]

#: The per-joint column groups of every log, in order.
STATE_COLUMNS = ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext")


@dataclass
class SimulationResult:
    """A run: time-stamped arrays sampled at the control rate, and how they were made.

    Attributes:
        t: sample times [s] (N,).
        q, dq, theta, dtheta: true state (N, n) [rad], [rad/s].
        tau_m: motor torque commanded at each sample, applied until the next [Nm] (N, n).
        tau_J: true elastic joint torque [Nm] (N, n).
        tau_ext: external joint torque at each sample [Nm] (N, n).
        energy: true total energy ``E_J`` (eq. 8) [J] (N,).
        signals: monitor outputs by name, (N,) or (N, k).
        columns: further logged columns by name, (N,) or (N, k).
        robot_name, joint_names: the robot.
        plant_step, control_period: the rates [s].
        wall_time: seconds the loop took.
        metadata: how the run was produced (scenario, parameters).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tau_m: np.ndarray
    tau_J: np.ndarray
    tau_ext: np.ndarray
    energy: np.ndarray
    robot_name: str
    joint_names: tuple[str, ...]
    plant_step: float
    control_period: float
    wall_time: float = 0.0
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        span = float(self.t[-1] - self.t[0]) if self.t.size else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")

    def column_arrays(self) -> dict[str, np.ndarray]:
        """Every log column as a 1-D array, in CSV order."""
        out: dict[str, np.ndarray] = {"t": self.t}
        for group in STATE_COLUMNS:
            arr = getattr(self, group)
            for i in range(self.n):
                out[f"{group}_{i + 1}"] = arr[:, i]
        out["energy"] = self.energy
        for mapping in (self.signals, self.columns):
            for name, arr in mapping.items():
                arr = np.asarray(arr)
                if arr.ndim == 1:
                    out[name] = arr
                else:
                    for i in range(arr.shape[1]):
                        out[f"{name}_{i + 1}"] = arr[:, i]
        return out

    def to_dataframe(self) -> Any:
        """The log as a pandas DataFrame, one row per sample."""
        import pandas as pd

        return pd.DataFrame(self.column_arrays())

    def to_csv(self, path: str | Path) -> Path:
        """Write the log as CSV (columns ``t, q_1..q_n, ..., energy, <signals>``).

        Floats are written with ``%.10g``, NaN as an empty field: the file
        pandas' ``DataFrame.to_csv(index=False, float_format="%.10g")`` writes
        (it is used for columns of other types), byte for byte, in a fraction
        of its time.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        text = _csv_text(self.column_arrays())
        if text is None:
            self.to_dataframe().to_csv(path, index=False, float_format="%.10g")
        else:
            path.write_text(text)
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write the log's columns as Parquet (float64 exactly; the columns of :meth:`to_csv`)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table({k: np.asarray(v) for k, v in self.column_arrays().items()}), path)
        return path

    def to_npz(self, path: str | Path) -> Path:
        """Write the log's columns and metadata as a compressed NPZ file."""
        import json

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "robot_name": self.robot_name,
            "joint_names": list(self.joint_names),
            "plant_step": self.plant_step,
            "control_period": self.control_period,
            "wall_time": self.wall_time,
            "metadata": self.metadata,
        }
        np.savez_compressed(path, **self.column_arrays(), __meta__=np.array(json.dumps(meta, default=str)))
        return path


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-by-row dot products of (N, n) arrays: the same sums as ``np.dot`` on each row."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


_PLAIN_NAME = re.compile(r"^[^,\"\r\n]*$")
_NAN_FIELD = re.compile(r"(^|,)nan(?=,|$)", re.MULTILINE)


def _csv_text(columns: Mapping[str, np.ndarray]) -> str | None:
    """The CSV text of float and integer columns as pandas writes it; None for anything else."""
    names = list(columns)
    if not names or not all(_PLAIN_NAME.match(name) and name.strip() == name and name for name in names):
        return None
    formats, lists = [], []
    for name in names:
        arr = np.asarray(columns[name])
        if arr.ndim != 1:
            return None
        if arr.dtype == np.float64:
            formats.append("%.10g")
        elif arr.dtype.kind in "iu":
            formats.append("%d")
        else:
            return None
        lists.append(arr.tolist())
    row = ",".join(formats)
    lines = [",".join(names)]
    lines.extend(row % values for values in zip(*lists, strict=True))
    text = "\n".join(lines) + "\n"
    return _NAN_FIELD.sub(r"\1", text) if "nan" in text else text
