"""What every monitor shares: checking a measurement before it changes any state."""

from __future__ import annotations

import math

import numpy as np

from ..errors import MeasurementError
from ..sensors import Measurement

__all__ = ["check_sample"]

_FIELDS = ("q", "dq", "theta", "dtheta", "tau_J")


def check_sample(t: float, measurement: Measurement, tau_m: np.ndarray, n: int, last_t: float | None) -> None:
    """Raise MeasurementError naming the first malformed field; change nothing.

    Checks: ``t`` finite and after the previous sample, every field of the
    measurement and ``tau_m`` of shape (n,) and finite.
    """
    if not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
        raise MeasurementError("t", t, "must be a finite time [s]")
    if last_t is not None and t <= last_t:
        raise MeasurementError("t", t, f"must be after the previous sample t = {last_t!r}")
    for name in _FIELDS:
        value = getattr(measurement, name, None)
        if not isinstance(value, np.ndarray) or value.shape != (n,):
            shape = getattr(value, "shape", None)
            raise MeasurementError(name, value, f"must be an array of shape ({n},), has {shape}")
    if not isinstance(tau_m, np.ndarray) or tau_m.shape != (n,):
        raise MeasurementError("tau_m", tau_m, f"must be an array of shape ({n},)")
    total = (
        measurement.q.sum()
        + measurement.dq.sum()
        + measurement.theta.sum()
        + measurement.dtheta.sum()
        + measurement.tau_J.sum()
        + tau_m.sum()
    )
    if not math.isfinite(total):  # NaN or inf anywhere propagates to the sum
        for name in _FIELDS:
            value = getattr(measurement, name)
            if not np.all(np.isfinite(value)):
                raise MeasurementError(name, value, "must be finite")
        raise MeasurementError("tau_m", tau_m, "must be finite")
