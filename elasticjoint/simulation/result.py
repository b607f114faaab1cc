"""The result of a run: time-stamped arrays at the control rate, how they were made, and their files.

A log has one column per sampled quantity, in the order of
:meth:`SimulationResult.column_arrays`: ``t, q_1..q_n, dq_.., theta_..,
dtheta_.., tau_m_.., tau_J_.., tau_ext_.., energy``, then the signals and
the further columns (a vector ``r`` of width k as ``r_1..r_k``). It is
written and read through pyarrow:

* Parquet (:meth:`SimulationResult.to_parquet`,
  :meth:`SimulationResult.read_parquet`): the columns with their types and
  the run's description (:func:`log_header`) as JSON in the schema
  metadata, so a result comes back equal, bit for bit.
* CSV (:meth:`SimulationResult.to_csv`, :meth:`SimulationResult.read_csv`):
  a header row of the column names, one row per sample, shortest
  round-trip floats, NaN as an empty field; it carries values only.

:func:`read_log` reads either by the file's suffix.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._json import json_default
from ..errors import LogError, ParameterError

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = [
    "SimulationResult",
    "STATE_COLUMNS",
    "UNITS",
    "LOG_FORMAT",
    "LOG_FORMAT_VERSION",
    "read_log",
    "read_log_columns",
    "read_log_header",
]

#: The per-joint column groups of every log, in order.
STATE_COLUMNS = ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext")

#: The unit of each column group of a log that has a fixed one.
UNITS: dict[str, str] = {
    "t": "s",
    "q": "rad",
    "dq": "rad/s",
    "theta": "rad",
    "dtheta": "rad/s",
    "tau_m": "Nm",
    "tau_J": "Nm",
    "tau_ext": "Nm",
    "energy": "J",
}

#: The ``format`` entry of a log header, and the newest header version this module reads.
LOG_FORMAT = "elasticjoint-log"
LOG_FORMAT_VERSION = 1

#: The schema-metadata key under which a Parquet log keeps its header (JSON).
HEADER_KEY = b"elasticjoint"

_PARQUET_SUFFIXES = (".parquet", ".pq")
_CSV_SUFFIXES = (".csv", ".csv.gz")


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
        """Write the log as CSV (columns ``t, q_1..q_n, ..., energy, <signals>, <columns>``).

        The file is pyarrow's CSV: a header row of the (quoted) column names,
        one row per sample; floats in their shortest form that reads back to
        the same double (``0.1``, ``1e-05``, ``inf``), NaN as an empty field,
        integers as integers, booleans as ``true``/``false``.
        :meth:`read_csv` and ``pandas.read_csv`` read it.

        Args:
            path: the file to write; its folder is created if needed.

        Returns:
            The path written.

        Raises:
            ParameterError: a signal or column is not numeric, has another
                number of rows than ``t``, or names a log column twice.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_csv(_log_columns(self), path)
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write the log as a Parquet file, with the run's description inside.

        The columns are those of :meth:`column_arrays`, with their own types
        (an ``int8`` column stays ``int8``); the schema metadata holds, under
        the key ``elasticjoint``, the JSON :func:`log_header`: robot and joint
        names, rates, wall time, :attr:`metadata`, the signals and further
        columns with their widths, and the units of the column groups.
        :meth:`read_parquet` gives back an equal result.

        Args:
            path: the file to write; its folder is created if needed.

        Returns:
            The path written.

        Raises:
            ParameterError: :attr:`metadata` is not JSON-able (numpy scalars
                and arrays are written as numbers and lists), or a signal or
                column is not numeric, has another number of rows than
                ``t``, or names a log column twice.
        """
        import pyarrow.parquet as pq

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        columns = _log_columns(self)
        pq.write_table(_arrow_table(columns, log_schema(self, columns)), path)
        return path

    @classmethod
    def read_parquet(cls, path: str | Path) -> SimulationResult:
        """Read a log written by :meth:`to_parquet`.

        The arrays are the written ones bit for bit, with their types and
        shapes (a vector signal ``r`` is an (N, k) array again), read-only;
        the metadata is the written one after a JSON round trip (tuples
        become lists, numpy values numbers and lists). A Parquet file of
        log columns without the ``elasticjoint`` header is read like a CSV
        log (see :meth:`read_csv`).

        Args:
            path: a ``.parquet`` or ``.pq`` file (the suffix is not checked).

        Raises:
            LogError: the file is missing, not Parquet, its header is not
                one this version reads, or it lacks log columns (``.missing``
                names them).
        """
        path = Path(path)
        return _result_from_columns(*read_log_columns(path, format="parquet"), path)

    @classmethod
    def read_csv(cls, path: str | Path) -> SimulationResult:
        """Read a CSV log written by :meth:`to_csv` (or one with its columns).

        The values come back exactly: floats bit for bit, NaN from empty
        fields. What a CSV does not carry stays at a default:

        * ``robot_name`` is ``""``, ``joint_names`` is ``()``, ``plant_step``
          and ``control_period`` are NaN, ``wall_time`` is 0 and
          ``metadata`` is empty;
        * the joint count n is that of the ``q_1..q_n`` columns, and the
          state groups (``q``, ``dq``, ..., ``tau_ext``) are stacked into
          (N, n) arrays by their ``_1.._n`` suffixes; every other column is
          a 1-D entry of ``columns``, in the file's order: signals are not
          told from further columns, nor a vector signal ``r`` from its
          columns ``r_1..r_k``;
        * types: a CSV has none; every column of numbers is float64 (an
          ``int8`` flag comes back as 0.0/1.0, exact for integers up to
          2**53), a column of ``true``/``false`` bool. :meth:`read_parquet`
          keeps them.

        Args:
            path: a CSV file (the suffix is not checked; ``.gz`` is unzipped).

        Raises:
            LogError: the file is missing, not a readable CSV (for instance a
                truncated last row), has a non-numeric column, or lacks log
                columns (``.missing`` names them).
        """
        path = Path(path)
        return _result_from_columns(*read_log_columns(path, format="csv"), path)

    def to_npz(self, path: str | Path) -> Path:
        """Write the log's columns and metadata as a compressed NPZ file."""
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


