"""The simulation loop and its result.

``simulate`` steps the plant (:class:`~elasticjoint.simulation.integrator.SemiImplicitEuler`)
a whole number of plant steps per control period. At every control instant
``t_k = k T_c`` it reads the sensors, calls the controller (its torque is held
constant, zero-order hold, until ``t_{k+1}``), updates the monitors and logs
one row. Plant, sensors, controller, monitors and logging stay apart: a
monitor only ever sees a :class:`~elasticjoint.measurement.Measurement` and the
commanded torque, so the same object runs on a real robot's log.
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._checks import check_rates
from ..errors import ParameterError, SimulationError
from ..measurement import Measurement
from ..model.energy import total_energy
from ..model.robot import ElasticRobot, State
from ..monitors.base import Monitor
from ..monitors.stage import MonitorStage
from .control import ControlStage
from .integrator import make_integrator
from .point_forces import ContactTorques
from .protocols import BindableExternal, Controller, ExternalTorque
from .result import STATE_COLUMNS, LogWriter, SimulationResult, open_log
from .sensors import IDEAL_SENSORS, OriginalModelNoise, SensorModel, SensorReader

__all__ = [
    "simulate",
    "simulate_runs",
    "simulate_batch",
    "RunSpec",
    "SimulationResult",
    "STATE_COLUMNS",
]

#: The external torque a run takes: None, a constant (n,) torque [Nm], a callable, or an object to bind.
External = ExternalTorque | BindableExternal | ArrayLike | None


def divergence_error(t_k: float, control_period: float, plant_step: float, who: str = "") -> SimulationError:
    """The error for a state that became non-finite in the control period starting at ``t_k``."""
    end = t_k + control_period
    return SimulationError(
        f"{who}the state became non-finite during the control period ending at t = {end:.6g} s "
        f"(last finite sample at t = {t_k:.6g} s); the plant step {plant_step:g} s may be too large "
        "for the stiffness, or the torques too large",
        end,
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
    controller: Controller | None = None
    tau_m: ArrayLike | None = None
    external: External = None
    sensors: SensorModel | OriginalModelNoise | None = None
    monitors: Sequence[Monitor] = ()
    plant_step: float = 1e-4
    control_period: float = 1e-3
    metadata: Mapping[str, Any] | None = None
    integrator: str = "euler"
    log: str | Path | LogWriter | None = None
    log_chunk: int = 10000


def simulate(
    robot: ElasticRobot,
    duration: float,
    initial_state: State | None = None,
    *,
    controller: Controller | None = None,
    tau_m: ArrayLike | None = None,
    external: External = None,
    sensors: SensorModel | OriginalModelNoise | None = None,
    monitors: Sequence[Monitor] = (),
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
    progress: bool = False,
    metadata: Mapping[str, Any] | None = None,
    integrator: str = "euler",
    log: str | Path | LogWriter | None = None,
    log_chunk: int = 10000,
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
            callable ``(t, q) -> tau_ext`` evaluated at every plant step (called
            ``(t, q, dq)`` if it has the attribute ``uses_velocity = True``), or an
            object with ``bind(robot)`` returning such a callable (a contact schedule).
        sensors: the measurement model the controller and monitors see (default: ideal); an
            :class:`~elasticjoint.simulation.sensors.OriginalModelNoise` also puts its noise into the plant.
        monitors: objects with ``name`` and ``update(t, measurement, tau_m)``;
            their outputs are logged under their names.
        plant_step: integrator step [s] (default 1e-4).
        control_period: controller, monitor and logging period [s] (default 1e-3),
            a whole number of plant steps.
        progress: show a progress bar.
        metadata: recorded in the result.
        integrator: ``"euler"`` (semi-implicit Euler, the default), ``"symplectic"``
            (its momentum form: no energy drift with M(q)) or ``"verlet"``
            (Störmer-Verlet, second order); see :mod:`elasticjoint.simulation.integrator`.
        log: a ``.parquet`` file to stream the log to: only ``log_chunk`` samples
            are kept in memory, each full chunk is written as a row group, and the
            result reads the file back lazily (:func:`~elasticjoint.simulation.result.open_log`).
            For runs of any length (an hour at 1 kHz is 3.6 million samples).
        log_chunk: samples per written chunk (default 10000: 10 s at 1 kHz).

    Returns:
        A :class:`SimulationResult` with one row per control instant, ``t = 0 ... duration``.

    Raises:
        ParameterError: inconsistent rates or arguments.
        SimulationError: the state became non-finite (the message names the time).
    """
    spec = RunSpec(
        robot, duration, initial_state, controller, tau_m, external, sensors, tuple(monitors),
        plant_step, control_period, metadata, integrator, log, log_chunk,
    )
    return _simulate_lockstep([spec], progress=progress)[0]


