"""What every monitor shares: checking a measurement before it changes any state."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import MeasurementError, ParameterError
from ..measurement import Measurement

__all__ = ["Monitor", "check_sample"]

_FIELDS = ("q", "dq", "theta", "dtheta", "tau_J")
_TIME_TYPES = (int, float, np.integer, np.floating)
_ndarray = np.ndarray


@runtime_checkable
class Monitor(Protocol):
    """A monitoring signal computed sample by sample from measurements.

    ``update(t, measurement, tau_m)`` receives the measurement at ``t`` and the
    motor torque commanded over the control period that ends at ``t``; it
    returns the signal (a float, or an array for vector signals). ``name`` is
    the column name under which ``simulate`` logs it.
    """

    name: str

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> Any: ...


def check_sample(t: float, measurement: Measurement, tau_m: np.ndarray, n: int, last_t: float | None) -> None:
    """Raise MeasurementError naming the first malformed field; change nothing.

    Checks: ``t`` finite and after the previous sample, every field of the
    measurement and ``tau_m`` of shape (n,) and finite.

    This runs once per monitor and sample, so the common case (plain float
    arrays of the right shape, all finite) is decided with a handful of Python
    operations: the sum of all entries is finite exactly when every entry is
    (unless it overflows, which sends the sample to the field-by-field check).
    """
    if isinstance(t, bool) or not isinstance(t, _TIME_TYPES) or not math.isfinite(t):
        raise MeasurementError("t", t, "must be a finite time [s]")
    if last_t is not None and t <= last_t:
        raise MeasurementError("t", t, f"must be after the previous sample t = {last_t!r}")
    q = getattr(measurement, "q", None)
    dq = getattr(measurement, "dq", None)
    theta = getattr(measurement, "theta", None)
    dtheta = getattr(measurement, "dtheta", None)
    tau_J = getattr(measurement, "tau_J", None)
    shape = (n,)
    if (
        type(q) is _ndarray
        and type(dq) is _ndarray
        and type(theta) is _ndarray
        and type(dtheta) is _ndarray
        and type(tau_J) is _ndarray
        and type(tau_m) is _ndarray
        and q.shape == shape
        and dq.shape == shape
        and theta.shape == shape
        and dtheta.shape == shape
        and tau_J.shape == shape
        and tau_m.shape == shape
        and math.isfinite(
            sum(q.tolist() + dq.tolist() + theta.tolist() + dtheta.tolist() + tau_J.tolist() + tau_m.tolist())
        )
    ):
        return
    _check_fields(measurement, tau_m, n)


def _check_fields(measurement: Measurement, tau_m: np.ndarray, n: int) -> None:
    """The field-by-field check, in order, with the messages of every monitor."""
    for name in _FIELDS:
        value = getattr(measurement, name, None)
        if not isinstance(value, np.ndarray) or value.shape != (n,):
            shape = getattr(value, "shape", None)
            raise MeasurementError(name, value, f"must be an array of shape ({n},), has {shape}")
    if not isinstance(tau_m, np.ndarray) or tau_m.shape != (n,):
        raise MeasurementError("tau_m", tau_m, f"must be an array of shape ({n},)")
    for name in _FIELDS:
        value = getattr(measurement, name)
        if not np.all(np.isfinite(value)):
            raise MeasurementError(name, value, "must be finite")
    if not np.all(np.isfinite(tau_m)):
        raise MeasurementError("tau_m", tau_m, "must be finite")


def check_batch_sample(
    t: float, measurement: Measurement, tau_m: np.ndarray, n: int, last_t: float | None, rows: int | None
) -> int:
    """:func:`check_sample` for a batch: every field (V, n), finite; returns ``V``.

    ``rows`` is the batch size of the previous samples (None before the first).
    """
    if isinstance(t, bool) or not isinstance(t, _TIME_TYPES) or not math.isfinite(t):
        raise MeasurementError("t", t, "must be a finite time [s]")
    if last_t is not None and t <= last_t:
        raise MeasurementError("t", t, f"must be after the previous sample t = {last_t!r}")
    q = getattr(measurement, "q", None)
    V = q.shape[0] if isinstance(q, np.ndarray) and q.ndim == 2 else -1
    if rows is not None and V != rows:
        raise MeasurementError("q", getattr(q, "shape", q), f"must have {rows} rows, as the previous samples")
    shape = (V, n)
    for name in _FIELDS:
        value = getattr(measurement, name, None)
        if not isinstance(value, np.ndarray) or value.shape != shape:
            raise MeasurementError(name, getattr(value, "shape", value), f"must be an array of shape (V, {n})")
    if not isinstance(tau_m, np.ndarray) or tau_m.shape != shape:
        raise MeasurementError("tau_m", getattr(tau_m, "shape", tau_m), f"must be an array of shape {shape}")
    m = measurement
    # the sum of all entries is finite exactly when every entry is (unless it overflows: check each)
    if not math.isfinite(m.q.sum() + m.dq.sum() + m.theta.sum() + m.dtheta.sum() + m.tau_J.sum() + tau_m.sum()):
        for name in (*_FIELDS, "tau_m"):
            value = tau_m if name == "tau_m" else getattr(m, name)
            if not np.all(np.isfinite(value)):
                raise MeasurementError(name, value, "must be finite")
    return V


def stacked_copy(monitors: Sequence[Any], cls: type, what: str, same: Callable[[Any, Any], bool] | None = None) -> Any:
    """The start of a ``stack``: a shallow copy of ``monitors[0]`` with Pinocchio data of its own, after
    checking that every monitor is a ``cls`` on the first one's Pinocchio model (and ``same(m, first)``).

    Raises:
        ParameterError: naming the first monitor that does not fit (``what`` says what they must be).
    """
    first = monitors[0]
    for i, m in enumerate(monitors):
        if not isinstance(m, cls) or (same is not None and not same(m, first)) or (
            m._model is not first._model and m._model != first._model
        ):
            raise ParameterError("monitors", i, f"must be {what}")
    out = copy.copy(first)
    out._data = first._model.createData()
    return out
