"""The level of the measured joint torques over the momentum residual's memory: a threshold that moves with it.

Joint torque sensors whose noise is a fraction of what they read (eq. 21:
``tau_J,meas = tau_J (1 + gamma n)``) put into the link momentum residual
(:class:`~elasticjoint.monitors.momentum_residual.MomentumResidual`) a noise that
follows the torque. Its update is ``r_k = a r_(k-1) + (1 - a) e_k`` with
``a = exp(-K_I T)`` and ``e_k = (eps_(k-1) + eps_k) / 2`` (the trapezoid),
``eps_k`` the sensor's error, of variance ``sigma_k^2 = gamma^2 tau_k^2``.
The response to one ``eps`` has squares summing to ``(1 - a) / 2``, so for
a torque that varies slowly against ``1 / K_I``::

    var r_k = (1 - a) / 2 * S_k,   S_k = mean square of sigma over the last 1 / (2 K_I) s
            ~ gamma^2 (K_I T / 2) tau_k^2

(exactly ``(1 - a) / 2 sigma^2`` for a constant one). A fixed threshold must
sit above the noise of the loudest motion; one proportional to the torque's
level is as often exceeded in a quiet motion as in a loud one.

:class:`TorqueLevel` computes, sample by sample from the measured torques,
with ``b = a^2 = exp(-2 K_I T)`` (the weights ``a^(2i)`` of the sum above)::

    L_k = sqrt(floor^2 + S_k),   S_k = b S_(k-1) + (1 - b) tau_J,meas,k^2,   S_0 = tau_J,meas,0^2

per joint [Nm]: the root mean square of the measured torque over the last
``1 / (2 K_I)`` seconds, never below ``floor`` (the torque level below which
other errors, discretisation and model mismatch, take over from the sensor's
noise). ``|r_j| / L_j`` is then a residual whose noise does not depend on the
motion; a campaign's detector ``r_scaled`` fires when ``|r_j| > eps_j L_j``.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import MeasurementError, ParameterError
from ..measurement import Measurement
from .base import check_batch_sample, check_sample

__all__ = ["TorqueLevel"]


def _per_joint(name: str, value: Any, n: int, *, positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or (np.any(arr <= 0.0) if positive else np.any(arr < 0.0)):
        raise ParameterError(name, value, f"must be one finite number {'> 0' if positive else '>= 0'} or {n} of them")
    return arr


class TorqueLevel:
    """RMS of the measured joint torques over the momentum residual's memory, with a floor (module docstring).

    Args:
        n: joints.
        gain: the momentum residual's ``K_I`` [1/s], scalar or per joint (> 0).
        floor: the smallest level [Nm], scalar or per joint (>= 0).
        name: the logged signal's name (columns ``name_1 .. name_n``).
    """

    def __init__(self, n: int, gain: Any, floor: Any = 0.0, *, name: str = "tau_level") -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ParameterError("n", n, "must be a number of joints >= 1")
        self.n = int(n)
        self.gain = _per_joint("gain", gain, self.n, positive=True)
        self.floor = _per_joint("floor", floor, self.n, positive=False)
        self.name = str(name)
        self._gain_rows: np.ndarray | None = None  # (V, n) when stacked
        self._floor_rows: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._t: float | None = None
        self._ms: np.ndarray | None = None
        self._rows: int | None = None
        self.level: np.ndarray | None = None

    # ------------------------------------------------------------ batches
    def batch_group(self) -> tuple:
        """Monitors with equal groups can be :meth:`stack`-ed into one batch update."""
        return (type(self), self.n, self.name)

    @classmethod
    def stack(cls, monitors: Sequence[TorqueLevel]) -> TorqueLevel:
        """One monitor updating the rows of a batch, row ``v`` as ``monitors[v]`` would (gains and floors may differ)."""
        first = monitors[0]
        for i, m in enumerate(monitors):
            if not isinstance(m, TorqueLevel) or m.n != first.n:
                raise ParameterError("monitors", i, f"must be TorqueLevel objects of {first.n} joints")
        out = copy.copy(first)
        out._gain_rows = np.array([m.gain for m in monitors])
        out._floor_rows = np.array([m.floor for m in monitors])
        out.reset()
        return out

    def snapshot(self, row: int | None = None) -> dict[str, Any]:
        """The state after the last sample (of batch row ``row``), for :meth:`restore`."""
        pick = (lambda x: None if x is None else np.array(x)) if row is None else (
            lambda x: None if x is None else np.array(x[row]))
        return {"t": self._t, "ms": pick(self._ms), "level": pick(self.level)}

    def restore(self, state: dict[str, Any]) -> None:
        """Set the state a :meth:`snapshot` recorded."""
        self._t = state["t"]
        self._ms = state["ms"]
        self.level = state["level"]
        self._rows = None if self._ms is None or self._ms.ndim == 1 else self._ms.shape[0]

    # ------------------------------------------------------------ samples
    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        """Take the sample at ``t``; return the level ``L`` (n,), or (V, n) for a batch."""
        batch = np.ndim(measurement.q) == 2
        if batch or self._rows is not None:
            V = check_batch_sample(t, measurement, tau_m, self.n, self._t, self._rows)
            if self._gain_rows is not None and self._gain_rows.shape[0] not in (1, V):
                raise MeasurementError("q", measurement.q.shape, f"must have {self._gain_rows.shape[0]} rows, one per stacked monitor")
            gain = self.gain if self._gain_rows is None else self._gain_rows
            floor = self.floor if self._floor_rows is None else self._floor_rows
            rows = V
        else:
            check_sample(t, measurement, tau_m, self.n, self._t)
            gain, floor, rows = self.gain, self.floor, None
        square = np.square(np.asarray(measurement.tau_J, dtype=float))
        if self._t is None:
            ms = square
        else:
            b = np.exp(-2.0 * gain * (t - self._t))
            ms = b * self._ms + (1.0 - b) * square
        level = np.sqrt(floor * floor + ms)
        if not math.isfinite(float(level.sum())):
            raise MeasurementError("tau_J", measurement.tau_J, "gives a non-finite torque level (overflow)")
        self._t, self._ms, self._rows, self.level = float(t), ms, rows, level
        return level