def simulate_runs(
    specs: Sequence[RunSpec], *, progress: bool = False, num_threads: int | None = None
) -> list[SimulationResult]:
    """Simulate a list of :class:`RunSpec`; the results in the order of ``specs``.

    Specs with the same robot model, duration, plant step, control period and
    integrator run together as one batch (the loop of :func:`simulate` on
    arrays with a leading variant axis); each result equals what
    :func:`simulate` returns for that spec alone, up to round-off (Pinocchio's
    parallel ABA evaluates in another frame convention than its single ABA:
    about 1e-12 over a 30 s run).

    Args:
        specs: the runs.
        progress: show a progress bar per batch.
        num_threads: threads of Pinocchio's parallel algorithms (default 1: on an
            idle 2-core machine a second thread saves about a third of the ABA
            time of 64 variants; when the other core is busy its OpenMP
            barrier stalls the batch several times over).
    """
    specs = list(specs)
    for i, s in enumerate(specs):
        if not isinstance(s, RunSpec):
            raise ParameterError("specs", f"item {i}: {type(s).__name__}", "must be RunSpec objects")
    groups: dict[tuple, list[int]] = {}
    models: list[pin.Model] = []
    for i, s in enumerate(specs):
        m = next((j for j, mm in enumerate(models) if mm is s.robot.model or mm == s.robot.model), None)
        if m is None:
            models.append(s.robot.model)
            m = len(models) - 1
        key = (m, float(s.duration), float(s.plant_step), float(s.control_period), s.integrator)
        if s.log is not None:  # a streamed run runs alone
            key = (*key, "log", i)
        groups.setdefault(key, []).append(i)
    results: list[SimulationResult | None] = [None] * len(specs)
    for idx in groups.values():
        out = _simulate_lockstep([specs[i] for i in idx], progress=progress, threads=num_threads)
        for i, res in zip(idx, out, strict=True):
            results[i] = res
    return results  # type: ignore[return-value]


def simulate_batch(
    robots: ElasticRobot | Sequence[ElasticRobot],
    duration: float,
    initial_states: State | Sequence[State | None] | None = None,
    *,
    controllers: Controller | Sequence[Controller | None] | None = None,
    tau_m: ArrayLike | Sequence[ArrayLike | None] | None = None,
    externals: External | Sequence[External] = None,
    sensors: SensorModel | Sequence[SensorModel | None] | None = None,
    monitors: Sequence[Sequence[Monitor]] | None = None,
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
    num_threads: int | None = None,
    progress: bool = False,
    metadata: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
    integrator: str = "euler",
) -> list[SimulationResult]:
    """:func:`simulate` for ``V`` variants in lockstep, the arguments one per variant or one for all.

    Every argument is either one value for all variants or a sequence with one
    item per variant (``V`` is the length of the first such sequence; the
    robots must share one Pinocchio model, their motor layers may differ).
    Variant ``i`` gets what ``simulate(robots[i], duration, initial_states[i],
    controller=controllers[i], ...)`` returns, up to round-off (see
    :func:`simulate_runs`). Each ``wall_time`` is the batch's divided by ``V``.

    Raises:
        ParameterError: inconsistent rates or arguments, or per-variant lists of different lengths.
        SimulationError: a variant's state became non-finite (the message names the variant and the time).
    """
    is_robot = lambda x: isinstance(x, ElasticRobot)  # noqa: E731
    is_state = lambda x: x is None or isinstance(x, State)  # noqa: E731
    is_callable = lambda x: x is None or callable(x) or hasattr(x, "bind")  # noqa: E731
    is_sensor = lambda x: x is None or isinstance(x, (SensorModel, OriginalModelNoise))  # noqa: E731
    is_torque = lambda x: x is None or _is_numbers(x)  # noqa: E731
    is_external = lambda x: is_callable(x) or _is_numbers(x)  # noqa: E731
    is_meta = lambda x: x is None or isinstance(x, Mapping)  # noqa: E731
    candidates = (
        (robots, is_robot), (initial_states, is_state), (controllers, is_callable), (tau_m, is_torque),
        (externals, is_external), (sensors, is_sensor), (monitors, lambda x: x is None), (metadata, is_meta),
    )
    V = next((len(v) for v, single in candidates if v is not None and not single(v)), 1)
    names = ("robots", "initial_states", "controllers", "tau_m", "externals", "sensors", "monitors", "metadata")
    per_variant = []
    for name, (value, single) in zip(names, candidates, strict=True):
        if name == "monitors":
            items = [[] for _ in range(V)] if value is None else [list(m) for m in value]
        else:
            items = [value] * V if single(value) else list(value)
        if len(items) != V:
            raise ParameterError(name, f"{len(items)} items", f"must have one item per variant ({V})")
        per_variant.append(items)
    specs = [
        RunSpec(r, duration, s, c, tm, e, se, tuple(m), plant_step, control_period, md, integrator)
        for r, s, c, tm, e, se, m, md in zip(*per_variant, strict=True)
    ]
    check_rates(plant_step, control_period, duration)
    model = specs[0].robot.model
    for i, s in enumerate(specs):
        if s.robot.model is not model and s.robot.model != model:
            raise ParameterError(
                "robots", i, "every variant must share one Pinocchio model (kinematics, inertias, gravity)"
            )
    return _simulate_lockstep(specs, progress=progress, threads=num_threads)


