"""Many variants of one simulation, stepped together.

Sweeps (noise seeds, friction coefficients, thresholds, contact schedules)
run the same robot many times. :func:`simulate_batch` steps ``V`` variants in
lockstep: one call of Pinocchio's ``abaInParallel`` computes the link
accelerations of all of them, one matrix product advances all states, and
the controller, contacts, sensors and energy residual work on ``(V, n)``
arrays. It returns one :class:`~elasticjoint.simulation.SimulationResult` per
variant, equal to what :func:`~elasticjoint.simulation.simulate` returns for
that variant alone, up to round-off: ``abaInParallel`` evaluates ABA in
Pinocchio's WORLD convention (``simulate`` uses its LOCAL one), the contact
torques ``J^T F`` come from a batched RNEA (below), the products are batched.
Over a 30 s run that leaves differences of order 1e-12 in the states.

What the batch vectorises:

* the plant (:class:`~elasticjoint.integrator.SemiImplicitEuler`'s step
  matrix, one per variant, applied to all work vectors at once);
* :class:`~elasticjoint.control.MotorPDController` (eq. 22);
* contact schedules (eq. 19): the torque of a point force ``F`` at a point
  ``p`` is ``J_p(q)^T F``, which is also the generalized gravity of a model
  whose only mass is a unit point mass at ``p`` under gravity ``-F``; one
  ``rneaInParallel`` call per acting contact gives it for every variant;
* :class:`~elasticjoint.sensors.SensorModel` (eq. 21): each variant keeps its
  own seeded generator and draws in the same order as its sequential reader;
* :class:`~elasticjoint.monitors.energy.EnergyResidual` (eq. 13) and the
  logged energy: Pinocchio's potential energy per variant, its kinetic energy
  per variant or, with threads, ``0.5 dq^T (M dq)`` with ``M dq`` from a
  batched RNEA without gravity.

Any other controller, external torque or monitor is called variant by
variant, as ``simulate`` would (correct, not faster).

:func:`run_scenarios_batch` runs named scenarios this way and returns the
same :class:`~elasticjoint.experiments.ScenarioRun` objects as
:func:`~elasticjoint.experiments.run_scenario`: it lets ``run_scenario`` build
each case and post-process its result exactly as it always does, and only
replaces the simulation step by the batch.
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .contacts import BoundSchedule
from .control import MotorPDController
from .errors import ParameterError, SimulationError
from .integrator import SemiImplicitEuler
from .monitors.energy import EnergyResidual
from .robot import ElasticRobot, State
from .sensors import IDEAL_SENSORS, Measurement, SensorModel
from .simulation import (
    _SIMULATE_HOOK,
    STATE_COLUMNS,
    SimulationResult,
    _as_torque,
    _resolve_external,
    _rowdot,
    check_rates,
    divergence_error,
)

__all__ = ["simulate_batch", "run_scenarios_batch", "default_threads"]

#: Noise samples drawn per generator call (per variant and channel).
_NOISE_CHUNK = 1024


def default_threads(variants: int) -> int:
    """Threads for Pinocchio's parallel ABA and RNEA: one below 32 variants, else one per core.

    Measured on 2 cores (3R elbow): for 8 variants a second thread makes the
    ABA call slower (12 us against 6 us, and far worse when the other core
    is busy); for 64 it saves a third (29 us against 44 us).
    """
    return 1 if variants < 32 else max(1, os.cpu_count() or 1)


def _broadcast(name: str, value: Any, count: int, is_single: Callable[[Any], bool]) -> list[Any]:
    if is_single(value):
        return [value] * count
    items = list(value)
    if len(items) != count:
        raise ParameterError(name, f"{len(items)} items", f"must have one item per variant ({count})")
    return items


def _is_numbers(x: Any) -> bool:
    """A 1-D array or sequence of numbers (one torque vector), not one item per variant."""
    if isinstance(x, np.ndarray):
        return x.ndim == 1
    return isinstance(x, (list, tuple)) and all(isinstance(v, (int, float, np.number)) for v in x)


def _count(*candidates: tuple[Any, Callable[[Any], bool]]) -> int:
    """The number of variants: the length of the first argument given per variant."""
    for value, is_single in candidates:
        if value is not None and not is_single(value):
            return len(value)
    return 1


# ------------------------------------------------------------------ plant
class _BatchPlant:
    """Semi-implicit Euler on ``V`` work vectors at once (rows of ``(V, width)`` arrays)."""

    def __init__(self, robots: Sequence[ElasticRobot], h: float, threads: int) -> None:
        self.robots = robots
        self.V, self.n, self.h = len(robots), robots[0].n, h
        model = robots[0].model
        for i, r in enumerate(robots):
            if r.model is not model and r.model != model:
                raise ParameterError(
                    "robots",
                    i,
                    "every variant must share one Pinocchio model (kinematics, inertias, gravity)",
                )
        self.model = model
        self.threads = threads
        self.pool = pin.ModelPool(model, max(threads, 1))
        singles = [SemiImplicitEuler(r, h) for r in robots]  # each variant's step matrix and maps
        self.motor_nonlinear = [s._motor_nonlinear for s in singles]
        self.link_nonlinear = [s._link_nonlinear for s in singles]
        self.nonlinear = any(f is not None for f in self.motor_nonlinear + self.link_nonlinear)
        width = max(s._width for s in singles)
        n, V = self.n, self.V

        def padded(P: np.ndarray) -> np.ndarray:
            out = np.zeros((P.shape[0], width))
            out[:, : P.shape[1]] = P
            return out

        Ps = [padded(s._P) for s in singles]
        self.shared = all(np.array_equal(P, Ps[0]) for P in Ps)
        self.PT = np.ascontiguousarray(Ps[0].T) if self.shared else None
        self.Pb = None if self.shared else np.stack(Ps)
        self.stiffness_maps = np.stack([s._stiffness_map for s in singles])  # (V, n, 2n)
        self.L = np.stack([s._L for s in singles])  # (V, n, 4n)
        self.work = [_BatchWork(V, n, width) for _ in range(2)]
        w = self.work[0]
        self.state, self.q, self.theta, self.dq, self.dtheta = w.x, w.q, w.theta, w.dq, w.dtheta
        self.tau_in = np.zeros((V, n))
        self.ext = np.zeros((V, n))

    def set_states(self, states: Sequence[State]) -> None:
        for i, s in enumerate(states):
            self.q[i], self.dq[i], self.theta[i], self.dtheta[i] = s.q, s.dq, s.theta, s.dtheta

    def joint_torque(self) -> np.ndarray:
        """``K_J (theta - q)`` per variant, (V, n)."""
        return np.matmul(self.stiffness_maps, self.work[0].pos[:, :, None])[:, :, 0]

    def _product(self, src: _BatchWork, dst: _BatchWork) -> None:
        if self.shared:
            np.matmul(src.Z, self.PT, out=dst.target)
        else:
            np.matmul(self.Pb, src.Z[:, :, None], out=dst.target[:, :, None])

    def _nonlinear_terms(self, w: _BatchWork, link_torque: np.ndarray) -> np.ndarray:
        """Nonlinear friction, variant by variant (any FrictionModel)."""
        if any(f is not None for f in self.link_nonlinear):
            if link_torque is w.tau:
                link_torque = self.tau_in
                link_torque[...] = w.tau
            for i, f in enumerate(self.link_nonlinear):
                if f is not None:
                    link_torque[i] -= f.torque(w.dq[i])
        for i, f in enumerate(self.motor_nonlinear):
            if f is not None:
                w.f[i] = f.torque(w.dtheta[i])
        return link_torque

    def advance(self, tau_m: np.ndarray, substeps: int, external: _BatchExternal | None, t0: float) -> None:
        """``substeps`` plant steps of every variant with its ``tau_m`` row held; see ``SemiImplicitEuler``."""
        w0, w1 = self.work
        w0.tau_m[...] = tau_m
        w1.tau_m[...] = tau_m
        np.matmul(self.L, w0.x[:, :, None], out=w0.tau[:, :, None])
        aba, nt, pool, h, product = pin.abaInParallel, self.threads, self.pool, self.h, self._product
        ext, tau_in = self.ext, self.tau_in
        if external is None and not self.nonlinear:
            for i in range(substeps):
                w, other = (w0, w1) if i & 1 == 0 else (w1, w0)
                aba(nt, pool, w.qT, w.dqT, w.tauT, w.ddqT)
                product(w, other)
        else:
            for i in range(substeps):
                w, other = (w0, w1) if i & 1 == 0 else (w1, w0)
                link_torque = w.tau
                if external is not None:
                    external.evaluate(t0 + i * h, w.q, ext)
                    np.add(w.tau, ext, out=tau_in)
                    link_torque = tau_in
                if self.nonlinear:
                    link_torque = self._nonlinear_terms(w, link_torque)
                aba(nt, pool, w.qT, w.dqT, link_torque.T, w.ddqT)
                product(w, other)
        if substeps & 1:
            w0.target[...] = w1.target


class _BatchWork:
    """``V`` work vectors as the rows of one array, with the views ``simulate``'s integrator has per vector.

    The ``...T`` views are the (n, V) column-major blocks Pinocchio's parallel
    algorithms read and write in place.
    """

    def __init__(self, V: int, n: int, width: int) -> None:
        self.Z = Z = np.zeros((V, width))
        self.x, self.pos = Z[:, : 4 * n], Z[:, : 2 * n]
        self.q, self.theta, self.dq, self.dtheta = (
            Z[:, :n],
            Z[:, n : 2 * n],
            Z[:, 2 * n : 3 * n],
            Z[:, 3 * n : 4 * n],
        )
        self.tau, self.ddq, self.tau_m = Z[:, 4 * n : 5 * n], Z[:, 5 * n : 6 * n], Z[:, 6 * n : 7 * n]
        self.f = Z[:, 7 * n : 8 * n] if width >= 8 * n else None
        self.target = Z[:, : 5 * n]
        self.qT, self.dqT, self.tauT, self.ddqT = self.q.T, self.dq.T, self.tau.T, self.ddq.T


# ---------------------------------------------------------------- contacts
class _PointMassTorque:
    """``J_p(q)^T F`` for a batch of ``q``: the generalized gravity of a unit point mass at ``p``, gravity ``-F``."""

    def __init__(
        self, robot: ElasticRobot, link: str, offset: Sequence[float], force: np.ndarray, threads: int
    ):
        model = robot.model.copy()
        frame = model.frames[robot.frame_id(link)]
        point = frame.placement.act(np.asarray(offset, dtype=float))  # in the parent joint's frame
        for j in range(model.njoints):
            model.inertias[j] = pin.Inertia.Zero()
        model.inertias[frame.parentJoint] = pin.Inertia(1.0, point, np.zeros((3, 3)))
        model.gravity = pin.Motion(-np.asarray(force, dtype=float), np.zeros(3))
        self.pool = pin.ModelPool(model, max(threads, 1))
        self.threads = threads

    def __call__(self, q: np.ndarray, out: np.ndarray, zeros: np.ndarray) -> None:
        """Write ``J^T F`` for the rows of ``q`` (m, n) into ``out`` (m, n), C-contiguous."""
        pin.rneaInParallel(self.threads, self.pool, q.T, zeros.T, zeros.T, out.T)


class _BatchExternal:
    """External joint torques of ``V`` variants: contact schedules vectorised, anything else per variant."""

    def __init__(self, externals: Sequence[Any], robots: Sequence[ElasticRobot], threads: int) -> None:
        self.V, self.n = len(robots), robots[0].n
        groups: dict[tuple, list[int]] = {}
        self.generic: list[tuple[int, Callable, Any]] = []
        for i, (ext, robot) in enumerate(zip(externals, robots, strict=True)):
            fn, active = _resolve_external(ext, robot)
            if fn is None:
                continue
            if isinstance(fn, BoundSchedule):
                groups.setdefault(tuple(fn.schedule.contacts), []).append(i)
            else:
                self.generic.append((i, fn, active))
        cache: dict[tuple, _PointMassTorque] = {}
        self.groups = []
        for contacts, rows in groups.items():
            terms = []
            for c in contacts:
                key = (c.link, c.offset, c.force)
                if key not in cache:
                    cache[key] = _PointMassTorque(
                        robots[rows[0]], c.link, c.offset, np.asarray(c.force), threads
                    )
                terms.append((c.start, c.end, c.profile == "ramp", cache[key]))
            idx = None if len(rows) == self.V else np.array(rows)
            m = len(rows)
            # (rows or None for all, (start, end, ramp, torque) per contact, sum, one term, zero velocities)
            self.groups.append(
                (idx, terms, np.zeros((m, self.n)), np.zeros((m, self.n)), np.zeros((m, self.n)))
            )
        self.any = bool(self.groups or self.generic)
        self._only = None
        self._zeros = np.zeros((self.V, self.n))
        self._extra = np.zeros((self.V, self.n))

    def period(self, t0: float, t1: float) -> _BatchExternal | None:
        """This object if something may act in ``[t0, t1)``, with the acting terms selected, else None."""
        self._acting = [
            (idx, [tm for tm in terms if tm[0] < t1 and tm[1] > t0], out, term, zeros)
            for idx, terms, out, term, zeros in self.groups
        ]
        self._acting = [g for g in self._acting if g[1]]
        self._generic_now = [(i, fn) for i, fn, active in self.generic if active is None or active(t0, t1)]
        # the common case: one schedule for every variant, nothing else
        self._only = self._acting[0][1] if len(self._acting) == 1 and self._acting[0][0] is None else None
        if self._generic_now:
            self._only = None
        return self if (self._acting or self._generic_now) else None

    def at_sample(self, t: float, q: np.ndarray, out: np.ndarray) -> None:
        """The logged ``tau_ext`` at a control instant (as ``simulate`` logs it)."""
        out[...] = 0.0
        for idx, terms, acc, term, zeros in self.groups:
            self._group(t, q, idx, terms, acc, term, zeros, out)
        for i, fn, active in self.generic:
            if active is None or active(t, t):
                out[i] = fn(t, q[i].copy())

    def evaluate(self, t: float, q: np.ndarray, out: np.ndarray) -> None:
        """``tau_ext`` at plant time ``t`` for the terms selected by :meth:`period`."""
        if self._only is not None:
            first = True
            for start, end, ramp, torque in self._only:
                if start < t < end:
                    target = out if first else self._extra
                    torque(q, target, self._zeros)
                    if ramp:
                        target *= (t - start) / (end - start)
                    if not first:
                        out += target
                    first = False
            if first:
                out[...] = 0.0
            return
        out[...] = 0.0
        for idx, terms, acc, term, zeros in self._acting:
            self._group(t, q, idx, terms, acc, term, zeros, out)
        for i, fn in self._generic_now:
            out[i] = fn(t, q[i].copy())

    @staticmethod
    def _group(t, q, idx, terms, acc, term, zeros, out) -> None:
        first = True
        for start, end, ramp, torque in terms:
            if start < t < end:
                torque(q if idx is None else q[idx], term, zeros)
                if ramp:
                    term *= (t - start) / (end - start)
                if first:
                    acc[...] = term
                    first = False
                else:
                    acc += term
        if not first:
            if idx is None:
                out += acc
            else:
                out[idx] += acc


# ----------------------------------------------------------------- sensors
_CHANNELS = ("q", "theta", "tau_J", "dq", "dtheta")  # the order a SensorReader draws in


class _BatchSensors:
    """Measurements of ``V`` variants (eq. 21), each variant's noise from its own generator."""

    def __init__(self, models: Sequence[SensorModel], n: int) -> None:
        self.V, self.n = len(models), n
        self.models = models
        fd = np.array([m.velocity == "finite-difference" for m in models])
        self.fd = None if not fd.any() else fd
        gam = np.array(
            [[m.link_encoder, m.motor_encoder, m.torque, m.link_velocity, m.motor_velocity] for m in models]
        )
        gam[fd, 3:] = 0.0  # finite differences draw no velocity noise
        self.gamma = gam  # (V, 5)
        self.noisy = np.flatnonzero((gam != 0.0).any(axis=1))
        self.rngs = {int(v): np.random.default_rng(models[v].seed) for v in self.noisy}
        self.channel_rows = [np.flatnonzero(gam[:, c] != 0.0) for c in range(5)]
        #: variants whose measured q and dq are the true ones
        self.exact_positions = (gam[:, 0] == 0.0) & (gam[:, 3] == 0.0) & ~fd
        # position of each noisy variant's channel c in its per-sample draw (-1: no draw)
        self._noise = np.zeros((len(self.noisy), _NOISE_CHUNK, 5, n))
        self._chunk_pos = _NOISE_CHUNK
        row_of = {int(v): i for i, v in enumerate(self.noisy)}
        # per channel: (rows with noise or None for every row, their rows in the noise buffer, gamma column)
        self._plan = []
        for c, rows in enumerate(self.channel_rows):
            if rows.size == 0:
                self._plan.append(None)
            elif rows.size == self.V:
                self._plan.append((None, slice(None), gam[:, c][:, None].copy()))
            else:
                self._plan.append(
                    (rows, np.array([row_of[int(v)] for v in rows]), gam[rows, c][:, None].copy())
                )
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None

    def _refill(self) -> None:
        for i, v in enumerate(self.noisy):
            used = np.flatnonzero(self.gamma[v] != 0.0)
            draw = self.rngs[int(v)].standard_normal((_NOISE_CHUNK, used.size, self.n))
            self._noise[i] = 0.0
            self._noise[i][:, used, :] = draw
        self._chunk_pos = 0

    def measure(self, t: float, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.noisy.size:
            if self._chunk_pos == _NOISE_CHUNK:
                self._refill()
            noise = self._noise[:, self._chunk_pos]  # (noisy, 5, n)
            self._chunk_pos += 1
        out = {}
        for c, name in enumerate(_CHANNELS):
            x = values[name]
            plan = self._plan[c]
            if plan is None:
                out[name] = x.copy()
                continue
            rows, buffer_rows, gamma = plan
            nz = noise[buffer_rows, c]
            if rows is None:  # x + x gamma N(0, 1), the reader's operations, for every row
                out[name] = x + x * gamma * nz
            else:
                m = x.copy()
                xr = x[rows]
                m[rows] = xr + xr * gamma * nz
                out[name] = m
        if self.fd is not None:
            fd = self.fd
            if self._previous is None:
                out["dq"][fd] = 0.0
                out["dtheta"][fd] = 0.0
            else:
                t0, q0, th0 = self._previous
                dt = t - t0
                out["dq"][fd] = (out["q"][fd] - q0[fd]) / dt
                out["dtheta"][fd] = (out["theta"][fd] - th0[fd]) / dt
            self._previous = (t, out["q"].copy(), out["theta"].copy())
        return out


# -------------------------------------------------------------- controllers
class _BatchController:
    """Motor commands of ``V`` variants: the motor PD law vectorised, anything else per variant."""

    def __init__(self, controllers: Sequence[Any], constant: Sequence[np.ndarray], n: int) -> None:
        self.V, self.n = len(controllers), n
        self.controllers = controllers
        self.constant = np.array([np.zeros(n) if c is None else c for c in constant], dtype=float).reshape(
            -1, n
        )
        pd_rows = [i for i, c in enumerate(controllers) if type(c) is MotorPDController]
        self.generic = [i for i, c in enumerate(controllers) if c is not None and i not in set(pd_rows)]
        # unique PD laws: the same arrays and gains give the same command
        uniq: list[MotorPDController] = []
        which = []
        for i in pd_rows:
            c = controllers[i]
            for j, u in enumerate(uniq):
                if u is c or _same_pd(u, c):
                    which.append(j)
                    break
            else:
                uniq.append(c)
                which.append(len(uniq) - 1)
        self.pd_rows = np.array(pd_rows, dtype=int)
        self.pd_all = len(pd_rows) == self.V
        self.pd = uniq
        self.pd_which = np.array(which, dtype=int)
        if uniq:
            self.kp = np.stack([u.kp for u in uniq])[self.pd_which]
            self.kd = np.stack([u.kd for u in uniq])[self.pd_which]
            self.tau_d = np.stack([u.tau_d for u in uniq])  # (U, T, n)
            self.theta_d = np.stack([u.theta_d for u in uniq])
            self.dtheta_d = np.stack([u.dtheta_d for u in uniq])

    def __call__(self, t: float, meas: Mapping[str, np.ndarray]) -> np.ndarray:
        out = self.constant.copy()
        if self.pd:
            ks = [u.index(t) for u in self.pd]  # validates t, as each controller would
            if len(ks) == 1:
                k = ks[0]
                tau_d, theta_d, dtheta_d = self.tau_d[0, k], self.theta_d[0, k], self.dtheta_d[0, k]
            else:
                u = np.arange(len(ks))
                tau_d = self.tau_d[u, ks][self.pd_which]
                theta_d = self.theta_d[u, ks][self.pd_which]
                dtheta_d = self.dtheta_d[u, ks][self.pd_which]
            if self.pd_all:
                out = tau_d + self.kp * (theta_d - meas["theta"]) + self.kd * (dtheta_d - meas["dtheta"])
            else:
                r = self.pd_rows
                out[r] = (
                    tau_d + self.kp * (theta_d - meas["theta"][r]) + self.kd * (dtheta_d - meas["dtheta"][r])
                )
        for i in self.generic:
            m = _measurement_row(t, meas, i)
            out[i] = _as_torque(self.controllers[i](t, m), self.n, "the controller", t)
        if not math.isfinite(float(np.einsum("ij,ij->", out, out))) and not np.isfinite(out).all():
            bad = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
            raise SimulationError(
                f"variant {bad}: the controller returned a non-finite torque {out[bad]!r}", t
            )
        return out


def _same_pd(a: MotorPDController, b: MotorPDController) -> bool:
    return (
        a.t0 == b.t0
        and a.period == b.period
        and np.array_equal(a.kp, b.kp)
        and np.array_equal(a.kd, b.kd)
        and np.array_equal(a.tau_d, b.tau_d)
        and np.array_equal(a.theta_d, b.theta_d)
        and np.array_equal(a.dtheta_d, b.dtheta_d)
    )


def _measurement_row(t: float, meas: Mapping[str, np.ndarray], i: int) -> Measurement:
    return Measurement(
        t=t,
        q=meas["q"][i].copy(),
        dq=meas["dq"][i].copy(),
        theta=meas["theta"][i].copy(),
        dtheta=meas["dtheta"][i].copy(),
        tau_J=meas["tau_J"][i].copy(),
    )


# ------------------------------------------------------------------ monitors
class _Energies:
    """Kinetic and potential energy (Pinocchio) of every variant, true and measured, once per sample.

    Where a variant's sensors leave ``q`` and ``dq`` exact, the measured values
    are the true ones and are not computed twice.
    """

    def __init__(self, model: pin.Model, exact: np.ndarray, threads: int = 1) -> None:
        self.model, self.data = model, model.createData()
        self.inexact = np.flatnonzero(~exact)
        self.threads = threads
        if threads > 1:  # with threads, 0.5 dq^T (M dq), M dq from a batched RNEA without gravity
            free = model.copy()
            free.gravity = pin.Motion.Zero()
            self.pool = pin.ModelPool(free, threads)

    def _pairs(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data = self.model, self.data
        if self.threads > 1:
            momentum = np.empty(q.shape)
            zeros = np.zeros(q.shape)
            pin.rneaInParallel(self.threads, self.pool, q.T, zeros.T, dq.T, momentum.T)
            kinetic = 0.5 * _rowdot(dq, momentum)
        else:
            kinetic = np.array([pin.computeKineticEnergy(model, data, a, b) for a, b in zip(q, dq, strict=True)])
        potential = np.array([pin.computePotentialEnergy(model, data, a) for a in q])
        return kinetic, potential

    def sample(self, true: Mapping[str, np.ndarray], meas: Mapping[str, np.ndarray]) -> None:
        self.true_kinetic, self.true_potential = self._pairs(true["q"], true["dq"])
        self.kinetic, self.potential = self.true_kinetic, self.true_potential
        if self.inexact.size:
            r = self.inexact
            k, p = self._pairs(meas["q"][r], meas["dq"][r])
            self.kinetic, self.potential = self.true_kinetic.copy(), self.true_potential.copy()
            self.kinetic[r], self.potential[r] = k, p


class _BatchEnergyResidual:
    """One :class:`EnergyResidual` per variant (rows ``rows``), updated together (eq. 13)."""

    def __init__(self, rows: Sequence[int], monitors: Sequence[EnergyResidual]) -> None:
        self.rows = np.asarray(rows, dtype=int)
        self.monitors = list(monitors)
        self.gain = np.array([m.gain for m in monitors])
        self.half_b = np.stack([m._half_b for m in monitors])
        self.half_k = np.stack([m._half_k for m in monitors])
        self.half_inv_k = np.stack([m._half_inv_k for m in monitors])
        self.sign = np.array([m._sign for m in monitors])
        self.encoders = np.array([m.elastic_energy == "encoders" for m in monitors])
        self.viscous = np.stack([m._viscous if m._viscous is not None else np.zeros(m.n) for m in monitors])
        self.other_friction = [
            (j, m.friction) for j, m in enumerate(monitors) if not m._no_friction and m._viscous is None
        ]
        self.gains, self.gain_index = np.unique(self.gain, return_inverse=True)
        self.gains = self.gains.tolist()
        self.sources = "encoders" if self.encoders.all() else "torque" if not self.encoders.any() else "mixed"
        self.all_rows = False
        G, n = len(monitors), monitors[0].n
        self.sigma = np.zeros(G)
        self.energy = np.zeros(G)
        self.theta = np.zeros((G, n))
        self.friction_power = np.zeros(G)
        self.t: float | None = None
        self.energy0: np.ndarray | None = None

    def update(
        self, t: float, meas: Mapping[str, np.ndarray], tau_m: np.ndarray, energies: _Energies
    ) -> np.ndarray:
        """``EnergyResidual.update`` for every row: the same operations, one row per variant."""
        r = self.rows
        if self.all_rows:
            q, theta, dtheta, tau_J = meas["q"], meas["theta"], meas["dtheta"], meas["tau_J"]
            kinetic, potential = energies.kinetic, energies.potential
        else:
            q, theta, dtheta, tau_J = (meas[k][r] for k in ("q", "theta", "dtheta", "tau_J"))
            tau_m = tau_m[r]
            kinetic, potential = energies.kinetic[r], energies.potential[r]
        if self.sources == "encoders":
            d = theta - q
            elastic = _rowdot(self.half_k * d, d)
        elif self.sources == "torque":
            elastic = _rowdot(self.half_inv_k * tau_J, tau_J)
        else:
            d = theta - q
            elastic = np.where(
                self.encoders, _rowdot(self.half_k * d, d), _rowdot(self.half_inv_k * tau_J, tau_J)
            )
        energy = kinetic + potential + _rowdot(self.half_b * dtheta, dtheta) + elastic
        friction_power = _rowdot(dtheta, self.viscous * dtheta)
        for j, f in self.other_friction:
            friction_power[j] = f.power(dtheta[j])
        if self.t is None:
            self.energy0 = energy.copy()
        else:
            period = t - self.t
            work = _rowdot(tau_m, theta - self.theta)
            work -= self.sign * 0.5 * period * (self.friction_power + friction_power)
            a = np.array([math.exp(-g * period) for g in self.gains])[self.gain_index]
            self.sigma = a * self.sigma + (1.0 - a) * (energy - self.energy - work) / period
        self.t = float(t)
        self.energy = energy
        self.theta = theta.copy()
        self.friction_power = friction_power
        return self.sigma

    def finish(self) -> None:
        """Leave each monitor object in the state a sequential run leaves it in."""
        for j, m in enumerate(self.monitors):
            m._t = self.t
            m._energy = float(self.energy[j])
            m._theta = self.theta[j].copy()
            m._friction_power = float(self.friction_power[j])
            m.sigma = float(self.sigma[j])
            m.energy0 = None if self.energy0 is None else float(self.energy0[j])


# --------------------------------------------------------------- simulate
def simulate_batch(
    robots: ElasticRobot | Sequence[ElasticRobot],
    duration: float,
    initial_states: State | Sequence[State | None] | None = None,
    *,
    controllers: Any = None,
    tau_m: Any = None,
    externals: Any = None,
    sensors: SensorModel | Sequence[SensorModel | None] | None = None,
    monitors: Sequence[Sequence[Any]] | None = None,
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
    num_threads: int | None = None,
    progress: bool = False,
    metadata: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
) -> list[SimulationResult]:
    """Simulate ``V`` variants of an elastic-joint robot in lockstep.

    Every argument is either one value for all variants or a sequence with one
    item per variant (``V`` is the length of the first such sequence). Variant
    ``i`` gets what :func:`~elasticjoint.simulation.simulate` would return for
    ``simulate(robots[i], duration, initial_states[i], controller=controllers[i],
    tau_m=tau_m[i], external=externals[i], sensors=sensors[i],
    monitors=monitors[i], ...)``, up to round-off (see the module docstring).

    Args:
        robots: the robots; they must share one Pinocchio model (the motor layer:
            B, K_J, D_J, friction may differ).
        duration: simulated time [s], a whole number of control periods.
        initial_states: states at t = 0 (default: all zero).
        controllers: ``controller(t, measurement) -> tau_m`` per variant, or None.
        tau_m: constant motor torques [Nm] (n,) per variant where there is no controller.
        externals: external torques per variant (see ``simulate``'s ``external``).
        sensors: measurement models per variant (default: ideal).
        monitors: one sequence of monitors per variant (``EnergyResidual`` objects
            are updated together; any other monitor variant by variant).
        plant_step: integrator step [s].
        control_period: controller, monitor and logging period [s].
        num_threads: threads of Pinocchio's parallel ABA (default: :func:`default_threads`).
        progress: show a progress bar.
        metadata: recorded in the results (one mapping, or one per variant).

    Returns:
        One :class:`SimulationResult` per variant. Each ``wall_time`` is the
        batch's wall time divided by ``V`` (the batch's cost per variant).

    Raises:
        ParameterError: inconsistent rates or arguments.
        SimulationError: a variant's state became non-finite (the message names the variant and the time).
    """
    is_robot = lambda x: isinstance(x, ElasticRobot)  # noqa: E731
    is_state = lambda x: x is None or isinstance(x, State)  # noqa: E731
    is_single_callable = lambda x: x is None or callable(x) or hasattr(x, "bind")  # noqa: E731
    is_sensor = lambda x: x is None or isinstance(x, SensorModel)  # noqa: E731
    is_torque = lambda x: x is None or _is_numbers(x)  # noqa: E731
    is_external = lambda x: is_single_callable(x) or _is_numbers(x)  # noqa: E731
    is_meta = lambda x: x is None or isinstance(x, Mapping)  # noqa: E731

    V = _count(
        (robots, is_robot),
        (initial_states, is_state),
        (controllers, is_single_callable),
        (tau_m, is_torque),
        (externals, is_external),
        (sensors, is_sensor),
        (monitors, lambda x: False),
        (metadata, is_meta),
    )
    if monitors is not None and len(monitors) != V:
        raise ParameterError(
            "monitors", f"{len(monitors)} lists", f"must have one list of monitors per variant ({V})"
        )
    robots_v = _broadcast("robots", robots, V, is_robot)
    states_v = _broadcast("initial_states", initial_states, V, is_state)
    ctrl_v = _broadcast("controllers", controllers, V, is_single_callable)
    tau_v = _broadcast("tau_m", tau_m, V, is_torque)
    ext_v = _broadcast("externals", externals, V, is_external)
    sens_v = [s or IDEAL_SENSORS for s in _broadcast("sensors", sensors, V, is_sensor)]
    mon_v = [list(m) for m in monitors] if monitors is not None else [[] for _ in range(V)]
    meta_v = _broadcast("metadata", metadata, V, is_meta)

    substeps, periods = check_rates(plant_step, control_period, duration)
    if V == 1:  # a batch of one is one simulation
        from .simulation import simulate

        return [
            simulate(
                robots_v[0],
                duration,
                states_v[0],
                controller=ctrl_v[0],
                tau_m=tau_v[0],
                external=ext_v[0],
                sensors=sens_v[0],
                monitors=mon_v[0],
                plant_step=plant_step,
                control_period=control_period,
                progress=progress,
                metadata=meta_v[0],
            )
        ]
    n = robots_v[0].n
    constants = []
    for i in range(V):
        if ctrl_v[i] is not None and tau_v[i] is not None:
            raise ParameterError("tau_m", tau_v[i], "give either a controller or a constant tau_m, not both")
        c = np.zeros(n) if tau_v[i] is None else np.asarray(tau_v[i], dtype=float)
        if ctrl_v[i] is None and (c.shape != (n,) or not np.all(np.isfinite(c))):
            raise ParameterError("tau_m", tau_v[i], f"must be {n} finite torques [Nm]")
        constants.append(c)
        r = robots_v[i]
        s = states_v[i] or r.neutral_state()
        states_v[i] = r.state(s.q, s.dq, s.theta, s.dtheta)
    threads = default_threads(V) if num_threads is None else int(num_threads)
    plant = _BatchPlant(robots_v, float(plant_step), threads)
    external = _BatchExternal(ext_v, robots_v, threads)
    reader = _BatchSensors(sens_v, n)
    control = _BatchController(ctrl_v, constants, n)
    for obj in (*ctrl_v, *(m for ms in mon_v for m in ms)):
        reset = getattr(obj, "reset", None)
        if callable(reset):
            reset()

    # monitors: EnergyResidual by position in the lists, vectorised; the rest one by one
    energy_groups: list[tuple[int, _BatchEnergyResidual]] = []
    generic: list[tuple[int, int, Any]] = []
    slots = max((len(ms) for ms in mon_v), default=0)
    for j in range(slots):
        rows = [i for i in range(V) if j < len(mon_v[i]) and type(mon_v[i][j]) is EnergyResidual]
        rows = [i for i in rows if mon_v[i][j]._model == plant.model]
        if rows:
            group = _BatchEnergyResidual(rows, [mon_v[i][j] for i in rows])
            group.all_rows = len(rows) == V
            energy_groups.append((j, group))
        grouped = set(rows)
        generic += [(i, j, mon_v[i][j]) for i in range(V) if j < len(mon_v[i]) and i not in grouped]
    energy_groups_by_slot = dict(energy_groups)

    plant.set_states(states_v)
    h, tc = float(plant_step), float(control_period)
    N = periods + 1
    states = np.empty((V, 4, N, n))  # per variant: q, theta, dq, dtheta rows
    tau_m_log = np.empty((V, N, n))
    tau_J_log = np.empty((V, N, n))
    tau_ext_log = np.empty((V, N, n))
    energy_log = np.empty((V, N))
    sig_logs: dict[tuple[int, int], list[Any]] = {}
    group_logs = {j: np.empty((len(g.rows), N)) for j, g in energy_groups}
    for i, j, _ in generic:
        sig_logs[i, j] = []
    B = np.stack([r.motor_inertia for r in robots_v])
    K = np.stack([r.joint_stiffness for r in robots_v])
    energies = _Energies(plant.model, reader.exact_positions, threads)
    tau_prev = np.zeros((V, n))
    ext_now = np.zeros((V, n))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=periods, unit="ms" if abs(tc - 1e-3) < 1e-12 else "step", leave=False)
    q, dq, theta, dtheta = plant.q, plant.dq, plant.theta, plant.dtheta
    start = _time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            t_k = k * tc
            tau_J = plant.joint_torque()
            true = {"q": q, "dq": dq, "theta": theta, "dtheta": dtheta, "tau_J": tau_J}
            meas = reader.measure(t_k, true)
            energies.sample(true, meas)
            command = control(t_k, meas)
            for j, g in energy_groups:
                group_logs[j][:, k] = g.update(t_k, meas, tau_prev, energies)
            rows: dict[int, tuple[Measurement, np.ndarray]] = {}
            for i, j, mon in generic:  # one Measurement per variant and sample, as simulate passes one
                if i not in rows:
                    rows[i] = (_measurement_row(t_k, meas, i), tau_prev[i].copy())
                sig_logs[i, j].append(mon.update(t_k, *rows[i]))
            if external.any:
                external.at_sample(t_k, q, ext_now)
                tau_ext_log[:, k] = ext_now
            else:
                tau_ext_log[:, k] = 0.0
            states[:, 0, k], states[:, 1, k], states[:, 2, k], states[:, 3, k] = q, theta, dq, dtheta
            tau_m_log[:, k] = command
            tau_J_log[:, k] = tau_J
            d = theta - q
            energy_log[:, k] = (
                energies.true_kinetic
                + 0.5 * _rowdot(B * dtheta, dtheta)
                + energies.true_potential
                + 0.5 * _rowdot(K * d, d)
            )
            if k == periods:
                break
            plant.advance(command, substeps, external.period(t_k, t_k + tc) if external.any else None, t_k)
            x = plant.state
            if not math.isfinite(float(np.einsum("ij,ij->", x, x))) and not np.isfinite(x).all():
                bad = int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])
                raise divergence_error(t_k, tc, h, who=f"variant {bad}: ")
            tau_prev = command
            if bar is not None and k % 100 == 99:
                bar.update(100)
    wall = _time.perf_counter() - start
    if bar is not None:
        bar.update(periods - bar.n)
        bar.close()
    for _, g in energy_groups:
        g.finish()

    t = np.arange(N) * tc
    t.setflags(write=False)
    results = []
    for i, robot in enumerate(robots_v):
        log = {
            "q": states[i, 0],
            "theta": states[i, 1],
            "dq": states[i, 2],
            "dtheta": states[i, 3],
            "tau_m": tau_m_log[i],
            "tau_J": tau_J_log[i],
            "tau_ext": tau_ext_log[i],
        }
        energy = energy_log[i]
        for arr in (*log.values(), energy):
            arr.setflags(write=False)
        by_name: dict[str, list[np.ndarray]] = {}
        for j, mon in enumerate(mon_v[i]):
            if (i, j) in sig_logs:
                arr = np.asarray(sig_logs[i, j], dtype=float)
            else:
                g = energy_groups_by_slot[j]
                arr = group_logs[j][int(np.flatnonzero(g.rows == i)[0])].copy()
            by_name.setdefault(mon.name, []).append(arr)
        signals: dict[str, np.ndarray] = {}
        for name, arrs in by_name.items():
            # monitors sharing a name: simulate logs their rows one after the other, sample by sample
            arr = arrs[0] if len(arrs) == 1 else np.stack(arrs, axis=1).reshape(-1, *arrs[0].shape[1:])
            arr.setflags(write=False)
            signals[name] = arr
        results.append(
            SimulationResult(
                t=t,
                energy=energy,
                robot_name=robot.name,
                joint_names=robot.joint_names,
                plant_step=h,
                control_period=tc,
                wall_time=wall / V,
                signals=signals,
                metadata=dict(meta_v[i] or {}),
                **{name: log[name] for name in STATE_COLUMNS},
            )
        )
    return results


