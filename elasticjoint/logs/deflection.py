"""The link's positions and velocities from motor-side ones and the joint torque: ``q = theta - tau_J / K``.

Some robots measure positions only on the motor side (the motor encoders
through the gear, as the KUKA iiwa does) and log them, scaled to the link
side, as the joint positions. With elastic joints the link is where the
joint torque puts it: ``tau_J = K (theta - q)``, so

    q = theta - tau_J / K,        q' = theta' - tau_J' / K.

On the iiwa log, joint 2 (``K`` about 9500 Nm/rad, ``tau_J`` swinging by
90 Nm at up to 1.9 Hz) is deflected by up to 0.01 rad, and ``tau_J'' / K``
is about 1.5 rad/s^2 of a 10 rad/s^2 acceleration: a momentum residual built
on the motor's signals reads ``M tau_J'' / K`` as an external torque.

:class:`LinkFromMotor` applies the correction chunk by chunk, causally:
``tau_J'`` is the backward difference of ``tau_J`` through a second-order
Butterworth low-pass (``cutoff``, 20 Hz by default: 11 ms of group delay, on
a term that is a sixth of the acceleration). Joints with compliance 0 pass
through unchanged.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, lfilter, lfilter_zi

from ..errors import ParameterError

__all__ = ["LinkFromMotor"]


class LinkFromMotor:
    """``q = theta - c tau_J``, ``q' = theta' - c tau_J'`` per joint, streamed (see the module docstring).

    Args:
        compliance: ``c_j = 1 / K_j`` [rad/Nm] (n,), 0 for joints to leave alone.
        period: the log's sample period [s] (sets the filter).
        cutoff: the low-pass of ``tau_J'`` [Hz].
    """

    def __init__(self, compliance: np.ndarray, period: float, cutoff: float = 20.0) -> None:
        c = np.asarray(compliance, dtype=float)
        if c.ndim != 1 or not np.all(np.isfinite(c)) or np.any(c < 0.0):
            raise ParameterError("compliance", compliance, "must be finite and >= 0 per joint [rad/Nm]")
        nyquist = 0.5 / float(period)
        if not 0.0 < cutoff < nyquist:
            raise ParameterError("cutoff", cutoff, f"must be in (0, {nyquist:g}) Hz")
        self.compliance = c
        self.b, self.a = butter(2, cutoff / nyquist)
        self._zi_unit = lfilter_zi(self.b, self.a)
        self.reset()

    def reset(self) -> None:
        """Forget the torque's history (a new log segment)."""
        self._zi: np.ndarray | None = None
        self._last: tuple[float, np.ndarray] | None = None

    def update(self, t: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, tau_J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, q')`` (N, n) for the samples ``t`` (N,), continuing the previous call."""
        if t.size == 0:
            return theta, dtheta
        if self._zi is None:
            self._zi = self._zi_unit[:, None] * tau_J[0][None, :]  # at rest at the first torque
        f, self._zi = lfilter(self.b, self.a, tau_J, axis=0, zi=self._zi)
        prev_t = np.r_[t[0] if self._last is None else self._last[0], t[:-1]]
        prev_f = np.vstack([f[:1] if self._last is None else self._last[1][None, :], f[:-1]])
        dt = t - prev_t
        rate = np.zeros_like(f)
        ok = dt > 0.0
        rate[ok] = (f[ok] - prev_f[ok]) / dt[ok, None]
        self._last = (float(t[-1]), f[-1].copy())
        return theta - tau_J * self.compliance, dtheta - rate * self.compliance