def _is_numbers(x: Any) -> bool:
    """A 1-D array or sequence of numbers (one torque vector), not one item per variant."""
    if isinstance(x, np.ndarray):
        return x.ndim == 1
    return isinstance(x, (list, tuple)) and all(isinstance(v, (int, float, np.number)) for v in x)


def _torque_range_warnings(robot: ElasticRobot, tau_m: np.ndarray) -> list[str]:
    """Warnings for motor torques far outside the robot's range (its URDF effort limits), e.g. an unstable
    controller: the run is not what a real robot would do."""
    effort = np.asarray(robot.model.effortLimit, dtype=float)
    if effort.shape != (robot.n,) or not np.any(np.isfinite(effort) & (effort > 0)):
        return []
    peak = np.abs(tau_m).max(axis=0) if tau_m.size else np.zeros(robot.n)
    over = [j for j in range(robot.n) if np.isfinite(effort[j]) and effort[j] > 0 and peak[j] > 2.0 * effort[j]]
    if not over:
        return []
    worst = max(over, key=lambda j: peak[j] / effort[j])
    return [
        f"the motor torque reached {peak[worst]:.4g} Nm on joint {robot.joint_names[worst]!r}, "
        f"{peak[worst] / effort[worst]:.3g} times its effort limit {effort[worst]:g} Nm "
        f"(joints over twice their limit: {', '.join(robot.joint_names[j] for j in over)}); "
        "an unstable controller or a torque the motors cannot give"
    ]


def _check_spec(spec: RunSpec, variant: int | None) -> None:
    """What can be checked before any simulation work: monitor names, the controller's reach.

    Raises:
        ParameterError: two monitors share a name (their signals would be one log column), a
            monitor has no ``name`` or ``update``, or the controller's trajectory ends before the run.
    """
    who = "" if variant is None else f"variant {variant}: "
    names: dict[str, int] = {}
    for j, m in enumerate(spec.monitors):
        name = getattr(m, "name", None)
        if not isinstance(name, str) or not name or not callable(getattr(m, "update", None)):
            raise ParameterError("monitors", m, f"{who}a monitor needs a name (str) and update(t, measurement, tau_m)")
        if name in names:
            raise ParameterError(
                "monitors", name,
                f"{who}monitors {names[name]} and {j} are both called {name!r}: their signals would share one log "
                "column; give each its own name=",
            )
        names[name] = j
    t_end = getattr(spec.controller, "t_end", None)
    if isinstance(t_end, (int, float)) and t_end + 1e-9 < float(spec.duration):
        raise ParameterError(
            "duration", spec.duration, f"{who}the controller's trajectory ends at t = {t_end:g} s, before the run does"
        )


