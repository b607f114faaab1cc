"""Reading a robot's log: CSV or Parquet, streamed in chunks, columns by libfranka's names.

A log is a table with one row per sample: a time column ``t`` [s] and, per
signal, one column per joint. The signals are named as libfranka's
``RobotState``:

=========================  ===========================================  ============
signal                     meaning                                      unit
=========================  ===========================================  ============
``q``, ``dq``              link positions and velocities                rad, rad/s
``theta``, ``dtheta``      motor positions and velocities (link side)   rad, rad/s
``tau_J``                  joint torque sensors                         Nm
``tau_J_d``                commanded joint torque                       Nm
``tau_ext_hat_filtered``   the controller's own external-torque estimate Nm
``tau_m``                  motor torque commanded for the next period   Nm
=========================  ===========================================  ============

Each signal's joint columns carry any common index suffix: ``q1..q7``,
``q_1..q_7``, ``q[0]..q[6]`` or ``q_0..q_6`` (0- or 1-based, decided by the
indices present). A column map renames a signal's prefix, e.g.
``{"tau_J": "tau_measured_raw"}`` reads ``tau_measured_raw1..7`` as ``tau_J``
(and ``{"t": "time"}`` the time column). The simulator's own logs
(:meth:`~elasticjoint.simulation.result.SimulationResult.to_csv`, ``to_parquet``) use
``q_1 .. q_n`` and are read the same way.

What the reader does with imperfect time:

* Irregular sampling is kept as it is: every sample carries its own time, and
  the monitors' discretisations use the actual period ``t_k - t_(k-1)``.
* A gap, an interval longer than ``gap_periods`` median periods (default 5),
  ends a segment; the next sample starts a new one (the monitors restart
  there). Gaps are reported in :class:`LogScan`.
* A row with a NaN (or an empty field) in a column the reader uses is dropped,
  reported, and ends the segment like a gap.
* Time that does not increase is refused with the row number (1 = the first
  row after the header): :class:`~elasticjoint.errors.LogError`.
* A signal with a number of joint columns other than the robot's is refused,
  naming both counts.

The file is read in chunks of ``chunk_rows`` rows (pandas' chunked CSV
reader, pyarrow's Parquet batches), so memory stays bounded whatever the
log's length.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError

__all__ = ["LogChunk", "LogScan", "LogReader"]

#: The per-joint signals a log may hold (libfranka's ``RobotState`` names, plus ``tau_m``).
LOG_SIGNALS = ("q", "dq", "theta", "dtheta", "tau_J", "tau_J_d", "tau_ext_hat_filtered", "tau_m")

#: The signals the torque sign applies to.
TORQUE_SIGNALS = ("tau_J", "tau_J_d", "tau_ext_hat_filtered", "tau_m")

_TIME_NAMES = ("t", "time")
_PARQUET_SUFFIXES = (".parquet", ".pq")
_CSV_SUFFIXES = (".csv", ".gz", ".txt", ".bz2", ".xz", ".zip")


def unfinished_row(path: str | Path) -> int | None:
    """The data row (1 = the first after the header) a plain-text CSV file ends inside, or None.

    A log written row by row ends with a line end; one that does not was cut short (its writer
    stopped mid-row), and the last number of its last row may be cut after any digit, which reads
    as another number. None too for an empty file or one without a complete header line.
    """
    try:
        with open(path, "rb") as f:
            if f.seek(0, 2) == 0:
                return None
            f.seek(-1, 2)
            if f.read(1) in (b"\n", b"\r"):
                return None
            f.seek(0)
            lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 20), b""))
    except OSError:
        return None
    return lines or None


def parse_column_map(text: str | Mapping[str, str] | None) -> dict[str, str]:
    """``"tau_J=tau_measured_raw,t=time"`` -> ``{"tau_J": "tau_measured_raw", "t": "time"}``.

    Raises:
        LogError: an entry is not ``signal=column`` or names an unknown signal.
    """
    if text is None:
        return {}
    items = text.items() if isinstance(text, Mapping) else (
        tuple(part.split("=", 1)) if "=" in part else (part, None) for part in str(text).split(",") if part.strip()
    )
    out: dict[str, str] = {}
    for key, value in items:
        key = str(key).strip()
        if value is None or not str(value).strip():
            raise LogError(f"column map entry {key!r} must be signal=column (e.g. tau_J=tau_measured_raw)")
        if key not in LOG_SIGNALS and key != "t":
            raise LogError(f"column map names unknown signal {key!r}; signals: t, {', '.join(LOG_SIGNALS)}")
        out[key] = str(value).strip()
    return out


def _joint_columns(names: Sequence[str], prefix: str) -> dict[int, str]:
    pattern = re.compile(rf"^{re.escape(prefix)}(?:_?(\d+)|\[(\d+)\])$")
    found: dict[int, str] = {}
    for name in names:
        m = pattern.match(name)
        if m:
            found[int(m.group(1) or m.group(2))] = name
    return found


def resolve_columns(
    names: Sequence[str], n_joints: int, columns: Mapping[str, str] | None = None, path: Any = None
) -> tuple[str, dict[str, tuple[str, ...]]]:
    """The time column and, per signal present, its joint columns in joint order.

    Args:
        names: the log's column names.
        n_joints: the robot's number of joints.
        columns: signal -> column prefix (see :func:`parse_column_map`).
        path: the log, for messages.

    Raises:
        LogError: no time column, a mapped prefix with no column, indices that
            are not ``0..n-1`` or ``1..n``, or a joint count other than the robot's.
    """
    cmap = dict(columns or {})
    names = list(names)
    if "t" in cmap:
        if cmap["t"] not in names:
            raise LogError(f"time column {cmap['t']!r} not found; columns: {names[:12]}", path, column=cmap["t"])
        time_col = cmap["t"]
    else:
        time_col = next((c for c in _TIME_NAMES if c in names), "")
        if not time_col:
            raise LogError(f"no time column (t or time; map another with t=NAME); columns: {names[:12]}", path)
    found: dict[str, tuple[str, ...]] = {}
    for signal in LOG_SIGNALS:
        prefix = cmap.get(signal, signal)
        cols = _joint_columns(names, prefix)
        if not cols:
            if signal in cmap:
                raise LogError(f"no columns {prefix}1.., {prefix}_1.. or {prefix}[0].. for {signal}", path, column=prefix)
            continue
        idx = sorted(cols)
        base = idx[0]
        if base not in (0, 1) or idx != list(range(base, base + len(idx))):
            raise LogError(
                f"the joint indices of {prefix} are {idx}: expected 1..{len(idx)} or 0..{len(idx) - 1}",
                path,
                column=prefix,
            )
        if len(idx) != n_joints:
            raise LogError(
                f"the log has {len(idx)} joints ({prefix}: {cols[idx[0]]}..{cols[idx[-1]]}), the robot has {n_joints}",
                path,
                column=prefix,
            )
        found[signal] = tuple(cols[i] for i in idx)
    return time_col, found


@dataclass(frozen=True)
class LogChunk:
    """A run of consecutive valid samples of a log (NaN rows removed).

    Attributes:
        t: sample times [s] (N,).
        signals: signal name -> (N, n) array (torques with the reader's sign applied).
        segment: the segment of each sample (N,) int, 0-based, increasing.
        row: each sample's data row in the file (1 = the first row after the header) (N,).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    segment: np.ndarray
    row: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True)
