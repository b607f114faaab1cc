"""The link momentum residual over a chunk of samples at once: for logs of hours.

:class:`~elasticjoint.monitors.momentum_residual.MomentumResidual` (``variant="link"``)
takes one sample per call, as a controller would feed it; over a log of
millions of samples the Python overhead per call dominates. This evaluator
computes the same discrete residual (the module docstring of
:mod:`~elasticjoint.monitors.momentum_residual`)::

    u_k = (p_k - p_(k-1)) - T_k/2 (h_(k-1) + h_k),     r_k = a_k r_(k-1) + (1 - a_k) u_k / T_k

for a whole chunk: Pinocchio's ``crba``, Coriolis matrix and gravity once per
sample (unavoidable), the products and the trapezoid as array operations, and
the recursion as :func:`scipy.signal.lfilter` over each run of samples with
the log's median period (a_k, T_k constant there). A sample whose period
differs from the median by more than 1e-9 of it takes its own ``a_k`` and
``T_k`` exactly: irregular sampling costs a Python step per irregular sample,
not an approximation. (Within 1e-9 the single-sample monitor also keeps its
previous period, so the two agree to that relative level.)

The state (last ``p``, ``h``, ``t`` and ``r``) carries over from one chunk to
the next; :meth:`reset` restarts the residual (a new log segment).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from scipy.signal import lfilter

from ..errors import MeasurementError
from ..model.robot import ElasticRobot
from .momentum_residual import DEFAULT_MOMENTUM_GAIN, MomentumResidual

__all__ = ["LinkMomentumStream"]

_PERIOD_TOLERANCE = 1e-9


class LinkMomentumStream:
    """The ``"link"`` momentum residual ``r`` [Nm] evaluated chunk by chunk.

    Args:
        robot: the monitor's model (M, C, g from Pinocchio; link friction and
            joint damping as :class:`MomentumResidual` uses them).
        gain: ``K_I`` [1/s], scalar or one per joint.

    ``update(t, q, dq, tau_J, dtheta=None)`` takes (N,) times and (N, n)
    arrays and returns ``r`` (N, n) for those samples, continuing from the
    previous chunk; the first sample after :meth:`reset` returns zeros.
    """

    def __init__(self, robot: ElasticRobot, gain: float | Sequence[float] = DEFAULT_MOMENTUM_GAIN) -> None:
        self.monitor = MomentumResidual(robot, gain=gain, variant="link")
        self.robot = robot
        self.n = robot.n
        self.gain = self.monitor.gain
        self._model = robot.model
        self._data = robot.model.createData()
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next sample sets ``p(0)`` and gives ``r = 0``."""
        self._t: float | None = None
        self._p = np.zeros(self.n)
        self._h = np.zeros(self.n)
        self._r = np.zeros(self.n)

    def terms(self, q: np.ndarray, dq: np.ndarray, tau_J: np.ndarray, dtheta: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``p = M(q) q'`` and ``h = tau_J + C^T q' - g (+ D_J (theta' - q') - tau_Fq)`` per row (N, n)."""
        N, n = q.shape
        model, data = self._model, self._data
        crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        MM = np.empty((N, n, n))
        CC = np.empty((N, n, n))
        G = np.empty((N, n))
        for k in range(N):
            qk = q[k]
            MM[k] = crba(model, data, qk)
            CC[k] = coriolis(model, data, qk, dq[k])
            G[k] = gravity(model, data, qk)
        if self.monitor._symmetrise:
            MM = np.triu(MM) + np.swapaxes(np.triu(MM, 1), 1, 2)
        P = np.einsum("kij,kj->ki", MM, dq)
        H = np.einsum("kj,kji->ki", dq, CC)
        H -= G
        H += tau_J
        m = self.monitor
        if m._damping is not None:
            if dtheta is None:
                raise MeasurementError("dtheta", None, "the model has joint damping: the residual needs dtheta")
            H += m._damping * (dtheta - dq)
        if m._link_friction is not None:
            H -= m._link_friction.torque(dq)
        return P, H

    def update(
        self, t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau_J: np.ndarray, dtheta: np.ndarray | None = None
    ) -> np.ndarray:
        """``r`` (N, n) [Nm] at the samples ``t`` (N,), continuing the previous chunk.

        Raises:
            MeasurementError: a field of the wrong shape, a non-finite value, or
                time that does not increase; nothing changes.
        """
        t = np.asarray(t, dtype=float)
        n = self.n
        N = t.size
        for name, arr in (("q", q), ("dq", dq), ("tau_J", tau_J)):
            if np.shape(arr) != (N, n):
                raise MeasurementError(name, np.shape(arr), f"must have shape ({N}, {n}), one row per time")
            if not np.all(np.isfinite(arr)):
                raise MeasurementError(name, "non-finite", "must be finite")
        if N == 0:
            return np.zeros((0, n))
        times = t if self._t is None else np.r_[self._t, t]
        if not np.all(np.isfinite(t)) or np.any(np.diff(times) <= 0.0):
            raise MeasurementError("t", t, "must be finite and increasing (after the previous chunk)")
        P, H = self.terms(np.asarray(q, float), np.asarray(dq, float), np.asarray(tau_J, float), dtheta)
        r = np.empty((N, n))
        if self._t is None:
            r[0] = 0.0
            Pp, Hp = P, H
            T = np.diff(t)
            u_rows = slice(1, N)
            r_prev = np.zeros(n)
        else:
            Pp = np.vstack([self._p, P])
            Hp = np.vstack([self._h, H])
            T = np.diff(times)
            u_rows = slice(0, N)
            r_prev = self._r
        if T.size:
            U = np.diff(Pp, axis=0) - 0.5 * T[:, None] * (Hp[1:] + Hp[:-1])
            r[u_rows] = self._recursion(T, U, r_prev)
        self._t = float(t[-1])
        self._p = P[-1].copy()
        self._h = H[-1].copy()
        self._r = r[-1].copy()
        return r

    def _recursion(self, T: np.ndarray, U: np.ndarray, r_prev: np.ndarray) -> np.ndarray:
        """``r_k = a_k r_(k-1) + (1 - a_k) U_k / T_k`` over rows of ``U``, from ``r_prev``."""
        gain = self.gain
        ref = float(np.median(T))
        regular = np.abs(T - ref) <= _PERIOD_TOLERANCE * ref
        a_ref = np.exp(-gain * ref)
        c_ref = (1.0 - a_ref) / ref
        out = np.empty_like(U)
        edges = np.flatnonzero(np.diff(np.r_[False, regular, False].astype(np.int8)))
        starts, stops = edges[::2], edges[1::2]  # runs of regular samples [start, stop)
        k = 0
        r = np.array(r_prev, dtype=float)
        for s, e in zip(starts, stops, strict=True):
            for i in range(k, s):  # irregular samples one by one, exact period
                a = np.exp(-gain * T[i])
                r = a * r + (1.0 - a) / T[i] * U[i]
                out[i] = r
            x = U[s:e] * c_ref
            for j in range(self.n):
                out[s:e, j] = lfilter([1.0], [1.0, -a_ref[j]], x[:, j], zi=[a_ref[j] * r[j]])[0]
            r = out[e - 1].copy()
            k = e
        for i in range(k, T.size):
            a = np.exp(-gain * T[i])
            r = a * r + (1.0 - a) / T[i] * U[i]
            out[i] = r
        return out
