"""Real robots' logs: reading them, calibrating the model on them, monitoring them.

* :mod:`~elasticjoint.logs.reader`: :class:`LogReader` (CSV and Parquet, chunk by chunk, columns mapped).
* :mod:`~elasticjoint.logs.calibration`: the model's parameters fitted on a log's quiet part.
* :mod:`~elasticjoint.logs.deflection`: link positions from motor positions and joint torques.
* :mod:`~elasticjoint.logs.monitor`: :func:`monitor_log`, the residuals and detections over a log.
* :mod:`~elasticjoint.logs.stats`: bounded-memory statistics of long logs.
"""

from __future__ import annotations

from .calibration import ModelCalibration, ModelCalibrationSettings, calibrate_model
from .monitor import InjectedContact, calibrate_log, monitor_log
from .reader import LogReader

__all__ = [
    "LogReader",
    "monitor_log",
    "calibrate_log",
    "InjectedContact",
    "ModelCalibration",
    "ModelCalibrationSettings",
    "calibrate_model",
]