def _simulate_lockstep(
    specs: Sequence[RunSpec], *, progress: bool = False, threads: int | None = None
) -> list[SimulationResult]:
    """The loop: ``V`` specs sharing model, duration, rates and integrator, stepped together.

    A spec with a ``log`` file (one run alone) keeps only ``log_chunk`` samples in memory: each
    full chunk is written to the file, and the result reads the file back lazily.
    """
    first = specs[0]
    V = len(specs)
    substeps, periods = check_rates(first.plant_step, first.control_period, first.duration)
    robots = [s.robot for s in specs]
    n = first.robot.n
    constants, states = [], []
    for v, s in enumerate(specs):
        _check_spec(s, v if V > 1 else None)
    if V > 1 and any(s.log is not None for s in specs):
        raise ParameterError("log", [s.log for s in specs if s.log is not None][0], "a streamed run runs alone, not in a batch")
    for s in specs:
        if s.controller is not None and s.tau_m is not None:
            raise ParameterError("tau_m", s.tau_m, "give either a controller or a constant tau_m, not both")
        c = np.zeros(n) if s.tau_m is None else np.asarray(s.tau_m, dtype=float)
        if s.controller is None and (c.shape != (n,) or not np.all(np.isfinite(c))):
            raise ParameterError("tau_m", s.tau_m, f"must be {n} finite torques [Nm]")
        constants.append(c)
        x0 = s.initial_state or s.robot.neutral_state()
        states.append(s.robot.state(x0.q, x0.dq, x0.theta, x0.dtheta))
    writer = None
    if first.log is not None:
        chunk = first.log_chunk
        if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
            raise ParameterError("log_chunk", chunk, "must be a whole number of samples >= 1")
        writer = first.log if isinstance(first.log, LogWriter) else LogWriter(first.log)
    if threads is None:
        threads = 1  # a second OpenMP thread pays only on an idle machine; on a shared one it stalls
    integ = make_integrator(first.integrator, robots[0] if V == 1 else robots, first.plant_step, threads=threads)
    contacts = ContactTorques([s.external for s in specs], robots, threads)
    reader = SensorReader([s.sensors or IDEAL_SENSORS for s in specs])
    control = ControlStage([s.controller for s in specs], constants, n)
    control.reset()
    h, tc = float(first.plant_step), float(first.control_period)
    N = periods + 1
    C = N if writer is None else min(N, int(first.log_chunk))  # rows kept in memory
    monitors = MonitorStage([s.monitors for s in specs], C)
    integ.set_state(states[0] if V == 1 else states)

    shape = (C,) if V == 1 else (C, V)
    state_log = np.empty((*shape, 4 * n))  # rows [q, theta, dq, dtheta]: the integrator's buffer
    tau_m_log = np.empty((*shape, n))
    tau_J_log = np.empty((*shape, n))
    tau_ext_log = np.zeros((*shape, n))
    tau_prev = np.zeros(n) if V == 1 else np.zeros((V, n))
    peak_tau = np.zeros((V, n))  # the largest |tau_m| per joint, over every chunk
    # motor torque saturation (ElasticRobot.torque_limit): applied before the plant, seen by the monitors
    limits = [r.torque_limit for r in robots]
    limit = None
    saturated_log = None
    if any(lim is not None for lim in limits):
        stacked = np.stack([np.full(n, np.inf) if lim is None else lim for lim in limits])
        limit = stacked[0] if V == 1 else stacked
        saturated_log = np.zeros((*shape, n), dtype=np.int8)  # 1 where a joint's torque was clipped
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=periods, unit="ms" if abs(tc - 1e-3) < 1e-12 else "step", leave=False)
    q, dq, theta, dtheta, buffer = integ.q, integ.dq, integ.theta, integ.dtheta, integ.buffer
    advance, joint_torque, measure, command_at = integ.advance, integ.joint_torque, reader.measure, control.command
    ideal = reader.ideal
    # noise inside the plant (OriginalModelNoise): the elastic torque's factor, held over whole periods
    plant_scale = reader.plant_scale if reader.injects_into_plant else None
    if plant_scale is not None:
        for s in specs:
            hold = getattr(s.sensors, "hold", None)
            if hold is not None and abs(hold / tc - round(hold / tc)) > 1e-9 * max(1.0, hold / tc):
                raise ParameterError("sensors.hold", hold, f"must be a whole number of control periods ({tc!r} s)")
    logs = (state_log, tau_m_log, tau_J_log, tau_ext_log, saturated_log)
    k0 = 0  # the sample of the buffers' first row
    start = _time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            t_k = k * tc
            i = k - k0
            if plant_scale is not None:
                integ.set_elastic_scale(plant_scale(t_k))
            tau_J = joint_torque()
            if ideal:
                meas = Measurement(t_k, q.copy(), dq.copy(), theta.copy(), dtheta.copy(), tau_J.copy())
            else:
                meas = measure(t_k, q, dq, theta, dtheta, tau_J)
            command = command_at(t_k, meas)
            if limit is not None:
                clipped = np.clip(command, -limit, limit)
                saturated_log[i] = clipped != command
                command = clipped
            monitors.update(i, t_k, meas, tau_prev)
            if contacts.any:
                ext = contacts.at_sample(t_k, q, dq)
                tau_ext_log[i] = 0.0 if ext is None else ext
            state_log[i] = buffer
            tau_m_log[i] = command
            tau_J_log[i] = tau_J
            if writer is not None and (i == C - 1 or k == periods):
                peak_tau = np.maximum(peak_tau, np.abs(tau_m_log[: i + 1]).max(axis=0).reshape(V, n))
                chunk = _assemble(specs, robots, logs, monitors, limits, k0, i + 1, tc, h, 0.0, warn=False)[0]
                writer.write(chunk)
                k0 = k + 1
            if k == periods:
                break
            advance(command, substeps, contacts.period(t_k, t_k + tc), t_k)
            if not math.isfinite(float(np.dot(buffer.ravel(), buffer.ravel()))) and not np.isfinite(buffer).all():
                bad = 0 if V == 1 else int(np.flatnonzero(~np.isfinite(buffer).all(axis=1))[0])
                raise divergence_error(t_k, tc, h, who="" if V == 1 else f"variant {bad}: ")
            tau_prev = command
            if bar is not None and k % 100 == 99:
                bar.update(100)
    monitors.finish()
    if writer is None:
        out = _assemble(specs, robots, logs, monitors, limits, 0, N, tc, h, _time.perf_counter() - start)
    else:
        wall = _time.perf_counter() - start
        notes = _torque_range_warnings(robots[0], peak_tau)
        for note in notes:
            warnings.warn(f"{robots[0].name}: {note}", RuntimeWarning, stacklevel=3)
        path = writer.close(wall, {"warnings": notes} if notes else None)
        out = [open_log(path)]
    if bar is not None:
        bar.update(periods - bar.n)
        bar.close()
    return out


