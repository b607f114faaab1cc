"""The project's exceptions: one root class and a few subclasses.

Every exception raised on purpose by :mod:`elasticjoint` derives from
:class:`ElasticJointError`, so a caller can catch them all at once. Each
subclass carries the value that was wrong, so that the message and the
attribute name it.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ElasticJointError",
    "ModelError",
    "ParameterError",
    "MeasurementError",
    "SimulationError",
    "ScheduleError",
    "LogFormatError",
    "LogError",
    "CalibrationError",
]


class ElasticJointError(Exception):
    """Root of every error raised on purpose by elasticjoint."""


class ModelError(ElasticJointError):
    """A robot description could not be loaded or is not supported.

    Attributes:
        source: the file or robot name at fault.
    """

    def __init__(self, message: str, source: Any = None) -> None:
        super().__init__(message)
        self.source = source


class ParameterError(ElasticJointError, ValueError):
    """A parameter has a wrong value, shape or type.

    Attributes:
        name: the parameter's name.
        value: the value that was refused.
    """

    def __init__(self, name: str, value: Any, reason: str) -> None:
        super().__init__(f"{name}={value!r}: {reason}")
        self.name = name
        self.value = value
        self.reason = reason


class MeasurementError(ElasticJointError, ValueError):
    """A measurement handed to a monitor is malformed (wrong length, NaN).

    Attributes:
        field: the measurement field at fault.
        value: the value that was refused.
    """

    def __init__(self, field: str, value: Any, reason: str) -> None:
        super().__init__(f"measurement {field}={value!r}: {reason}")
        self.field = field
        self.value = value


class SimulationError(ElasticJointError, RuntimeError):
    """The simulation could not go on (for instance the state diverged).

    Attributes:
        time: the simulated time [s] at which it failed.
    """

    def __init__(self, message: str, time: float) -> None:
        super().__init__(f"at t = {time:.6g} s: {message}")
        self.time = time


class ScheduleError(ElasticJointError, ValueError):
    """A contact schedule names something the robot lacks or is inconsistent.

    Attributes:
        value: the value that was refused.
    """

    def __init__(self, message: str, value: Any = None) -> None:
        super().__init__(message)
        self.value = value


class LogFormatError(ElasticJointError, ValueError):
    """A run log (CSV or NPZ) lacks what the reader needs.

    Attributes:
        missing: the names that were looked for and not found.
    """

    def __init__(self, message: str, missing: Any = None) -> None:
        super().__init__(message)
        self.missing = missing


class LogError(LogFormatError):
    """A log file (a run's, or a real robot's) cannot be read as asked: missing, of an unknown kind,
    unreadable, lacking columns, time going backwards, a wrong joint count.

    A :class:`LogFormatError`, so the handlers of bad logs catch it too.

    Attributes:
        path: the log file, or None.
        row: the data row at fault (1 = the first row after the header), or None.
        column: the column at fault, or None.
        missing: the names that were looked for and not found, or None.
    """

    def __init__(
        self,
        message: str,
        path: Any = None,
        *,
        row: int | None = None,
        column: str | None = None,
        missing: Any = None,
    ) -> None:
        where = [repr(str(path))] if path is not None else []
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column {column!r}")
        super().__init__(f"{', '.join(where)}: {message}" if where else message, missing)
        self.path = path
        self.row = row
        self.column = column


class CalibrationError(ElasticJointError, ValueError):
    """The data cannot support what was asked of it (an identification or a threshold).

    Attributes:
        value: the value that was refused (a rate, a window, a parameter).
    """

    def __init__(self, message: str, value: Any = None) -> None:
        super().__init__(message)
        self.value = value
