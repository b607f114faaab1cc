"""The generalized-momentum residual for elastic joints (Haddadin, De Luca, Albu-Schaeffer 2017).

The energy residual (eq. 13) watches the external *power* ``q_dot^T tau_ext``,
which vanishes for a robot at rest or for a force orthogonal to the contact
point's velocity (eq. 14). The momentum residual watches the external *joint
torque* itself: in continuous time ``r' = K_I (tau_ext - r)``, a first-order
filter (per-joint gain ``K_I``) of ``tau_ext`` that needs neither
accelerations nor the inverse of ``M``. Its components detect (``|r_j| >
eps_j``), isolate (a force on link ``k`` only reaches joints ``1..k``) and
identify (``F = (J_c^T)^+ r``) a collision.

Two variants for Spong's reduced model (``M q'' + C q' + g = tau_J + tau_ext``,
``B theta'' + tau_J = tau_m - tau_F``), with ``M' = C + C^T``:

``"link"`` (joint torque sensing): the link momentum ``p = M(q) q'``, with
``p' = tau_J + C^T q' - g + tau_ext``::

    r = K_I ( p(t) - p(0) - int_0^t ( tau_J + C^T(q, q') q' - g(q) + r ) ds )

Motor inertia ``B`` and motor friction ``tau_F`` never enter: the torque sensor
measures what crosses the joint. (Joint damping ``D_J (theta' - q')`` and
link friction of the monitor's model are added to the known torque if the
model has them; the report's robot has neither.)

``"total"`` (no torque sensing): the total momentum ``p = M(q) q' + B theta'``,
with ``p' = tau_m - tau_F(theta') + C^T q' - g + tau_ext`` (``tau_J`` and
``D_J`` are internal and cancel)::

    r = K_I ( p(t) - p(0) - int_0^t ( tau_m - tau_F + C^T q' - g + r ) ds )

It needs the monitor's motor-friction model (an error in it reads as
``tau_ext``).

Discrete time, samples ``t_k``, ``T = t_k - t_{k-1}``, per joint
``a = exp(-K_I T)``::

    h_k   = tau_J,k + C(q_k, q'_k)^T q'_k - g(q_k)             ("link")
    h_k   = C(q_k, q'_k)^T q'_k - g(q_k) - tau_F(theta'_k)      ("total")
    u_k   = (p_k - p_{k-1}) - T/2 (h_{k-1} + h_k)  [- T tau_m,k  ("total")]
    r_k   = a r_{k-1} + (1 - a) u_k / T,          r_0 = 0

``u_k / T`` is the interval's mean external torque: the momentum change is
exact (no quadrature), the motor torque is held over the control period
(zero-order hold) so its impulse is exactly ``T tau_m``, and the smooth known
term ``h`` takes the trapezoid rule. The update is then the exact
zero-order-hold discretisation of ``r' = K_I (tau_ext - r)``: for a constant
``tau_ext`` it gives ``r_k = tau_ext (1 - exp(-K_I t_k))`` sample for sample.
(The code keeps ``[p_k, h_k, x_k, p_(k-1), h_(k-1), x_(k-1), tau_m,k]`` in one
buffer, ``x`` = ``tau_J`` or ``theta'``, and applies the whole right-hand side
as one product with a matrix rebuilt only when ``T`` changes; ``B theta'`` and
viscous friction enter through that matrix.)

Discretisation error: the trapezoid's error over an interval is
``-T^3/12 h''(xi)``, so ``u_k / T`` differs from the interval mean of
``tau_ext`` by ``T^2/12 |h''|``. For the link variant ``h`` carries the joint
torque's elastic oscillation (amplitude ``A``, angular frequency ``w``: the
3R's elastic modes are at 160, 186 and 329 rad/s), giving
``T^2 w^2 A / 12``: at ``T = 1 ms`` that is below 1 % of ``A``. A ``tau_ext`` that varies inside an interval is
replaced by its interval mean (an O(T) delay of ``T/2``). Sensor noise enters
``u_k / T`` undivided for ``tau_J`` (white, so ``r`` has std
``std(tau_J noise) sqrt((1 - a) / 2)``, about ``sqrt(K_I T / 2)`` of it:
:mod:`~elasticjoint.monitors.torque_level`) and divided by ``T`` for momenta (a
difference of noisy momenta, so ``r`` has std about ``K_I std(p noise)``).

The sample-by-sample interface is that of
:class:`~elasticjoint.monitors.energy_residual.EnergyResidual`; ``update`` returns the
vector ``r`` (n,), which :func:`~elasticjoint.simulation.simulate` logs as
``r_1 .. r_n``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import MeasurementError, ParameterError
from ..measurement import Measurement
from ..model.friction import FrictionModel, ViscousFriction, as_friction_model
from ..model.robot import ElasticRobot
from .base import check_batch_sample, check_sample, stacked_copy

__all__ = ["MomentumResidual", "MOMENTUM_VARIANTS", "DEFAULT_MOMENTUM_GAIN"]

#: ``"link"``: link momentum with the joint torque sensors; ``"total"``: link plus motor momentum, no torque sensors.
MOMENTUM_VARIANTS = ("link", "total")

#: Default ``K_I`` [1/s]: time constant 20 ms, 5 time constants 0.1 s (see the scenarios' MomentumSettings).
DEFAULT_MOMENTUM_GAIN = 50.0


def _per_joint(name: str, value: Any, n: int, *, allow_zero: bool = False) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).copy()
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, value, "must be a number or one number per joint") from exc
    if arr.ndim != 1 or arr.size not in (1, n):
        raise ParameterError(name, value, f"must be a scalar or {n} values (one per joint)")
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if not np.all(np.isfinite(arr)) or (np.any(arr < 0.0) if allow_zero else np.any(arr <= 0.0)):
        raise ParameterError(name, value, "must be finite and " + (">= 0" if allow_zero else "> 0"))
    arr.setflags(write=False)
    return arr


def signal_names(name: str, n: int) -> tuple[str, ...]:
    """The log columns of a vector signal: ``name_1 .. name_n``."""
    return tuple(f"{name}_{j + 1}" for j in range(n))


class MomentumResidual:
    """Generalized-momentum collision monitoring signal ``r`` [Nm] (one per joint).

    Args:
        robot: the monitor's model of the robot (M, C, g from Pinocchio; B, D_J, link friction).
        gain: ``K_I`` [1/s], > 0, a scalar or one per joint (default 50).
        variant: ``"link"`` (joint torque sensors, link momentum) or
            ``"total"`` (no torque sensors: link plus motor momentum and ``tau_m``).
        friction: the monitor's motor friction model for ``"total"`` (None: no
            friction term), or a viscous coefficient [Nms/rad]; ignored by ``"link"``.
        thresholds: ``eps_j`` [Nm] per joint (scalar or n values), for
            :meth:`detected` and :func:`~elasticjoint.detection.isolation.isolate`; None leaves them unset.
        name: the log column (``simulate`` logs ``name_1 .. name_n``).

    ``update(t, measurement, tau_m)`` takes the sample at ``t`` and the motor
    torque held over the interval that ends at ``t``; the first call sets
    ``p(0)`` and returns zeros. It returns a new array each call (the monitor
    never writes into an array it returned). A malformed sample raises
    :class:`~elasticjoint.errors.MeasurementError` and changes nothing.
    """

    #: The rigid-body terms of the last batch sample, shared by the momentum residuals that receive the
    #: same Measurement object in turn: (measurement, model, M q', C^T q' - g).
    _last_rows: tuple | None = None

    def __init__(
        self,
        robot: ElasticRobot,
        gain: float | Sequence[float] = DEFAULT_MOMENTUM_GAIN,
        variant: str = "link",
        friction: FrictionModel | float | None = None,
        thresholds: float | Sequence[float] | None = None,
        name: str = "r",
    ) -> None:
        if variant not in MOMENTUM_VARIANTS:
            raise ParameterError("variant", variant, f"must be one of {MOMENTUM_VARIANTS}")
        n = robot.n
        self.robot = robot
        self.n = n
        self.gain = _per_joint("gain", gain, n)
        self.variant = variant
        self.friction = as_friction_model(friction, n, "friction")
        self.thresholds = None if thresholds is None else _per_joint("thresholds", thresholds, n, allow_zero=True)
        self.name = name
        self._model = robot.model
        self._data = robot.model.createData()
        self._total = variant == "total"
        self._b = np.array(robot.motor_inertia, dtype=float)
        self._motor_friction = None if (not self._total or self.friction.is_zero) else self.friction
        # viscous motor friction is linear in theta': fold it into the update matrix below
        self._viscous = (
            np.array(self._motor_friction.coefficient, dtype=float)
            if isinstance(self._motor_friction, ViscousFriction)
            else None
        )
        if self._viscous is not None:
            self._motor_friction = None
        self._damping = (
            None if (self._total or np.all(robot.joint_damping == 0.0)) else np.array(robot.joint_damping)
        )
        self._link_friction = None if robot.link_friction.is_zero else robot.link_friction
        # Pinocchio's Python crba returns the whole symmetric matrix; check once, else symmetrise per call
        q = pin.neutral(self._model) + 0.3 + 0.17 * np.arange(n)  # a generic pose (M not diagonal)
        M = pin.crba(self._model, self._data, q)
        self._symmetrise = not np.array_equal(M, M.T)
        self._zeros = np.zeros(n)
        self._zeros.setflags(write=False)
        self._stacked: tuple[MomentumResidual, ...] | None = None
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every sample: the next update sets ``p(0)`` and returns zeros."""
        n = self.n
        self._t: float | None = None
        # one buffer [p_k, h_k, x_k, p_(k-1), h_(k-1), x_(k-1), tau_m,k] with x = tau_J ("link")
        # or theta' ("total"), so that the update is one product with a matrix W (see _weights)
        self._buf = np.zeros(7 * n)
        self._p, self._h, self._x = self._buf[:n], self._buf[n : 2 * n], self._buf[2 * n : 3 * n]
        self._cur, self._prev = self._buf[: 3 * n], self._buf[3 * n : 6 * n]
        self._tau = self._buf[6 * n :]
        self._period = -1.0
        self._a = np.zeros(n)
        self._w = np.zeros((n, 7 * n))
        self.r = np.zeros(self.n)
        self.momentum0: np.ndarray | None = None
        self._rows: int | None = None
        self._row_buf: np.ndarray | None = None
        self._pools: tuple | None = None
        self._coriolis: np.ndarray | None = None
        self._row_terms: list | None = None

    # ------------------------------------------------------------ batches
    def batch_group(self) -> tuple:
        """Monitors with equal groups can be :meth:`stack`-ed into one batch update."""
        return (type(self), self.variant, self.n)

    @classmethod
    def stack(cls, monitors: Sequence[MomentumResidual]) -> MomentumResidual:
        """One monitor that updates the rows of a batch, row ``v`` as ``monitors[v]`` would.

        The monitors must share one Pinocchio model and variant; gains,
        frictions, motor inertias and damping may differ.
        """
        out = stacked_copy(monitors, MomentumResidual, "MomentumResidual objects of one variant on one model",
                           lambda m, first: m.variant == first.variant)
        out._stacked = tuple(monitors)
        out.reset()
        return out

    def snapshot(self, row: int | None = None) -> dict[str, Any]:
        """The monitor's state after its last sample (of batch row ``row``), for :meth:`restore`."""
        if row is None:
            buf = self._buf if self._rows is None else self._row_buf
            return {"t": self._t, "buf": None if buf is None else buf.copy(), "r": np.array(self.r),
                    "momentum0": None if self.momentum0 is None else np.array(self.momentum0)}
        return {
            "t": self._t,
            "buf": None if self._row_buf is None else self._row_buf[row].copy(),
            "r": np.array(self.r[row]),
            "momentum0": None if self.momentum0 is None else np.array(self.momentum0[row]),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Set the state a :meth:`snapshot` recorded."""
        self.reset()
        self._t = state["t"]
        self.r = np.array(state["r"])
        self.momentum0 = state["momentum0"]
        if state["buf"] is not None and np.ndim(state["buf"]) == 1:
            self._buf[:] = state["buf"]
        elif state["buf"] is not None:
            self._row_buf = np.array(state["buf"])
            self._rows = self._row_buf.shape[0]

    def _coriolis_rows(self, V: int) -> np.ndarray:
        if self._coriolis is None or self._coriolis.shape[0] != V:
            self._coriolis = np.empty((V, self.n, self.n))
        return self._coriolis

    def _update_rows(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        """:meth:`update` on a batch: (V, n) fields, ``r`` (V, n)."""
        n = self.n
        V = check_batch_sample(t, measurement, tau_m, n, self._t, self._rows)
        members = self._stacked or (self,) * V
        if len(members) != V:
            raise MeasurementError("q", measurement.q.shape, f"must have {len(members)} rows, one per stacked monitor")
        model, data, Q, DQ, DTH = self._model, self._data, measurement.q, measurement.dq, measurement.dtheta
        if self._row_buf is None or self._row_buf.shape[0] != V:  # (a refused first batch may have had other rows)
            self._row_buf = np.zeros((V, 7 * n))
        buf = self._row_buf
        P, H, X = buf[:, :n], buf[:, n : 2 * n], buf[:, 2 * n : 3 * n]
        # M q' and g(q) of every row by Pinocchio's parallel RNEA: RNEA(q, 0, q') without gravity
        # is M(q) q', RNEA(q, 0, 0) is g(q); C(q, q')^T q' row by row (no batched Coriolis matrix)
        pools = self._pools
        if pools is None or pools[2].shape != (V, n):
            free = model.copy()
            free.gravity = pin.Motion.Zero()
            pools = self._pools = (pin.ModelPool(free, 1), pin.ModelPool(model, 1), np.zeros((V, n)), np.empty((V, n)))
        free_pool, pool, zeros, g = pools
        shared = MomentumResidual._last_rows
        if shared is not None and shared[0] is measurement and shared[1] is model and shared[2].shape == P.shape:
            # the same sample of the same rows just went through another momentum residual (the link and
            # the total variants of one batch): its rigid-body terms M q' and C^T q' - g are the same
            np.copyto(P, shared[2])
            np.copyto(H, shared[3])
        else:
            rnea = pin.rneaInParallel
            rnea(1, free_pool, Q.T, zeros.T, DQ.T, P.T)
            rnea(1, pool, Q.T, zeros.T, zeros.T, g.T)
            coriolis, C = pin.computeCoriolisMatrix, self._coriolis_rows(V)
            for v in range(V):
                C[v] = coriolis(model, data, Q[v], DQ[v])
            np.matmul(DQ[:, None, :], C, out=H[:, None, :])
            H -= g
            # kept with the measurement object itself (which a batch passes unchanged to every monitor)
            MomentumResidual._last_rows = (measurement, model, P.copy(), H.copy())
        if self._total:
            np.copyto(X, DTH)
        else:
            np.copyto(X, measurement.tau_J)
        if self._row_terms is None:  # the rows whose known torque has friction or damping terms
            self._row_terms = [
                (v, m._motor_friction if self._total else None, None if self._total else m._damping, m._link_friction)
                for v, m in enumerate(members)
                if (self._total and m._motor_friction is not None)
                or (not self._total and m._damping is not None)
                or m._link_friction is not None
            ]
        for v, motor_friction, damping, link_friction in self._row_terms:
            if motor_friction is not None:
                H[v] -= motor_friction.torque(DTH[v])
            if damping is not None:
                H[v] += damping * (DTH[v] - DQ[v])
            if link_friction is not None:
                H[v] -= link_friction.torque(DQ[v])
        if self._t is None:
            p0 = P.copy()
            if self._total:
                p0 += np.stack([m._b for m in members]) * DTH
            r = np.zeros((V, n))
        else:
            period = t - self._t
            kept = (self._a, self._w, self._period, buf[:, 6 * n :].copy() if self._total else None)
            if abs(period - self._period) > 1e-9 * period:
                weights = [_weight_matrix(m.gain, m._b, m._viscous, m._total, period) for m in members]
                self._a = np.stack([w[0] for w in weights])
                self._w = np.stack([w[1] for w in weights])
                self._period = period
            if self._total:
                np.copyto(buf[:, 6 * n :], tau_m)
            r = self._a * self.r
            r += np.matmul(self._w, buf[:, :, None])[:, :, 0]
        if not (math.isfinite(float(buf[:, : 3 * n].sum())) and math.isfinite(float(r.sum()))):
            cur = np.isfinite(buf[:, : 3 * n]).all(axis=1) & np.isfinite(r).all(axis=1)
            self._undo(buf[:, : 3 * n], buf[:, 3 * n : 6 * n], buf[:, 6 * n :], None if self._t is None else kept)
            raise MeasurementError(
                "measurement", f"row {int(np.flatnonzero(~cur)[0])}", "gives a non-finite momentum or residual"
            )
        if self._t is None:
            self.momentum0 = p0
        np.copyto(buf[:, 3 * n : 6 * n], buf[:, : 3 * n])
        self._t = float(t)
        self._rows = V
        self.r = r
        return r

    @property
    def settling_time(self) -> float:
        """``5 / min(K_I)`` [s]: r reaches 99.3 % of a step in tau_ext (and decays after it)."""
        return 5.0 / float(np.min(self.gain))

    @property
    def signals(self) -> tuple[str, ...]:
        """The names of the components, ``name_1 .. name_n``."""
        return signal_names(self.name, self.n)

    # ------------------------------------------------------------- the model
    def momentum(self, m: Measurement) -> np.ndarray:
        """The monitored momentum: ``M(q) q'`` ("link") or ``M(q) q' + B theta'`` ("total")."""
        M = pin.crba(self._model, self._data, m.q)
        if self._symmetrise:
            M = np.triu(M) + np.triu(M, 1).T
        p = M @ m.dq
        if self._total:
            p += self._b * m.dtheta
        return p

    def known_torque(self, m: Measurement) -> np.ndarray:
        """``h`` of the module docstring: the momentum's rate without ``tau_ext`` (and without ``tau_m``)."""
        h = m.dq @ pin.computeCoriolisMatrix(self._model, self._data, m.q, m.dq)  # C^T q'
        h -= pin.computeGeneralizedGravity(self._model, self._data, m.q)
        if self._total:
            if not self.friction.is_zero:
                h -= self.friction.torque(m.dtheta)
        else:
            h += m.tau_J
            if self._damping is not None:
                h += self._damping * (m.dtheta - m.dq)
        if self._link_friction is not None:
            h -= self._link_friction.torque(m.dq)
        return h

    # ---------------------------------------------------------------- update
    def _undo(self, cur: np.ndarray, prev: np.ndarray, tau: np.ndarray, kept: tuple | None) -> None:
        """Back to the state before a refused sample: the current slots equal the previous ones after
        every accepted sample; ``kept`` holds the weights and the held torque the sample replaced."""
        np.copyto(cur, prev)
        if kept is not None:
            self._a, self._w, self._period, held = kept
            if held is not None:
                np.copyto(tau, held)

    def _weights(self, period: float) -> None:
        """``a = exp(-K_I T)`` and ``W`` with ``W buf = (1 - a) u_k / T`` (module docstring)."""
        self._a, self._w = _weight_matrix(self.gain, self._b, self._viscous, self._total, period)
        self._period = period

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        """Advance to sample ``t`` and return ``r`` [Nm] (n,).

        A measurement of (V, n) arrays (a batch of runs, each row its own run)
        gives ``r`` of every row, (V, n), with the same operations row by row.
        """
        try:
            batch = measurement.q.ndim == 2
        except AttributeError:  # not a measurement: check_sample names what is wrong
            batch = False
        if batch or self._rows is not None:
            return self._update_rows(t, measurement, tau_m)
        check_sample(t, measurement, tau_m, self.n, self._t)
        # momentum() and known_torque() written into the buffer: this runs at the control rate
        model, data, q, dq = self._model, self._data, measurement.q, measurement.dq
        M = pin.crba(model, data, q)
        if self._symmetrise:
            M = np.triu(M) + np.triu(M, 1).T
        h = self._h
        np.dot(M, dq, out=self._p)  # link momentum M q' (B theta' enters through W)
        np.dot(dq, pin.computeCoriolisMatrix(model, data, q, dq), out=h)  # C^T q'
        h -= pin.computeGeneralizedGravity(model, data, q)
        if self._total:
            np.copyto(self._x, measurement.dtheta)
            if self._motor_friction is not None:
                h -= self._motor_friction.torque(measurement.dtheta)
        else:
            np.copyto(self._x, measurement.tau_J)
            if self._damping is not None:
                h += self._damping * (measurement.dtheta - dq)
        if self._link_friction is not None:
            h -= self._link_friction.torque(dq)
        if self._t is None:
            momentum0 = self.momentum(measurement)
            r = self._zeros.copy()
        else:
            period = t - self._t
            kept = (self._a, self._w, self._period, self._tau.copy() if self._total else None)
            if abs(period - self._period) > 1e-9 * period:  # sample times k T differ in the last bits
                self._weights(period)
            if self._total:
                np.copyto(self._tau, tau_m)
            r = self._a * self.r
            r += self._w @ self._buf
        # the current slots are scratch until here: refuse a sample whose products overflow, state unchanged
        # (a non-finite p_k, h_k or x_k reaches r through W, whose coefficients on them are nonzero)
        if self._t is None:  # the first sample's slots become the next one's previous ones: all checked
            size = momentum0.dot(momentum0) + self._cur.dot(self._cur)
        else:
            size = r.dot(r)
        if not math.isfinite(size):
            self._undo(self._cur, self._prev, self._tau, None if self._t is None else kept)
            raise MeasurementError("measurement", f"t={t!r}", "gives a non-finite momentum or residual (values too large)")
        if self._t is None:
            self.momentum0 = momentum0
        np.copyto(self._prev, self._cur)
        self._t = float(t)
        self.r = r
        return r

    # ------------------------------------------------------------ detection
    def _eps(self) -> np.ndarray:
        if self.thresholds is None:
            raise ParameterError("thresholds", None, "this monitor was built without thresholds")
        return self.thresholds

    def detected(self, r: np.ndarray | None = None) -> bool:
        """True if some ``|r_j| > eps_j`` (the current ``r`` by default)."""
        return bool(np.any(np.abs(self.r if r is None else r) > self._eps()))

    def __repr__(self) -> str:
        gains = np.array2string(self.gain, separator=", ")
        return f"MomentumResidual({self.robot.name!r}, variant={self.variant!r}, gain={gains}, name={self.name!r})"


def _weight_matrix(
    gain: np.ndarray, b: np.ndarray, viscous: np.ndarray | None, total: bool, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """``a = exp(-K_I T)`` (n,) and the (n, 7n) matrix ``W`` with ``W buf = (1 - a) u_k / T``."""
    n = gain.size
    a = np.exp(-gain * period)
    c = (1.0 - a) / period
    half = 0.5 * period
    W = np.zeros((n, 7 * n))
    i = np.arange(n)
    W[i, i] = c  # p_k
    W[i, n + i] = -c * half  # h_k
    W[i, 3 * n + i] = -c  # p_(k-1)
    W[i, 4 * n + i] = -c * half  # h_(k-1)
    if total:
        visc = viscous if viscous is not None else 0.0
        W[i, 2 * n + i] = c * (b + half * visc)  # B theta'_k, and +T/2 D_v theta'_k
        W[i, 5 * n + i] = c * (-b + half * visc)  # -B theta'_(k-1), +T/2 D_v theta'_(k-1)
        W[i, 6 * n + i] = -c * period  # the impulse T tau_m of the held motor torque
    else:
        W[i, 2 * n + i] = -c * half  # tau_J,k
        W[i, 5 * n + i] = -c * half  # tau_J,(k-1)
    return a, W