def _assemble(
    specs: Sequence[RunSpec],
    robots: Sequence[ElasticRobot],
    logs: tuple[np.ndarray, ...],
    monitors: MonitorStage,
    limits: Sequence[np.ndarray | None],
    k0: int,
    rows: int,
    tc: float,
    h: float,
    wall: float,
    *,
    warn: bool = True,
) -> list[SimulationResult]:
    """One result per variant from the first ``rows`` rows of the loop's buffers (samples ``k0 ..``)."""
    V, n = len(specs), robots[0].n
    state_log, tau_m_log, tau_J_log, tau_ext_log, saturated_log = logs
    take = (lambda a: a[:rows]) if V == 1 else None
    data = robots[0].model.createData()
    t = (np.arange(rows) + k0) * tc
    t.setflags(write=False)
    out = []
    for v, robot in enumerate(robots):
        pick = take or (lambda a, v=v: np.ascontiguousarray(a[:rows, v]))
        xs, tm, tj, te = pick(state_log), pick(tau_m_log), pick(tau_J_log), pick(tau_ext_log)
        log = {
            "q": xs[:, :n], "theta": xs[:, n : 2 * n], "dq": xs[:, 2 * n : 3 * n], "dtheta": xs[:, 3 * n :],
            "tau_m": tm, "tau_J": tj, "tau_ext": te,
        }
        log = {name: np.array(arr) if k0 or rows < len(state_log) else np.ascontiguousarray(arr) for name, arr in log.items()}
        energy = total_energy(
            robot.model, data, robot.motor_inertia, robot.joint_stiffness, log["q"], log["dq"], log["theta"], log["dtheta"]
        )
        for arr in (*log.values(), energy):
            arr.setflags(write=False)
        notes = _torque_range_warnings(robot, log["tau_m"]) if warn else []
        for note in notes:
            warnings.warn(f"{robot.name}: {note}", RuntimeWarning, stacklevel=4)
        columns: dict[str, np.ndarray] = {}
        if saturated_log is not None and limits[v] is not None:
            # which joints the saturation clipped at each sample (saturated_1..n): the log says where it acted
            columns["saturated"] = np.array(pick(saturated_log))
        out.append(
            SimulationResult(
                t=t,
                energy=energy,
                robot_name=robot.name,
                joint_names=robot.joint_names,
                plant_step=h,
                control_period=tc,
                wall_time=wall / V,
                signals=monitors.take(v, rows),
                columns=columns,
                metadata={**dict(specs[v].metadata or {}), **({"warnings": notes} if notes else {})},
                **log,
            )
        )
    return out