class LogGap:
    """An interruption of the log: a long interval, or rows with NaN.

    Attributes:
        start: the last valid time before it [s].
        end: the first valid time after it [s] (NaN if the log ends in it).
        row: its first row (1-based data row): the first NaN row, or the row after the long interval.
        kind: ``"gap"`` (interval longer than the gap limit) or ``"nan"`` (rows with NaN).
        rows: rows dropped (``"nan"``), 0 for a gap.
    """

    start: float
    end: float
    row: int
    kind: str
    rows: int = 0

    @property
    def duration(self) -> float:
        return self.end - self.start

    def to_dict(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "duration": self.duration, "row": self.row,
                "kind": self.kind, "rows": self.rows}


@dataclass
class LogScan:
    """What a pass over a log found (filled while :meth:`LogReader.chunks` runs).

    Attributes:
        path: the log.
        signals: the signals present.
        rows: data rows read; valid: rows kept.
        median_period: median sample interval [s] (from the first chunk).
        gap_limit: intervals longer than this end a segment [s].
        gaps: the gaps and NaN runs, in order.
        segments: per segment ``(t_start, t_end, samples)``.
    """

    path: str
    signals: tuple[str, ...]
    rows: int = 0
    valid: int = 0
    median_period: float = float("nan")
    gap_limit: float = float("nan")
    gaps: list[LogGap] = field(default_factory=list)
    segments: list[list[float]] = field(default_factory=list)

    @property
    def nan_rows(self) -> int:
        return sum(g.rows for g in self.gaps if g.kind == "nan")

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "signals": list(self.signals),
            "rows": self.rows,
            "valid_rows": self.valid,
            "nan_rows": self.nan_rows,
            "median_period": self.median_period,
            "gap_limit": self.gap_limit,
            "gaps": [g.to_dict() for g in self.gaps],
            "segments": [{"start": s[0], "end": s[1], "samples": int(s[2])} for s in self.segments],
        }


