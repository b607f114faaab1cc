"""The simulation loop and its result.

``simulate`` steps the plant (:class:`~elasticjoint.integrator.SemiImplicitEuler`)
a whole number of plant steps per control period. At every control instant
``t_k = k T_c`` it reads the sensors, calls the controller (its torque is held
constant, zero-order hold, until ``t_{k+1}``), updates the monitors and logs
one row. Plant, sensors, controller, monitors and logging stay apart: a
monitor only ever sees a :class:`~elasticjoint.sensors.Measurement` and the
commanded torque, so the same object runs on a real robot's log.
"""

from __future__ import annotations

import contextvars
import math
import re
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from .contacts import BoundSchedule
from .errors import ParameterError, SimulationError
from .integrator import make_integrator
from .robot import ElasticRobot, State
from .result import STATE_COLUMNS, SimulationResult, _csv_text, _rowdot  # noqa: F401
from .sensors import IDEAL_SENSORS, Measurement, SensorModel

_ndarray = np.ndarray
_FLOAT = np.dtype(float)

__all__ = ["simulate", "simulate_runs", "RunSpec", "SimulationResult", "Monitor", "check_rates", "STATE_COLUMNS"]

ArrayLike = Any
Controller = Callable[[float, Measurement], ArrayLike]
ExternalTorque = Callable[[float, np.ndarray], np.ndarray | None]

#: When set, ``simulate`` hands its arguments to this function instead of
#: simulating (see :mod:`elasticjoint.batch`, which runs many calls in lockstep).
_SIMULATE_HOOK: contextvars.ContextVar[Callable[..., SimulationResult] | None] = contextvars.ContextVar(
    "elasticjoint_simulate_hook", default=None
)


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


def divergence_error(t_k: float, control_period: float, plant_step: float, who: str = "") -> SimulationError:
    """The error for a state that became non-finite in the control period starting at ``t_k``."""
    end = t_k + control_period
    return SimulationError(
        f"{who}the state became non-finite during the control period ending at t = {end:.6g} s "
        f"(last finite sample at t = {t_k:.6g} s); the plant step {plant_step:g} s may be too large "
        "for the stiffness, or the torques too large",
        end,
    )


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


def _resolve_external(external: Any, robot: ElasticRobot) -> tuple[ExternalTorque | None, Any]:
    """Return (callable (t, q) -> tau_ext or None, activity test or None)."""
    if external is None:
        return None, None
    if hasattr(external, "bind"):
        external = external.bind(robot)
    active = getattr(external, "active_between", None)
    if callable(external):
        return external, active
    const = np.asarray(external, dtype=float)
    if const.shape != (robot.n,) or not np.all(np.isfinite(const)):
        raise ParameterError("external", external, f"must be a callable or {robot.n} finite torques [Nm]")
    return (lambda t, q: const), None


def _as_torque(value: Any, n: int, what: str, t: float) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise SimulationError(f"{what} returned shape {arr.shape}, expected ({n},): {value!r}", t)
    # one dot product is finite exactly when every entry is (or it overflowed: check again)
    if not math.isfinite(arr.dot(arr)) and not np.all(np.isfinite(arr)):
        raise SimulationError(f"{what} returned a non-finite torque {arr!r}", t)
    return arr


