"""Checking vectors: one place for the shape, finiteness and sign rules of parameters and torques."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ParameterError, SimulationError

__all__ = []


def parameter_vector(name: str, value: Any, n: int | None = None, *, strict: bool = False) -> np.ndarray:
    """``value`` as a read-only float vector: finite, > 0 (``strict``) or >= 0.

    A scalar is broadcast to ``n`` entries; with ``n`` None the length is free.

    Raises:
        ParameterError: naming ``name`` and the value, for a non-numeric value, a
            wrong shape or length, a non-finite or out-of-sign entry.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).copy()
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, value, "must be a number or a sequence of numbers") from exc
    if arr.ndim != 1:
        raise ParameterError(name, value, "must be a scalar or a 1-D sequence")
    if n is not None:
        if arr.size == 1:
            arr = np.full(n, arr[0])
        elif arr.size != n:
            raise ParameterError(name, value, f"must have 1 or {n} entries (one per joint), has {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "must be finite")
    if strict and np.any(arr <= 0.0):
        raise ParameterError(name, value, "must be > 0")
    if not strict and np.any(arr < 0.0):
        raise ParameterError(name, value, "must be >= 0")
    arr.setflags(write=False)
    return arr


def as_torque(value: Any, n: int, what: str, t: float) -> np.ndarray:
    """``value`` as n finite torques [Nm]; SimulationError naming ``what`` and ``t`` otherwise."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SimulationError(f"{what} returned {value!r}, not {n} torques [Nm]", t) from exc
    if arr.shape != (n,):
        raise SimulationError(f"{what} returned shape {arr.shape}, expected ({n},): {value!r}", t)
    # one dot product is finite exactly when every entry is (or it overflowed: check again)
    if not math.isfinite(arr.dot(arr)) and not np.all(np.isfinite(arr)):
        raise SimulationError(f"{what} returned a non-finite torque {arr!r}", t)
    return arr


def check_rates(plant_step: float, control_period: float, duration: float | None = None) -> tuple[int, int]:
    """Check the plant step, control period and duration; return (substeps, periods).

    Raises:
        ParameterError: the control period is not a whole number of plant steps,
            or the duration not a whole number of control periods.
    """
    h, tc = float(plant_step), float(control_period)
    if not np.isfinite(h) or h <= 0.0:
        raise ParameterError("plant_step", plant_step, "must be a positive number of seconds")
    if not np.isfinite(tc) or tc <= 0.0:
        raise ParameterError("control_period", control_period, "must be a positive number of seconds")
    ratio = tc / h
    substeps = int(round(ratio))
    if substeps < 1 or abs(ratio - substeps) > 1e-9 * max(1.0, ratio):
        raise ParameterError(
            "plant_step",
            plant_step,
            f"the control period {control_period!r} s must be a whole number of plant steps "
            f"(it is {ratio:.6g} steps)",
        )
    periods = 0
    if duration is not None:
        d = float(duration)
        if not np.isfinite(d) or d < 0.0:
            raise ParameterError("duration", duration, "must be a finite number of seconds >= 0")
        periods = int(round(d / tc))
        if abs(d / tc - periods) > 1e-9 * max(1.0, d / tc):
            raise ParameterError(
                "duration", duration, f"must be a whole number of control periods ({control_period!r} s)"
            )
    return substeps, periods