class LogReader:
    """A log file read chunk by chunk (see the module docstring).

    Args:
        path: a ``.csv`` (optionally compressed, e.g. ``.csv.gz``) or ``.parquet`` file.
        n_joints: the robot's number of joints.
        columns: signal -> column prefix (a mapping, or ``"tau_J=tau_measured_raw,..."``).
        torque_sign: multiplies every torque signal (``-1`` for a log whose torque
            sensors have the opposite sign to the model's joint torque).
        chunk_rows: rows per chunk.
        gap_periods: an interval longer than this many median periods ends a segment.

    Raises:
        LogError: the file is missing, of an unknown type, or its columns do not fit.
    """

    def __init__(
        self,
        path: str | Path,
        n_joints: int,
        *,
        columns: str | Mapping[str, str] | None = None,
        torque_sign: float = 1.0,
        chunk_rows: int = 200_000,
        gap_periods: float = 5.0,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise LogError("log file not found", self.path)
        suffixes = [s.lower() for s in self.path.suffixes]
        if suffixes and suffixes[-1] in _PARQUET_SUFFIXES:
            self.format = "parquet"
        elif suffixes and suffixes[-1] in _CSV_SUFFIXES:
            self.format = "csv"
        else:
            raise LogError(f"unknown log type {''.join(suffixes)!r}: expected .csv[.gz] or .parquet", self.path)
        cut = unfinished_row(self.path) if self.format == "csv" and suffixes[-1] in (".csv", ".txt") else None
        if cut is not None:
            raise LogError("the file ends inside this row, without a line end: it was cut short", self.path, row=cut)
        if torque_sign not in (1, -1, 1.0, -1.0):
            raise LogError(f"torque_sign={torque_sign!r} must be 1 or -1", self.path)
        if int(chunk_rows) < 2:
            raise LogError(f"chunk_rows={chunk_rows!r} must be >= 2", self.path)
        if not float(gap_periods) > 1.0:
            raise LogError(f"gap_periods={gap_periods!r} must be > 1", self.path)
        self.n = int(n_joints)
        self.torque_sign = float(torque_sign)
        self.chunk_rows = int(chunk_rows)
        self.gap_periods = float(gap_periods)
        self.column_map = parse_column_map(columns)
        self.time_column, self.columns = resolve_columns(self._names(), self.n, self.column_map, self.path)
        self.signals: tuple[str, ...] = tuple(self.columns)
        self.scan = LogScan(str(self.path), self.signals)

    def _names(self) -> list[str]:
        try:
            if self.format == "parquet":
                import pyarrow.parquet as pq

                return list(pq.read_schema(self.path).names)
            import pandas as pd

            return [str(c) for c in pd.read_csv(self.path, nrows=0).columns]
        except Exception as exc:  # noqa: BLE001 - any reader failure is a log the package cannot read
            raise LogError(f"cannot read the header: {exc}", self.path) from exc

    def _used(self) -> list[str]:
        return [self.time_column] + [c for cols in self.columns.values() for c in cols]

    def _raw_chunks(self) -> Iterator[np.ndarray]:
        """(rows, 1 + n * signals) float arrays in the order of :meth:`_used`."""
        used = self._used()
        try:
            if self.format == "parquet":
                import pyarrow.parquet as pq

                for batch in pq.ParquetFile(self.path, pre_buffer=False).iter_batches(
                    batch_size=self.chunk_rows, columns=used
                ):
                    yield np.column_stack(
                        [batch.column(i).to_numpy(zero_copy_only=False).astype(float) for i in range(len(used))]
                    )
            else:
                import pandas as pd

                with pd.read_csv(self.path, usecols=used, chunksize=self.chunk_rows) as reader:
                    for frame in reader:
                        yield frame[used].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
        except LogError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise LogError(f"cannot read: {exc}", self.path) from exc

    def chunks(self, progress: bool = False) -> Iterator[LogChunk]:
        """Iterate over the log's valid samples, chunk by chunk; fills :attr:`scan`.

        Raises:
            LogError: time that does not increase (with the row), or an unreadable row.
        """
        scan = self.scan = LogScan(str(self.path), self.signals)
        n = self.n
        last_t: float | None = None
        segment = -1
        nan_run: list[Any] | None = None  # [last valid t before, first NaN row, rows] of an open NaN run
        row0 = 1
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(desc=f"reading {self.path.name}", unit=" rows", unit_scale=True)
        try:
            for raw in self._raw_chunks():
                rows = np.arange(row0, row0 + raw.shape[0])
                row0 += raw.shape[0]
                scan.rows += raw.shape[0]
                if bar is not None:
                    bar.update(raw.shape[0])
                finite = np.isfinite(raw).all(axis=1)
                keep = np.flatnonzero(finite)
                breaks_raw = np.zeros(raw.shape[0], bool)  # a valid row right after a NaN run
                bad = np.flatnonzero(~finite)
                if bad.size:
                    cut = np.flatnonzero(np.diff(bad) > 1)
                    for s, e in zip(bad[np.r_[0, cut + 1]], bad[np.r_[cut, bad.size - 1]], strict=True):
                        if nan_run is not None and s == 0:
                            nan_run[2] += e + 1
                        else:
                            before = last_t if s == 0 else float(raw[s - 1, 0])
                            nan_run = [np.nan if before is None else before, int(rows[s]), int(e - s + 1)]
                        if e + 1 < raw.shape[0]:
                            breaks_raw[e + 1] = True
                            scan.gaps.append(LogGap(nan_run[0], float(raw[e + 1, 0]), nan_run[1], "nan", nan_run[2]))
                            nan_run = None
                if nan_run is not None and finite[0]:  # a run that ended with the previous chunk
                    breaks_raw[0] = True
                    scan.gaps.append(LogGap(nan_run[0], float(raw[0, 0]), nan_run[1], "nan", nan_run[2]))
                    nan_run = None
                if keep.size == 0:
                    continue
                t = raw[keep, 0]
                krows = rows[keep]
                breaks = breaks_raw[keep]
                if not scan.median_period == scan.median_period:  # NaN until the first chunk with data
                    d = np.diff(t)
                    d = d[d > 0.0]
                    scan.median_period = float(np.median(d)) if d.size else 1.0
                    scan.gap_limit = self.gap_periods * scan.median_period
                prev = np.empty_like(t)
                prev[0] = np.nan if last_t is None else last_t
                prev[1:] = t[:-1]
                dt = t - prev
                backwards = np.flatnonzero(dt <= 0.0)
                if backwards.size:
                    i = int(backwards[0])
                    raise LogError(
                        f"time does not increase: t = {t[i]!r} s after t = {prev[i]!r} s",
                        self.path,
                        row=int(krows[i]),
                        column=self.time_column,
                    )
                long = dt > scan.gap_limit
                for i in np.flatnonzero(long & ~breaks):
                    scan.gaps.append(LogGap(float(prev[i]), float(t[i]), int(krows[i]), "gap"))
                scan.gaps.sort(key=lambda g: g.row)
                breaks = breaks | long
                if last_t is None:
                    breaks[0] = True
                seg = segment + np.cumsum(breaks)
                segment = int(seg[-1])
                bounds = np.flatnonzero(np.r_[True, np.diff(seg) != 0, True])
                for a, b in zip(bounds[:-1], bounds[1:], strict=True):
                    if seg[a] < len(scan.segments):
                        scan.segments[seg[a]][1] = float(t[b - 1])
                        scan.segments[seg[a]][2] += int(b - a)
                    else:
                        scan.segments.append([float(t[a]), float(t[b - 1]), int(b - a)])
                scan.valid += int(t.size)
                last_t = float(t[-1])
                data = raw[keep]
                signals: dict[str, np.ndarray] = {}
                col = 1
                for name in self.columns:
                    arr = data[:, col : col + n]
                    if name in TORQUE_SIGNALS and self.torque_sign != 1.0:
                        arr = arr * self.torque_sign
                    signals[name] = np.ascontiguousarray(arr)
                    col += n
                yield LogChunk(t=np.ascontiguousarray(t), signals=signals, segment=seg.astype(np.int64), row=krows)
            if nan_run is not None:
                scan.gaps.append(LogGap(nan_run[0], float("nan"), nan_run[1], "nan", nan_run[2]))
        finally:
            if bar is not None:
                bar.close()