class PointForceTorque:
    """The joint torque of a contact schedule, ``sum_i J_i(q)^T F_i(t)`` (eq. 19), for the plant loop.

    The same numbers as :class:`~elasticjoint.contacts.BoundSchedule` (the same
    contact frames on a copy of the model, the same operations), arranged so
    that a plant step pays only for the contacts that can act:
    :meth:`for_period` returns, for a control period, a function of ``(t, q)``
    over just those contacts, or None when none can act.

    Args:
        schedule: a :class:`~elasticjoint.contacts.ContactSchedule` (or a bound one).
        robot: the robot the contacts act on.
    """

    def __init__(self, schedule: Any, robot: ElasticRobot) -> None:
        contacts = tuple(getattr(schedule, "schedule", schedule))
        model = robot.model.copy()
        items = []
        for i, c in enumerate(contacts):
            link_id = robot.frame_id(c.link)
            link = model.frames[link_id]
            placement = link.placement * pin.SE3(np.eye(3), np.asarray(c.offset))
            frame = pin.Frame(
                f"contact_{i}_{c.label or c.link}",
                link.parentJoint,
                link_id,
                placement,
                pin.FrameType.OP_FRAME,
            )
            fid = model.addFrame(frame, False)
            items.append((c.start, c.end, c.profile == "ramp", np.asarray(c.force), fid))
        self.contacts = contacts
        self.model = model
        self.data = model.createData()
        self.items = tuple(items)
        self.zeros = np.zeros(robot.n)
        self.zeros.setflags(write=False)
        self._functions: dict[tuple[int, ...], ExternalTorque] = {}

    def active_between(self, t0: float, t1: float) -> bool:
        """True if some contact acts at some time in ``[t0, t1)`` (or at ``t0`` when equal)."""
        if t1 <= t0:
            return any(start < t0 < end for start, end, *_ in self.items)
        return any(start < t1 and end > t0 for start, end, *_ in self.items)

    def __call__(self, t: float, q: np.ndarray) -> np.ndarray:
        """External joint torque [Nm] at time ``t`` and link position ``q``."""
        return self._function(tuple(range(len(self.items))))(t, q)

    def for_period(self, t0: float, t1: float) -> ExternalTorque | None:
        """``(t, q) -> tau_ext`` over the contacts acting somewhere in ``[t0, t1)``, or None."""
        key = tuple(i for i, it in enumerate(self.items) if it[0] < t1 and it[1] > t0)
        return self._function(key) if key else None

    def periods(self, times: np.ndarray, period: float) -> list[ExternalTorque | None]:
        """:meth:`for_period` for every period ``[t_k, t_k + period)`` of the sample times."""
        times = np.asarray(times, dtype=float)
        if not self.items:
            return [None] * times.size
        acting = np.stack([(start < times + period) & (end > times) for start, end, *_ in self.items], axis=1)
        out: list[ExternalTorque | None] = []
        for row in acting.tolist():
            key = tuple(i for i, on in enumerate(row) if on)
            out.append(self._function(key) if key else None)
        return out

    def _function(self, key: tuple[int, ...]) -> ExternalTorque:
        fn = self._functions.get(key)
        if fn is None:
            fn = self._functions[key] = self._make(tuple(self.items[i] for i in key))
        return fn

    def _make(self, items: tuple) -> ExternalTorque:
        model, data, zeros = self.model, self.data, self.zeros
        jacobian, frame = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        if len(items) == 1:
            start, end, ramp, force, fid = items[0]
            if not ramp:

                def constant(t: float, q: np.ndarray) -> np.ndarray:
                    if start < t < end:
                        return force.dot(jacobian(model, data, q, fid, frame)[:3])
                    return zeros

                return constant
            span = end - start

            def ramped(t: float, q: np.ndarray) -> np.ndarray:
                if start < t < end:
                    return (force * ((t - start) / span)).dot(jacobian(model, data, q, fid, frame)[:3])
                return zeros

            return ramped

        def several(t: float, q: np.ndarray) -> np.ndarray:
            tau = None
            for start, end, ramp, force, fid in items:
                if start < t < end:
                    J = jacobian(model, data, q, fid, frame)
                    f = force * ((t - start) / (end - start)) if ramp else force
                    term = f.dot(J[:3])
                    tau = term if tau is None else tau + term
            return zeros if tau is None else tau

        return several


