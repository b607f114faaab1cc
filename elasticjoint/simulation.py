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

import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ParameterError, SimulationError
from .integrator import SemiImplicitEuler
from .robot import ElasticRobot, State
from .sensors import IDEAL_SENSORS, Measurement, SensorModel

__all__ = ["simulate", "SimulationResult", "Monitor", "check_rates", "STATE_COLUMNS"]

ArrayLike = Any
Controller = Callable[[float, Measurement], ArrayLike]
ExternalTorque = Callable[[float, np.ndarray], np.ndarray | None]

#: The per-joint column groups of every log, in order.
STATE_COLUMNS = ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext")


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


@dataclass
class SimulationResult:
    """A run: time-stamped arrays sampled at the control rate, and how they were made.

    Attributes:
        t: sample times [s] (N,).
        q, dq, theta, dtheta: true state (N, n) [rad], [rad/s].
        tau_m: motor torque commanded at each sample, applied until the next [Nm] (N, n).
        tau_J: true elastic joint torque [Nm] (N, n).
        tau_ext: external joint torque at each sample [Nm] (N, n).
        energy: true total energy ``E_J`` (eq. 8) [J] (N,).
        signals: monitor outputs by name, (N,) or (N, k).
        columns: further logged columns by name, (N,) or (N, k).
        robot_name, joint_names: the robot.
        plant_step, control_period: the rates [s].
        wall_time: seconds the loop took.
        metadata: how the run was produced (scenario, parameters).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tau_m: np.ndarray
    tau_J: np.ndarray
    tau_ext: np.ndarray
    energy: np.ndarray
    robot_name: str
    joint_names: tuple[str, ...]
    plant_step: float
    control_period: float
    wall_time: float = 0.0
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        span = float(self.t[-1] - self.t[0]) if self.t.size else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")

    def column_arrays(self) -> dict[str, np.ndarray]:
        """Every log column as a 1-D array, in CSV order."""
        out: dict[str, np.ndarray] = {"t": self.t}
        for group in STATE_COLUMNS:
            arr = getattr(self, group)
            for i in range(self.n):
                out[f"{group}_{i + 1}"] = arr[:, i]
        out["energy"] = self.energy
        for mapping in (self.signals, self.columns):
            for name, arr in mapping.items():
                arr = np.asarray(arr)
                if arr.ndim == 1:
                    out[name] = arr
                else:
                    for i in range(arr.shape[1]):
                        out[f"{name}_{i + 1}"] = arr[:, i]
        return out

    def to_dataframe(self) -> Any:
        """The log as a pandas DataFrame, one row per sample."""
        import pandas as pd

        return pd.DataFrame(self.column_arrays())

    def to_csv(self, path: str | Path) -> Path:
        """Write the log as CSV (columns ``t, q_1..q_n, ..., energy, <signals>``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.to_dataframe().to_csv(path, index=False, float_format="%.10g")
        return path

    def to_npz(self, path: str | Path) -> Path:
        """Write the log's columns and metadata as a compressed NPZ file."""
        import json

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "robot_name": self.robot_name,
            "joint_names": list(self.joint_names),
            "plant_step": self.plant_step,
            "control_period": self.control_period,
            "wall_time": self.wall_time,
            "metadata": self.metadata,
        }
        np.savez_compressed(path, **self.column_arrays(), __meta__=np.array(json.dumps(meta, default=str)))
        return path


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
    if not np.all(np.isfinite(arr)):
        raise SimulationError(f"{what} returned a non-finite torque {arr!r}", t)
    return arr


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

    Returns:
        A :class:`SimulationResult` with one row per control instant, ``t = 0 ... duration``.

    Raises:
        ParameterError: inconsistent rates or arguments.
        SimulationError: the state became non-finite (the message names the time).
    """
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
    reader = (sensors or IDEAL_SENSORS).reader()
    for obj in (controller, *monitors):
        reset = getattr(obj, "reset", None)
        if callable(reset):
            reset()

    integ = SemiImplicitEuler(robot, plant_step)
    integ.set_state(initial_state)
    h, tc = float(plant_step), float(control_period)
    N = periods + 1
    log = {name: np.empty((N, n)) for name in STATE_COLUMNS}
    energy = np.empty(N)
    signal_rows: dict[str, list[Any]] = {m.name: [] for m in monitors}
    zeros = np.zeros(n)
    tau_prev = zeros
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=periods, unit="ms" if abs(tc - 1e-3) < 1e-12 else "step", leave=False)

    q, dq, theta, dtheta = integ.q, integ.dq, integ.theta, integ.dtheta
    start = _time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            t_k = k * tc
            tau_J = integ.joint_torque()
            meas = reader.measure(t_k, q, dq, theta, dtheta, tau_J)
            if controller is not None:
                command = _as_torque(controller(t_k, meas), n, "the controller", t_k)
            else:
                command = constant_tau
            for mon in monitors:
                signal_rows[mon.name].append(mon.update(t_k, meas, tau_prev))
            tau_ext_k = None
            if ext_fn is not None and (ext_active is None or ext_active(t_k, t_k)):
                tau_ext_k = ext_fn(t_k, q)
            log["q"][k] = q
            log["dq"][k] = dq
            log["theta"][k] = theta
            log["dtheta"][k] = dtheta
            log["tau_m"][k] = command
            log["tau_J"][k] = tau_J
            log["tau_ext"][k] = zeros if tau_ext_k is None else tau_ext_k
            energy[k] = robot.total_energy(q, dq, theta, dtheta)
            if k == periods:
                break
            if ext_fn is None or (ext_active is not None and not ext_active(t_k, t_k + tc)):
                for _ in range(substeps):
                    integ.step(command, None)
            else:
                for i in range(substeps):
                    integ.step(command, ext_fn(t_k + i * h, q))
            if not np.isfinite(integ.buffer).all():
                raise SimulationError(
                    f"the state became non-finite during the control period ending at t = {t_k + tc:.6g} s "
                    f"(last finite sample at t = {t_k:.6g} s); the plant step {h:g} s may be too large "
                    "for the stiffness, or the torques too large",
                    t_k + tc,
                )
            tau_prev = command
            if bar is not None and k % 100 == 99:
                bar.update(100)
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
        **log,
    )