# ---------------------------------------------------------------- writing


def _layout(mapping: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Name and width of each signal or further column: ``width`` None for (N,), k for (N, k)."""
    return [
        {"name": name, "width": None if np.ndim(arr) == 1 else int(np.shape(arr)[1])}
        for name, arr in mapping.items()
    ]


def log_header(result: SimulationResult) -> dict[str, Any]:
    """The description of a run that a Parquet log keeps beside its columns (JSON-able).

    Keys: ``format`` (:data:`LOG_FORMAT`), ``version``
    (:data:`LOG_FORMAT_VERSION`), ``robot_name``, ``joint_names``,
    ``plant_step``, ``control_period``, ``wall_time``, ``metadata``,
    ``signals`` and ``columns`` (lists of ``{"name", "width"}``, ``width``
    None for a 1-D entry, k for an (N, k) one, written as ``name_1..name_k``)
    and ``units`` (:data:`UNITS`, by column group).

    Raises:
        ParameterError: ``result.metadata`` is not JSON-able.
    """
    try:
        metadata = json.loads(json.dumps(result.metadata, default=json_default))
    except (TypeError, ValueError) as exc:
        raise ParameterError("metadata", result.metadata, f"must be JSON-able to be logged: {exc}") from exc
    return {
        "format": LOG_FORMAT,
        "version": LOG_FORMAT_VERSION,
        "robot_name": str(result.robot_name),
        "joint_names": [str(name) for name in result.joint_names],
        "plant_step": float(result.plant_step),
        "control_period": float(result.control_period),
        "wall_time": float(result.wall_time),
        "metadata": metadata,
        "signals": _layout(result.signals),
        "columns": _layout(result.columns),
        "units": dict(UNITS),
    }


def _log_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """:meth:`SimulationResult.column_arrays`, checked: numeric 1-D columns of N rows, no name twice."""
    rows = np.shape(result.t)[0]
    seen: dict[str, str] = {}
    for group in ("t", *STATE_COLUMNS, "energy"):
        for name in [group] if group in ("t", "energy") else [f"{group}_{i + 1}" for i in range(result.n)]:
            seen[name] = group
    for kind, mapping in (("signals", result.signals), ("columns", result.columns)):
        for name, value in mapping.items():
            arr = np.asarray(value)
            if arr.ndim not in (1, 2) or arr.shape[0] != rows or arr.dtype.kind not in "biuf":
                raise ParameterError(
                    f"{kind}[{name!r}]",
                    f"{arr.dtype} array of shape {arr.shape}",
                    f"a log column must be a numeric (N,) or (N, k) array, N = {rows} samples",
                )
            names = [name] if arr.ndim == 1 else [f"{name}_{i + 1}" for i in range(arr.shape[1])]
            for col in names:
                if col in seen:
                    raise ParameterError(
                        f"{kind}[{name!r}]", col, f"names the log column {col!r} of {seen[col]!r} again"
                    )
                seen[col] = name
    columns = result.column_arrays()
    for name, arr in columns.items():
        if arr.shape != (rows,):
            raise ParameterError(
                name, f"array of shape {arr.shape}", f"a log column must have N = {rows} rows"
            )
    return columns


def _arrow_type(arr: np.ndarray) -> pa.DataType:
    import pyarrow as pa

    return pa.from_numpy_dtype(arr.dtype)


def log_schema(result: SimulationResult, columns: Mapping[str, np.ndarray] | None = None) -> pa.Schema:
    """The Arrow schema of a result's log: one field per column, the header as metadata.

    A writer of several row groups (``pyarrow.parquet.ParquetWriter``) can
    open its file with the schema of the first chunk and write every chunk
    (:func:`_arrow_table`) with it.

    Args:
        result: the run (its first chunk, for a chunked writer).
        columns: its checked columns, when already at hand.

    Returns:
        The schema: fields named and typed like the columns (an ``int8``
        column as ``int8``), metadata ``{HEADER_KEY: json(log_header(result))}``.

    Raises:
        ParameterError: as :meth:`SimulationResult.to_parquet`.
    """
    import pyarrow as pa

    columns = _log_columns(result) if columns is None else columns
    fields = [pa.field(name, _arrow_type(arr), nullable=False) for name, arr in columns.items()]
    header = json.dumps(log_header(result), separators=(",", ":"))
    return pa.schema(fields, metadata={HEADER_KEY: header.encode()})


def _arrow_table(
    columns: Mapping[str, np.ndarray], schema: pa.Schema | None = None, *, nan_as_null: bool = False
) -> pa.Table:
    """The columns as an Arrow table (NaN kept as a float, or as null with ``nan_as_null``)."""
    import pyarrow as pa

    arrays = [pa.array(np.ascontiguousarray(arr), from_pandas=nan_as_null) for arr in columns.values()]
    if schema is not None:
        return pa.Table.from_arrays(arrays, schema=schema)
    return pa.Table.from_arrays(arrays, names=list(columns))


#: Rows per batch when a log is written as CSV (bounded memory for any length of log).
CSV_BATCH_ROWS = 65536


def _write_csv(columns: Mapping[str, np.ndarray], sink: Any, batch_rows: int = CSV_BATCH_ROWS) -> None:
    """Write the columns as CSV through pyarrow, ``batch_rows`` rows at a time: NaN (a null) as an empty field.

    The same text as one ``pyarrow.csv.write_csv`` of the whole table, in memory
    bounded by one batch (an hour's log at 1 kHz is 3.6 million rows).
    """
    import pyarrow.csv as pacsv

    rows = len(next(iter(columns.values()))) if columns else 0
    first = _arrow_table({k: v[:batch_rows] for k, v in columns.items()}, nan_as_null=True)
    with pacsv.CSVWriter(sink, first.schema) as writer:
        writer.write_table(first)
        for i in range(batch_rows, rows, batch_rows):
            writer.write_table(_arrow_table({k: v[i : i + batch_rows] for k, v in columns.items()}, nan_as_null=True))


def csv_text(columns: Mapping[str, np.ndarray]) -> str:
    """The CSV text :meth:`SimulationResult.to_csv` writes for these 1-D columns, in memory."""
    import pyarrow as pa

    sink = pa.BufferOutputStream()
    _write_csv(columns, sink)
    return sink.getvalue().to_pybytes().decode()


# ---------------------------------------------------------------- reading


def _log_kind(path: Path) -> str:
    """``"parquet"`` or ``"csv"`` by the file's suffix; LogError for another suffix."""
    name = path.name.lower()
    if name.endswith(_PARQUET_SUFFIXES):
        return "parquet"
    if name.endswith(_CSV_SUFFIXES):
        return "csv"
    raise LogError(f"unknown log format {path.suffix or '(no suffix)'!r}: expected a .parquet, .pq or .csv file", path)


def _existing(path: str | os.PathLike[str], format: str | None) -> tuple[Path, str]:
    path = Path(path)
    if format is None:
        format = _log_kind(path)
    elif format not in ("csv", "parquet"):
        raise ParameterError("format", format, "must be 'csv', 'parquet' or None (from the suffix)")
    if not path.is_file():
        raise LogError("log file not found", path, missing=[str(path)])
    return path, format


def _parse_header(metadata: Mapping[bytes, bytes] | None, path: Path) -> dict[str, Any] | None:
    """The log header in Parquet schema metadata, checked; None when there is none."""
    raw = (metadata or {}).get(HEADER_KEY)
    if raw is None:
        return None
    try:
        header = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LogError(f"its {HEADER_KEY.decode()!r} metadata is not JSON: {exc}", path) from exc
    if not isinstance(header, dict) or header.get("format") != LOG_FORMAT:
        raise LogError(f"its {HEADER_KEY.decode()!r} metadata is not a {LOG_FORMAT!r} header", path)
    version = header.get("version")
    if not isinstance(version, int) or not 1 <= version <= LOG_FORMAT_VERSION:
        raise LogError(f"its log header has version {version!r}; this version reads 1..{LOG_FORMAT_VERSION}", path)
    for key, kind in (
        ("robot_name", str),
        ("joint_names", list),
        ("plant_step", (int, float)),
        ("control_period", (int, float)),
        ("wall_time", (int, float)),
        ("metadata", dict),
        ("signals", list),
        ("columns", list),
    ):
        if not isinstance(header.get(key), kind):
            raise LogError(f"its log header's {key!r} is {header.get(key)!r}", path, missing=[key])
    return header


def read_log_header(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The header of a Parquet log (see :func:`log_header`), read from its footer alone.

    Returns:
        The header, or None for a Parquet file without one (or a CSV log:
        a CSV carries none).

    Raises:
        LogError: the file is missing, of an unknown kind, not Parquet, or
            its header is not one this version reads.
    """
    path, kind = _existing(path, None)
    if kind == "csv":
        return None
    import pyarrow as pa

    try:
        metadata = _footer_metadata(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogError(f"is not a readable Parquet file: {exc}", path) from exc
    return _parse_header(metadata, path)


def _footer_metadata(path: Path) -> Mapping[bytes, bytes] | None:
    """The file's key-value metadata: the schema's, and what a streamed log's writer added on closing
    (its wall time), which wins."""
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.metadata


def _csv_table(path: Path) -> pa.Table:
    """The CSV file as an Arrow table, every column of numbers as float64.

    A CSV does not tell a float column of whole numbers from an integer
    column: both are read as float64, so that floats come back bit for bit
    (``-0`` as -0.0) and integers exactly up to 2**53. Which columns hold
    numbers (or only empty fields) is pyarrow's inference on the first block
    of the file; ``true``/``false`` columns stay bool, others are refused
    by :func:`_numpy_columns`.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from ..logs.reader import unfinished_row

    def numeric(kind: pa.DataType) -> bool:
        return pa.types.is_integer(kind) or pa.types.is_floating(kind) or pa.types.is_null(kind)

    cut = None if str(path).endswith(".gz") else unfinished_row(path)
    if cut is not None:  # its last number may be cut after any digit: refused, not read as another
        raise LogError("is not a readable CSV log: it ends inside this row, without a line end (cut short)", path, row=cut)

    try:
        with pacsv.open_csv(path) as reader:
            first = reader.schema
        types = {f.name: pa.float64() for f in first if numeric(f.type)}
        return pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(column_types=types))
    except (OSError, pa.ArrowException) as exc:
        row = _bad_csv_row(path)
        raise LogError(f"is not a readable CSV log: {exc}", path, row=row) from exc


def _bad_csv_row(path: Path) -> int | None:
    """The first data row (1-based, after the header) whose field count differs from the header's, or None."""
    import csv
    import gzip

    opener = gzip.open if str(path).endswith(".gz") else open
    try:
        with opener(path, "rt", newline="") as f:
            rows = csv.reader(f)
            header = next(rows, None)
            if header is None:
                return None
            for i, fields in enumerate(rows, start=1):
                if len(fields) != len(header):
                    return i
    except (OSError, UnicodeDecodeError, csv.Error):
        return None
    return None


def _numpy_columns(table: pa.Table, path: Path) -> dict[str, np.ndarray]:
    """Each column of the table as a read-only 1-D numpy array (floats and integers with nulls: NaN)."""
    import pyarrow as pa

    names = table.column_names
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise LogError(f"has the column(s) {', '.join(twice)} more than once", path)
    out: dict[str, np.ndarray] = {}
    for name, col in zip(names, table.columns, strict=True):
        kind = col.type
        if pa.types.is_null(kind):  # a column of empty fields
            arr = np.full(len(col), np.nan)
        elif pa.types.is_floating(kind) or pa.types.is_integer(kind):
            arr = col.to_numpy()  # NaN for the nulls (an integer column then becomes float64)
        elif pa.types.is_boolean(kind) and col.null_count == 0:
            arr = col.to_numpy()
        else:
            what = f"{kind} with empty fields" if pa.types.is_boolean(kind) else str(kind)
            raise LogError(f"its column {name!r} is not numeric ({what})", path, missing=[])
        arr.setflags(write=False)
        out[name] = arr
    return out


def read_log_columns(
    path: str | os.PathLike[str], format: str | None = None
) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
    """The columns of a CSV or Parquet log file as they are in it, and its header.

    The columns are not checked to make a log (:func:`read_log` does
    that): a reader of some of them (the replay) can check its own.

    Args:
        path: the file.
        format: ``"csv"`` or ``"parquet"``; None: by the suffix
            (``.parquet``/``.pq``, ``.csv``/``.csv.gz``).

    Returns:
        (name -> read-only 1-D array in the file's order, the Parquet
        header or None).

    Raises:
        LogError: the suffix is unknown, the file is missing or not
            readable as the format, or has a non-numeric or repeated column.
        ParameterError: ``format`` is another string.
    """
    path, kind = _existing(path, format)
    import pyarrow as pa

    if kind == "csv":
        return _numpy_columns(_csv_table(path), path), None
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogError(f"is not a readable Parquet file: {exc}", path) from exc
    return _numpy_columns(table, path), _parse_header(_footer_metadata(path), path)


def _stack(cols: Mapping[str, np.ndarray], names: list[str], rows: int, dtype: Any = None) -> np.ndarray:
    """The named 1-D columns side by side, (rows, len(names)), read-only."""
    arr = np.empty((rows, len(names)), dtype=dtype or np.result_type(*(cols[c] for c in names)))
    for i, name in enumerate(names):
        arr[:, i] = cols[name]
    arr.setflags(write=False)
    return arr


def _result_from_columns(
    cols: dict[str, np.ndarray], header: dict[str, Any] | None, path: Path
) -> SimulationResult:
    """A result from a log's columns and its header (None: the defaults of :meth:`SimulationResult.read_csv`)."""
    if "t" not in cols:
        raise LogError("is not a run log: it has no time column t", path, missing=["t"])
    rows = cols["t"].shape[0]
    if header is not None:
        n = len(header["joint_names"])
    else:
        q_idx = [int(m.group(1)) for c in cols if (m := re.fullmatch(r"q_([1-9]\d*)", c))]
        if not q_idx:
            raise LogError("is not a run log: it has no joint position columns q_1, q_2, ...", path, missing=["q_1"])
        n = max(q_idx)
    groups = {g: [f"{g}_{i}" for i in range(1, n + 1)] for g in STATE_COLUMNS}
    layout: dict[str, list[dict[str, Any]]] = {"signals": [], "columns": []}
    if header is not None:
        layout = {key: header[key] for key in layout}
    numeric = ["t", *(c for names in groups.values() for c in names), "energy"]
    wanted = numeric[1:]
    for key in layout:
        for entry in layout[key]:
            width = entry.get("width") if isinstance(entry, dict) else None
            if (
                not isinstance(entry, dict)
                or not isinstance(entry.get("name"), str)
                or not (width is None or (type(width) is int and width >= 1))
            ):
                raise LogError(f"its log header's {key!r} has the entry {entry!r}", path, missing=[key])
            name = entry["name"]
            wanted += [name] if width is None else [f"{name}_{i}" for i in range(1, width + 1)]
    missing = [c for c in wanted if c not in cols]
    if missing:
        raise LogError(f"is not a complete run log: it lacks the column(s) {', '.join(missing)}", path, missing=missing)
    for name in numeric:
        if cols[name].dtype.kind not in "iuf":
            raise LogError(f"its column {name!r} must hold numbers, not {cols[name].dtype}", path, missing=[])

    def floats(name: str) -> np.ndarray:
        arr = cols[name] if cols[name].dtype == np.float64 else cols[name].astype(np.float64)
        arr.setflags(write=False)
        return arr

    state = {g: _stack(cols, names, rows, np.float64) for g, names in groups.items()}
    parts: dict[str, dict[str, np.ndarray]] = {"signals": {}, "columns": {}}
    used = {"t", *wanted}
    for key, entries in layout.items():
        for entry in entries:
            name, width = entry["name"], entry.get("width")
            if width is None:
                parts[key][name] = cols[name]
            else:
                parts[key][name] = _stack(cols, [f"{name}_{i}" for i in range(1, width + 1)], rows)
    for name, arr in cols.items():  # columns no header names: 1-D further columns
        if name not in used:
            parts["columns"][name] = arr
    if header is None:
        described: dict[str, Any] = {
            "robot_name": "",
            "joint_names": (),
            "plant_step": math.nan,
            "control_period": math.nan,
            "wall_time": 0.0,
            "metadata": {},
        }
    else:
        described = {
            "robot_name": header["robot_name"],
            "joint_names": tuple(str(name) for name in header["joint_names"]),
            "plant_step": float(header["plant_step"]),
            "control_period": float(header["control_period"]),
            "wall_time": float(header["wall_time"]),
            "metadata": header["metadata"],
        }
    return SimulationResult(
        t=floats("t"),
        energy=floats("energy"),
        **state,
        signals=parts["signals"],
        columns=parts["columns"],
        **described,
    )


def read_log(path: str | os.PathLike[str]) -> SimulationResult:
    """Read a log file by its suffix: ``.parquet``/``.pq`` as
    :meth:`SimulationResult.read_parquet`, ``.csv`` (or ``.csv.gz``) as
    :meth:`SimulationResult.read_csv`.

    Raises:
        LogError: the suffix is another, or the file is missing, unreadable
            or not a log; the message and ``.path`` name the file.
    """
    path = Path(path)
    if _log_kind(path) == "parquet":
        return SimulationResult.read_parquet(path)
    return SimulationResult.read_csv(path)


# ---------------------------------------------------------------- streamed logs
class LogWriter:
    """A run's log appended to a Parquet file chunk by chunk, in memory bounded by one chunk.

    ``simulate(..., log=path)`` writes through it: each chunk is a
    :class:`SimulationResult` of consecutive samples, written as one row
    group with the schema of the first; :meth:`close` records the run's wall
    time in the file's header. :func:`open_log` reads the file back lazily.

    Args:
        path: the ``.parquet`` file to write (its folder is created if needed).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in _PARQUET_SUFFIXES:
            raise ParameterError("log", str(path), f"must name a Parquet file ({', '.join(_PARQUET_SUFFIXES)})")
        if self.path.is_dir():
            raise ParameterError("log", str(path), "is a directory")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer: Any = None
        self._schema: Any = None
        self._header: dict[str, Any] | None = None
        self.rows = 0

    def write(self, chunk: SimulationResult) -> None:
        """Append the samples of ``chunk`` (a result of consecutive samples, after the last written)."""
        import pyarrow.parquet as pq

        columns = _log_columns(chunk)
        if self._writer is None:
            self._schema = log_schema(chunk, columns)
            self._header = log_header(chunk)
            self._writer = pq.ParquetWriter(self.path, self._schema)
        self._writer.write_table(_arrow_table(columns, self._schema))
        self.rows += int(np.shape(chunk.t)[0])

    def close(self, wall_time: float | None = None, metadata: Mapping[str, Any] | None = None) -> Path:
        """Finish the file, recording ``wall_time`` [s] and more ``metadata`` in its header; the path written."""
        if self._writer is not None:
            if self._header is not None and (wall_time is not None or metadata):
                header = dict(self._header)
                if wall_time is not None:
                    header["wall_time"] = float(wall_time)
                if metadata:
                    header["metadata"] = {**header["metadata"], **json.loads(json.dumps(dict(metadata), default=json_default))}
                self._writer.add_key_value_metadata({HEADER_KEY.decode(): json.dumps(header, separators=(",", ":"))})
            self._writer.close()
            self._writer = None
        return self.path


class _LazyColumns(Mapping[str, np.ndarray]):
    """Signals or further columns of a streamed log, each read from the file when first used."""

    def __init__(self, owner: _StreamedResult, entries: list[dict[str, Any]]) -> None:
        self._owner = owner
        self._entries = {e["name"]: e.get("width") for e in entries}
        self._loaded: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._entries:
            raise KeyError(name)
        if name not in self._loaded:
            width = self._entries[name]
            names = [name] if width is None else [f"{name}_{i}" for i in range(1, width + 1)]
            cols = self._owner._read(names)
            arr = cols[name] if width is None else _stack(cols, names, self._owner._rows)
            arr.setflags(write=False)
            self._loaded[name] = arr
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)


class _StreamedResult(SimulationResult):
    """A :class:`SimulationResult` whose arrays stay in their Parquet file until used (see :func:`open_log`)."""

    def __init__(self, path: Path, header: dict[str, Any], rows: int) -> None:  # noqa: D107
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_rows", rows)
        self.robot_name = header["robot_name"]
        self.joint_names = tuple(header["joint_names"])
        self.plant_step = float(header["plant_step"])
        self.control_period = float(header["control_period"])
        self.wall_time = float(header["wall_time"])
        self.metadata = dict(header["metadata"])
        self.signals = _LazyColumns(self, header["signals"])  # type: ignore[assignment]
        self.columns = _LazyColumns(self, header["columns"])  # type: ignore[assignment]

    def _read(self, names: list[str]) -> dict[str, np.ndarray]:
        import pyarrow.parquet as pq

        table = pq.read_table(self._path, columns=names)
        return _numpy_columns(table, self._path)

    def __getattr__(self, name: str) -> Any:
        # called only for what is not loaded yet: the state groups, t and energy
        if name in ("t", "energy"):
            arr = self._read([name])[name].astype(np.float64)
        elif name in STATE_COLUMNS:
            names = [f"{name}_{i + 1}" for i in range(len(self.joint_names))]
            arr = _stack(self._read(names), names, self._rows, np.float64)
        else:
            raise AttributeError(name)
        arr.setflags(write=False)
        object.__setattr__(self, name, arr)
        return arr

    @property
    def n(self) -> int:
        return len(self.joint_names)

    def column_arrays(self) -> dict[str, np.ndarray]:
        """Every column, read from the file (all of them: the whole log in memory)."""
        return dict(self._read(None))  # type: ignore[arg-type]

    def to_csv(self, path: str | Path, batch_rows: int = CSV_BATCH_ROWS) -> Path:
        """Write the log as CSV, one Parquet row group at a time (bounded memory)."""
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        source = pq.ParquetFile(self._path)
        writer = None
        try:
            for batch in source.iter_batches(batch_size=batch_rows):
                cols = {name: batch.column(i).to_numpy(zero_copy_only=False) for i, name in enumerate(batch.schema.names)}
                table = _arrow_table(cols, nan_as_null=True)
                if writer is None:
                    writer = pacsv.CSVWriter(path, table.schema)
                writer.write_table(table)
        finally:
            if writer is not None:
                writer.close()
        return path


def open_log(path: str | os.PathLike[str]) -> SimulationResult:
    """A Parquet log (written by ``simulate(..., log=path)`` or :meth:`SimulationResult.to_parquet`),
    read lazily: each array is read from the file when it is first used.

    Raises:
        LogError: the file is missing, not Parquet, or has no ``elasticjoint`` header.
    """
    import pyarrow.parquet as pq

    p, kind = _existing(path, "parquet")
    header = read_log_header(p)
    if header is None:
        raise LogError("has no elasticjoint log header: read it with read_log", p, missing=[HEADER_KEY.decode()])
    rows = pq.ParquetFile(p).metadata.num_rows
    return _StreamedResult(p, header, rows)