def simulate(
    robot: ElasticRobot,
    duration: float,
    initial_state: State | None = None,
    *,
    controller: Controller | None = None,
    tau_m: ArrayLike | None = None,
    external: Any = None,
    sensors: SensorModel | None = None,
    monitors: Sequence[Monitor] = (),
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
    progress: bool = False,
    metadata: Mapping[str, Any] | None = None,
    integrator: str = "euler",
) -> SimulationResult:
    """Simulate an elastic-joint robot for ``duration`` seconds.

    Args:
        robot: the robot.
        duration: simulated time [s], a whole number of control periods.
        initial_state: the state at t = 0 (default: all zero).
        controller: ``controller(t, measurement) -> tau_m`` called at the control
            rate (an object with ``reset()`` is reset first). Excludes ``tau_m``.
        tau_m: a constant motor torque [Nm] (default: zero) when there is no controller.
        external: external joint torque: None, a constant (n,) array [Nm], a
            callable ``(t, q) -> tau_ext`` evaluated at every plant step, or an
            object with ``bind(robot)`` returning such a callable (a contact schedule).
        sensors: the measurement model the controller and monitors see (default: ideal).
        monitors: objects with ``name`` and ``update(t, measurement, tau_m)``;
            their outputs are logged under their names.
        plant_step: integrator step [s] (default 1e-4).
        control_period: controller, monitor and logging period [s] (default 1e-3),
            a whole number of plant steps.
        progress: show a progress bar.
        metadata: recorded in the result.
        integrator: ``"euler"`` (semi-implicit Euler, the default), ``"symplectic"``
            (its momentum form: no energy drift with M(q)) or ``"verlet"``
            (Störmer-Verlet, second order); see :mod:`elasticjoint.integrator`.

    Returns:
        A :class:`SimulationResult` with one row per control instant, ``t = 0 ... duration``.

    Raises:
        ParameterError: inconsistent rates or arguments.
        SimulationError: the state became non-finite (the message names the time).
    """
    hook = _SIMULATE_HOOK.get()
    if hook is not None:
        return hook(
            robot=robot,
            duration=duration,
            initial_state=initial_state,
            controller=controller,
            tau_m=tau_m,
            external=external,
            sensors=sensors,
            monitors=monitors,
            plant_step=plant_step,
            control_period=control_period,
            progress=progress,
            metadata=metadata,
            integrator=integrator,
        )
    substeps, periods = check_rates(plant_step, control_period, duration)
    if controller is not None and tau_m is not None:
        raise ParameterError("tau_m", tau_m, "give either a controller or a constant tau_m, not both")
    n = robot.n
    if initial_state is None:
        initial_state = robot.neutral_state()
    initial_state = robot.state(initial_state.q, initial_state.dq, initial_state.theta, initial_state.dtheta)
    constant_tau = np.zeros(n) if tau_m is None else np.asarray(tau_m, dtype=float)
    if controller is None and (constant_tau.shape != (n,) or not np.all(np.isfinite(constant_tau))):
        raise ParameterError("tau_m", tau_m, f"must be {n} finite torques [Nm]")
    ext_fn, ext_active = _resolve_external(external, robot)
    contact_torque = PointForceTorque(ext_fn.schedule, robot) if isinstance(ext_fn, BoundSchedule) else None
    integ = make_integrator(integrator, robot, plant_step)
    sensor_model = sensors or IDEAL_SENSORS
    # noise-free sensors with measured velocities: the measurement is the true state (SensorModel.is_ideal)
    ideal = type(sensor_model) is SensorModel and sensor_model.is_ideal
    reader = sensor_model.reader()
    for obj in (controller, *monitors):
        reset = getattr(obj, "reset", None)
        if callable(reset):
            reset()

    integ.set_state(initial_state)
    h, tc = float(plant_step), float(control_period)
    N = periods + 1
    if contact_torque is not None:
        contact_periods = contact_torque.periods(np.arange(N) * tc, tc)
    states = np.empty((N, 4 * n))  # rows [q, theta, dq, dtheta]: the integrator's buffer
    tau_m_log = np.empty((N, n))
    tau_J_log = np.empty((N, n))
    tau_ext_log = np.zeros((N, n))
    signal_rows: dict[str, list[Any]] = {m.name: [] for m in monitors}
    updates = [(m.update, signal_rows[m.name].append) for m in monitors]
    tau_prev = np.zeros(n)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=periods, unit="ms" if abs(tc - 1e-3) < 1e-12 else "step", leave=False)

    model, data = robot.model, robot.model.createData()
    kinetic, potential = pin.computeKineticEnergy, pin.computePotentialEnergy
    B, K = robot.motor_inertia, robot.joint_stiffness
    q, dq, theta, dtheta = integ.q, integ.dq, integ.theta, integ.dtheta
    buffer, advance, joint_torque, measure = integ.buffer, integ.advance, integ.joint_torque, reader.measure
    shape = (n,)
    start = _time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            t_k = k * tc
            tau_J = joint_torque()
            if ideal:
                meas = Measurement(t_k, q.copy(), dq.copy(), theta.copy(), dtheta.copy(), tau_J.copy())
            else:
                meas = measure(t_k, q, dq, theta, dtheta, tau_J)
            if controller is not None:
                command = controller(t_k, meas)
                # a float array of the right shape, finite: as _as_torque would return it
                if (
                    type(command) is not _ndarray
                    or command.dtype is not _FLOAT
                    or command.shape != shape
                    or not math.isfinite(command.dot(command))
                ):
                    command = _as_torque(command, n, "the controller", t_k)
            else:
                command = constant_tau
            for update, append in updates:
                append(update(t_k, meas, tau_prev))
            if contact_torque is not None:
                contact = contact_periods[k]
                if contact is not None:  # zero unless a contact acts at t_k itself
                    tau_ext_log[k] = contact(t_k, q)
            elif ext_fn is not None and (ext_active is None or ext_active(t_k, t_k)):
                tau_ext_log[k] = ext_fn(t_k, q)
            states[k] = buffer
            tau_m_log[k] = command
            tau_J_log[k] = tau_J
            if k == periods:
                break
            if contact_torque is not None:
                advance(command, substeps, contact_periods[k], t_k)
            elif ext_fn is None or (ext_active is not None and not ext_active(t_k, t_k + tc)):
                advance(command, substeps)
            else:
                advance(command, substeps, ext_fn, t_k)
            if not math.isfinite(buffer.dot(buffer)) and not np.isfinite(buffer).all():
                raise divergence_error(t_k, tc, h)
            tau_prev = command
            if bar is not None and k % 100 == 99:
                bar.update(100)
    log = {
        "q": states[:, :n],
        "theta": states[:, n : 2 * n],
        "dq": states[:, 2 * n : 3 * n],
        "dtheta": states[:, 3 * n :],
        "tau_m": tau_m_log,
        "tau_J": tau_J_log,
        "tau_ext": tau_ext_log,
    }
    log = {name: np.ascontiguousarray(arr) for name, arr in log.items()}
    # the total energy E_J (eq. 8) of every sample, with ElasticRobot.total_energy's operations:
    # Pinocchio's kinetic and potential energy per sample, 0.5 x^T D x as row-wise dot products
    Q, DQ, TH, DTH = log["q"], log["dq"], log["theta"], log["dtheta"]
    D = TH - Q
    energy = (
        np.array([kinetic(model, data, a, b) for a, b in zip(Q, DQ, strict=True)])
        + 0.5 * _rowdot(B * DTH, DTH)
        + np.array([potential(model, data, a) for a in Q])
        + 0.5 * _rowdot(K * D, D)
    )
    wall = _time.perf_counter() - start
    if bar is not None:
        bar.update(periods - bar.n)
        bar.close()

    for arr in (*log.values(), energy):
        arr.setflags(write=False)
    signals = {}
    for name, rows in signal_rows.items():
        arr = np.asarray(rows, dtype=float)
        arr.setflags(write=False)
        signals[name] = arr
    t = np.arange(N) * tc
    t.setflags(write=False)
    return SimulationResult(
        t=t,
        energy=energy,
        robot_name=robot.name,
        joint_names=robot.joint_names,
        plant_step=h,
        control_period=tc,
        wall_time=wall,
        signals=signals,
        metadata=dict(metadata or {}),
        **{name: log[name] for name in STATE_COLUMNS},
    )