# ---------------------------------------------------------------- scenarios
class _Captured(Exception):
    """Raised by the capturing hook to stop ``run_scenario`` once it has built its simulation."""


def run_scenarios_batch(
    scenarios: Sequence[Any],
    robot: ElasticRobot | None = None,
    *,
    num_threads: int | None = None,
    progress: bool = False,
) -> list[Any]:
    """Run scenarios (names or :class:`~elasticjoint.experiments.Scenario` objects) in one batch.

    Returns the :class:`~elasticjoint.experiments.ScenarioRun` of each, as
    :func:`~elasticjoint.experiments.run_scenario` returns it (same set-up, same
    post-processing; the simulations run together through :func:`simulate_batch`).
    Scenarios with other durations or rates than the first run in batches of their own.
    """
    from .experiments import run_scenario

    items = list(scenarios)
    calls: list[dict[str, Any]] = []

    def capture(**kwargs: Any) -> SimulationResult:
        calls.append(kwargs)
        raise _Captured

    for position, item in enumerate(items):
        token = _SIMULATE_HOOK.set(capture)
        try:
            run_scenario(item, robot)
        except _Captured:
            pass
        finally:
            _SIMULATE_HOOK.reset(token)
        if len(calls) != position + 1:
            raise RuntimeError(f"run_scenario({item!r}) did not call simulate exactly once")
    results: list[SimulationResult | None] = [None] * len(calls)
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(calls):
        if c.get("integrator", "euler") != "euler":
            raise ParameterError("integrator", c["integrator"], "the batch steps semi-implicit Euler only")
        groups.setdefault((c["duration"], c["plant_step"], c["control_period"]), []).append(i)
    for (duration, h, tc), idx in groups.items():
        out = simulate_batch(
            [calls[i]["robot"] for i in idx],
            duration,
            [calls[i]["initial_state"] for i in idx],
            controllers=[calls[i]["controller"] for i in idx],
            tau_m=[calls[i]["tau_m"] for i in idx],
            externals=[calls[i]["external"] for i in idx],
            sensors=[calls[i]["sensors"] for i in idx],
            monitors=[list(calls[i]["monitors"]) for i in idx],
            plant_step=h,
            control_period=tc,
            num_threads=num_threads,
            progress=progress,
            metadata=[calls[i]["metadata"] for i in idx],
        )
        for i, res in zip(idx, out, strict=True):
            results[i] = res

    runs = []
    for item, res in zip(items, results, strict=True):
        served = []

        def replay(_res: SimulationResult = res, _served: list = served, **kwargs: Any) -> SimulationResult:
            if _served:  # a second simulation inside run_scenario: run it as usual
                token = _SIMULATE_HOOK.set(None)
                try:
                    from .simulation import simulate

                    return simulate(**kwargs)
                finally:
                    _SIMULATE_HOOK.reset(token)
            _served.append(True)
            return _res

        token = _SIMULATE_HOOK.set(replay)
        try:
            runs.append(run_scenario(item, robot))
        finally:
            _SIMULATE_HOOK.reset(token)
    return runs