@dataclass(frozen=True)
class RunSpec:
    """One simulation as data: the arguments of :func:`simulate`.

    A list of specs goes to :func:`simulate_runs`, which steps together the
    specs that can share a batch (the same Pinocchio model, duration, rates
    and integrator).
    """

    robot: ElasticRobot
    duration: float
    initial_state: State | None = None
    controller: Any = None
    tau_m: Any = None
    external: Any = None
    sensors: SensorModel | None = None
    monitors: Sequence[Any] = ()
    plant_step: float = 1e-4
    control_period: float = 1e-3
    metadata: Mapping[str, Any] | None = None
    integrator: str = "euler"

    def kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`simulate` after ``robot`` and ``duration``."""
        return {
            "controller": self.controller,
            "tau_m": self.tau_m,
            "external": self.external,
            "sensors": self.sensors,
            "monitors": self.monitors,
            "plant_step": self.plant_step,
            "control_period": self.control_period,
            "metadata": self.metadata,
            "integrator": self.integrator,
        }


def simulate_runs(specs: Sequence[RunSpec], *, progress: bool = False) -> list[SimulationResult]:
    """Simulate a list of :class:`RunSpec`; the results in the order of ``specs``.

    Specs with the same robot model, duration, plant step, control period and
    integrator run together as one batch; each result equals what
    :func:`simulate` returns for that spec alone, up to round-off.
    """
    from .batch import simulate_batch

    specs = list(specs)
    for i, s in enumerate(specs):
        if not isinstance(s, RunSpec):
            raise ParameterError("specs", f"item {i}: {type(s).__name__}", "must be RunSpec objects")
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(specs):
        key = (id(s.robot.model), float(s.duration), float(s.plant_step), float(s.control_period), s.integrator)
        groups.setdefault(key, []).append(i)
    results: list[SimulationResult | None] = [None] * len(specs)
    for (_, duration, h, tc, integrator), idx in groups.items():
        if len(idx) == 1 or integrator != "euler":
            for i in idx:
                s = specs[i]
                results[i] = simulate(s.robot, s.duration, s.initial_state, progress=progress, **s.kwargs())
            continue
        group = [specs[i] for i in idx]
        out = simulate_batch(
            [s.robot for s in group],
            duration,
            [s.initial_state for s in group],
            controllers=[s.controller for s in group],
            tau_m=[s.tau_m for s in group],
            externals=[s.external for s in group],
            sensors=[s.sensors for s in group],
            monitors=[list(s.monitors) for s in group],
            plant_step=h,
            control_period=tc,
            progress=progress,
            metadata=[s.metadata for s in group],
        )
        for i, res in zip(idx, out, strict=True):
            results[i] = res
    return results  # type: ignore[return-value]
