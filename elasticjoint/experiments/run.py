"""The one runner: a :class:`~elasticjoint.experiments.scenario.Scenario` becomes a
:class:`~elasticjoint.simulation.RunSpec`, a list of them runs through one
:func:`~elasticjoint.simulation.simulate_runs` call, and each log is enriched
and summarised into a :class:`~elasticjoint.experiments.scenario_run.ScenarioRun`.

* :func:`prepare_run`: the plant (the scenario's robot with its motor
  friction), the desired trajectory, the controller, the monitors, the bound
  contacts and the :class:`~elasticjoint.simulation.RunSpec`.
* :func:`run_scenarios`: many scenarios in one :func:`simulate_runs` call (the
  engine batches those that share a model, duration, rates and integrator).
* :func:`run_scenario`: one scenario; :func:`run_study`: a scenario for any
  robot built from a trajectory and contacts, without phases.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Real
from typing import TYPE_CHECKING, Any

import numpy as np

from .._checks import check_rates
from ..detection.events import find_events
from ..errors import ParameterError
from ..model.friction import FrictionModel, ViscousFriction
from ..model.loading import load_robot
from ..model.robot import ElasticRobot, State
from ..monitors.energy_residual import EnergyResidual
from ..monitors.momentum_residual import MOMENTUM_VARIANTS, MomentumResidual
from ..simulation.control import ControlGains, MotorPDController
from ..simulation.gains import motor_pd_gains
from ..simulation.loop import External, RunSpec, simulate_runs
from ..simulation.point_forces import BoundSchedule, ContactSchedule, PointForce
from ..simulation.protocols import Controller
from ..simulation.result import SimulationResult
from ..simulation.sensors import SensorModel
from ..trajectories.joint import joint_limit_violations
from ..trajectories.protocols import Trajectory
from ..trajectories.report_path import report_joint_trajectory
from .columns import add_log_columns, add_momentum_columns
from .evaluation import summarize_contacts, summarize_phases, summarize_signal
from .momentum_evaluation import summarize_momentum
from .presets import SCENARIOS, expand_cases
from .scenario import MomentumSettings, MonitorSettings, Scenario
from .scenario_run import ScenarioRun

if TYPE_CHECKING:
    from ..bodies.body_contact import BodyContact

__all__ = [
    "PreparedRun",
    "prepare_run",
    "finish_run",
    "run_scenario",
    "run_scenarios",
    "run_cases",
    "run_study",
]


@dataclass(frozen=True)
class PreparedRun:
    """A scenario ready to simulate: what :func:`finish_run` needs besides the log.

    Attributes:
        scenario: the scenario, with the gains the controller uses.
        plant: the simulated robot (the scenario's robot with its motor friction).
        trajectory: the desired joint trajectory on the control grid.
        contacts: the contact schedule bound to the plant.
        monitors: the monitors logged (energy residuals, momentum residuals, then the body contact's and
            the reaction's logs).
        spec: the simulation, for :func:`~elasticjoint.simulation.simulate_runs`.
        controller: the controller (the task's PD law, or the reaction controller around it).
        body_contact: the compliant bodies' contact model (None without bodies).
    """

    scenario: Scenario
    plant: ElasticRobot
    trajectory: Trajectory
    contacts: BoundSchedule
    monitors: tuple[Any, ...]
    spec: RunSpec
    controller: Controller | None = None
    body_contact: BodyContact | None = None


# ------------------------------------------------------------------ the plant
def _scenario(item: Scenario | str) -> Scenario:
    if isinstance(item, Scenario):
        return item
    if isinstance(item, str) and item in SCENARIOS:
        return SCENARIOS[item]
    raise ParameterError("scenario", item, f"unknown case; known: {sorted(SCENARIOS)}")


def _base_robot(s: Scenario, robot: ElasticRobot | None, loaded: dict[str, ElasticRobot]) -> ElasticRobot:
    if robot is not None:
        return robot
    if isinstance(s.robot, ElasticRobot):
        return s.robot
    if not isinstance(s.robot, str):
        raise ParameterError("robot", s.robot, "must be a robot name for load_robot or an ElasticRobot")
    if s.robot not in loaded:
        loaded[s.robot] = load_robot(s.robot)
    return loaded[s.robot]


def _plant(base: ElasticRobot, s: Scenario) -> ElasticRobot:
    """The robot with the scenario's motor friction and torque limits, sharing the base's Pinocchio model."""
    if s.torque_limit != "robot":
        base = base.with_parameters(torque_limit=s.torque_limit)
    f = s.plant_friction
    if isinstance(f, str):
        if f != "robot":
            raise ParameterError(
                "plant_friction", f, "must be a viscous coefficient [Nms/rad], None, 'robot' or a FrictionModel"
            )
        return base
    if f is None or (isinstance(f, Real) and f == 0):
        model = None
    elif isinstance(f, Real):
        if not (math.isfinite(float(f)) and f > 0):
            raise ParameterError("plant_friction", f, "a viscous coefficient must be finite and >= 0 [Nms/rad]")
        model = ViscousFriction(float(f))
    else:
        model = f
    # with_parameters shares the base's model: the plants made from one robot can share a batch
    return base.with_parameters(motor_friction=model)


def _plant_friction(s: Scenario, plant: ElasticRobot) -> Any:
    """The plant's motor friction as the monitors take it (a coefficient, a model or None)."""
    f = s.plant_friction
    if isinstance(f, str):
        return plant.motor_friction
    if f is None or isinstance(f, Real):
        return f if f is not None and f > 0 else None
    return f


def _monitor_friction(s: Scenario, plant: ElasticRobot) -> Any:
    f = s.monitor.friction
    if isinstance(f, str):
        if f != "plant":
            raise ParameterError("monitor.friction", f, "must be 'plant', None, a number [Nms/rad] or a FrictionModel")
        return _plant_friction(s, plant)
    return f


def _momentum_friction(s: Scenario, plant: ElasticRobot) -> Any:
    f = s.monitor.momentum.friction
    if isinstance(f, str):
        if f == "monitor":
            return _monitor_friction(s, plant)
        if f == "plant":
            return _plant_friction(s, plant)
        raise ParameterError("monitor.momentum.friction", f, "must be 'monitor', 'plant', None or a number [Nms/rad]")
    return f


# ------------------------------------------------------------------ monitors
def build_momentum_monitors(s: Scenario, robot: ElasticRobot) -> list[MomentumResidual]:
    """The momentum residuals a scenario logs: ``r`` and its variants (none if disabled)."""
    mm = s.monitor.momentum
    if not mm.enabled:
        return []
    for variant in (mm.variant, *(v for _, v in mm.variants)):
        if variant not in MOMENTUM_VARIANTS:
            raise ParameterError("monitor.momentum.variant", variant, f"must be one of {MOMENTUM_VARIANTS}")
    friction = _momentum_friction(s, robot)
    thresholds = mm.threshold_array(robot.n)
    out = [MomentumResidual(robot, mm.gain, mm.variant, friction, thresholds, name="r")]
    for name, variant in mm.variants:
        out.append(MomentumResidual(robot, mm.gain, variant, friction, thresholds, name=name))
    return out


def build_monitors(s: Scenario, robot: ElasticRobot) -> list[Any]:
    """The monitors a scenario logs: ``sigma`` and its variants, then ``r`` and its variants.

    Args:
        s: the scenario (its :class:`MonitorSettings` and plant friction).
        robot: the plant (the monitors' model).
    """
    friction = _monitor_friction(s, robot)
    m = s.monitor
    base = {"friction_sign": m.friction_sign, "elastic_energy": m.elastic_energy}
    monitors: list[Any] = [EnergyResidual(robot, m.gain, friction, name="sigma", **base)]
    for name, changes in m.variants:
        monitors.append(EnergyResidual(robot, m.gain, friction, name=name, **{**base, **dict(changes)}))
    monitors.extend(build_momentum_monitors(s, robot))
    return monitors


# ------------------------------------------------------------------ trajectory
def _trajectory(s: Scenario, plant: ElasticRobot, periods: int) -> Any:
    if s.trajectory is None:
        if plant.n != 3:
            raise ParameterError(
                "trajectory", None,
                f"the report's path needs the 3R elbow; robot {plant.name!r} has {plant.n} joints: give a trajectory",
            )
        times = np.arange(periods + 1) * s.control_period
        return report_joint_trajectory(times, order=3 if s.feedforward == "full" else 2)
    traj = s.trajectory
    if callable(getattr(traj, "plan", None)):  # a task planned for the plant (e.g. TipWaypoints)
        traj = traj.plan(plant, s.duration, s.control_period)
    t = np.asarray(traj.t, dtype=float)
    if t.size < 2 or abs(t[0]) > 1e-12:
        raise ParameterError("trajectory.t", t[:2], "must be a grid of at least two times starting at 0")
    step = float(t[1] - t[0])
    if abs(step - s.control_period) > 1e-9 * s.control_period:
        raise ParameterError("trajectory.t", step, f"its step must be the control period {s.control_period:g} s")
    if t.size < periods + 1:
        raise ParameterError(
            "duration", s.duration, f"is longer than the trajectory ({float(t[-1]):g} s): shorten it"
        )
    info = getattr(traj, "info", None) or {}
    if s.feedforward == "full" and info.get("kind") == "joint waypoints" and info.get("law") == "quintic":
        raise ParameterError(
            "feedforward", s.feedforward,
            "needs a trajectory with continuous jerk (theta_d'' differentiates it): build it with "
            "joint_trajectory(..., law='septic'); a quintic's jerk jumps at every waypoint",
        )
    violations = joint_limit_violations(plant, traj)
    if violations:
        warnings.warn(f"the trajectory leaves joint limits: {violations}", stacklevel=4)
    return traj


# ------------------------------------------------------------------ the runner
def prepare_run(
    scenario: Scenario | str, robot: ElasticRobot | None = None, *, _loaded: dict[str, ElasticRobot] | None = None
) -> PreparedRun:
    """Everything a scenario's simulation needs, and its :class:`~elasticjoint.simulation.RunSpec`.

    Args:
        scenario: a :class:`Scenario` or the name of a preset (:data:`SCENARIOS`).
        robot: run on this robot instead of the scenario's (same joints).

    Raises:
        ParameterError: an unknown case, inconsistent rates, a trajectory off the
            control grid, a setting out of range (the message names it).
    """
    s = _scenario(scenario)
    _, periods = check_rates(s.plant_step, s.control_period, s.duration)
    threshold = s.monitor.threshold
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not math.isfinite(threshold) or threshold < 0:
        raise ParameterError("monitor.threshold", threshold, "must be a finite number >= 0 [W]")
    plant = _plant(_base_robot(s, robot, {} if _loaded is None else _loaded), s)
    traj = _trajectory(s, plant, periods)
    if s.gains is None:
        gains: ControlGains = motor_pd_gains(plant, np.asarray(traj.q[0], dtype=float), bandwidth=s.gain_bandwidth,
                                             control_period=s.control_period)
        s = s.with_(gains=gains)
    controller: Controller = MotorPDController(plant, traj, s.gains, s.feedforward)
    monitors = build_monitors(s, plant)
    schedule = s.contacts.bind(plant)
    external: External = schedule
    body_contact = None
    if s.reaction is not None:
        from ..bodies.reactions import REACTIONS, ReactionController

        if s.reaction not in REACTIONS:
            raise ParameterError("reaction", s.reaction, f"must be None or one of {REACTIONS}")
        mm = s.monitor.momentum
        residual = MomentumResidual(plant, mm.gain, thresholds=mm.threshold_array(plant.n))
        controller = ReactionController(controller, s.reaction, residual)
    if s.bodies:
        from ..bodies.body_contact import BodyContact, ContactLog

        if len(s.contacts):
            raise ParameterError("contacts", [c.label or c.link for c in s.contacts],
                                 "a scenario with compliant bodies takes its contact forces from them: give no point forces")
        if s.bodies[0].region is None:
            raise ParameterError("bodies", s.bodies[0].name, "the struck body (the first) needs a body region")
        body_contact = BodyContact(plant, s.bodies, links=s.body_links, plant_step=s.plant_step,
                                   q0=np.asarray(traj.q[0], dtype=float))
        external = body_contact
        monitors.append(ContactLog(body_contact))
    if s.reaction is not None:
        from ..bodies.reactions import ReactionLog

        monitors.append(ReactionLog(controller))
    metadata = {"scenario": s.name, "title": s.title, **({"reaction": s.reaction} if s.reaction else {}),
                **dict(s.metadata)}
    spec = RunSpec(
        robot=plant,
        duration=s.duration,
        initial_state=s.initial_state if s.initial_state is not None else plant.equilibrium_state(traj.q[0]),
        controller=controller,
        external=external,
        sensors=s.sensors,
        monitors=tuple(monitors),
        plant_step=s.plant_step,
        control_period=s.control_period,
        metadata=metadata,
        integrator=s.integrator,
    )
    return PreparedRun(s, plant, traj, schedule, tuple(monitors), spec, controller, body_contact)


def finish_run(prepared: PreparedRun, result: SimulationResult) -> ScenarioRun:
    """Enrich the log of a prepared run and summarise it.

    The log gains the columns of :func:`~elasticjoint.experiments.columns.add_log_columns`
    and, with the momentum residual, those of
    :func:`~elasticjoint.experiments.columns.add_momentum_columns`.
    """
    s, plant = prepared.scenario, prepared.plant
    threshold = s.monitor.threshold
    add_log_columns(result, plant, prepared.trajectory, prepared.contacts, threshold)
    t = result.t
    energy = [m for m in prepared.monitors if isinstance(m, EnergyResidual)]
    events = {m.name: find_events(t, result.signals[m.name], threshold, m.name) for m in energy}
    phases = summarize_phases(t, result.signals["sigma"], s)
    contacts = summarize_contacts(result, s.contacts, threshold, s.monitor.settling_time)
    variants = {k: summarize_signal(t, v, s) for k, v in result.signals.items() if k.startswith("sigma_")}
    momentum = None
    if any(isinstance(m, MomentumResidual) for m in prepared.monitors):
        f_hat = add_momentum_columns(result, plant, s.monitor.momentum)
        momentum = summarize_momentum(result, s, plant, f_hat)
    body = None
    if prepared.body_contact is not None:
        from ..bodies.outcome import body_outcome

        body = body_outcome(s, plant, result, prepared.body_contact, prepared.controller)
    return ScenarioRun(s, result, events, phases, contacts, momentum, variants, body)


def run_scenarios(
    scenarios: Iterable[Scenario | str], robot: ElasticRobot | None = None, *, progress: bool = False
) -> list[ScenarioRun]:
    """Run scenarios (or preset names) with one :func:`~elasticjoint.simulation.simulate_runs` call.

    Each result equals :func:`run_scenario` on that scenario alone (the engine
    batches the runs that share a model, duration, rates and integrator).

    Args:
        scenarios: :class:`Scenario` objects or names of :data:`SCENARIOS`.
        robot: run every scenario on this robot instead of its own.
        progress: show progress bars.

    Returns:
        The :class:`ScenarioRun` of each, in order.
    """
    loaded: dict[str, ElasticRobot] = {}
    prepared = [prepare_run(s, robot, _loaded=loaded) for s in scenarios]
    results = simulate_runs([p.spec for p in prepared], progress=progress)
    return [finish_run(p, r) for p, r in zip(prepared, results, strict=True)]


def run_scenario(scenario: Scenario | str, robot: ElasticRobot | None = None, *, progress: bool = False) -> ScenarioRun:
    """Run one scenario (or preset name) and summarise it.

    The robot starts in static equilibrium at the trajectory's start (for the
    report's path, the exact inverse kinematics of its start point,
    PARAMETERS.md) unless the scenario gives an initial state. The log gains
    the columns of :func:`~elasticjoint.experiments.columns.add_log_columns` and, with the momentum residual
    (``monitor.momentum.enabled``, the default), ``r_1 .. r_n``, its variants
    and the columns of :func:`finish_run`.

    Args:
        scenario: a :class:`Scenario` or the name of a preset.
        robot: run on this robot instead of the scenario's (same joints).
        progress: show a progress bar.
    """
    return run_scenarios([scenario], robot, progress=progress)[0]


def run_cases(names: Sequence[str], *, progress: bool = False) -> list[ScenarioRun]:
    """Run preset cases (groups such as ``"friction-sweep"`` expanded) together."""
    return run_scenarios(expand_cases(names), progress=progress)


def run_study(
    robot: ElasticRobot,
    trajectory: Trajectory,
    contacts: ContactSchedule | Iterable[PointForce] = (),
    *,
    gains: ControlGains | None = None,
    feedforward: str = "gravity",
    monitor_gain: float = 900.0,
    monitor_friction: FrictionModel | float | str | None = "plant",
    threshold: float = 2.0,
    sensors: SensorModel | None = None,
    plant_step: float = 1e-4,
    initial_state: State | None = None,
    progress: bool = False,
    name: str = "study",
    metadata: Mapping[str, Any] | None = None,
) -> ScenarioRun:
    """The report's collision study on any robot: PD control along a trajectory, contacts, energy residual.

    Builds a :class:`Scenario` without phases (the robot with its own motor
    friction, the trajectory's grid as control grid and duration, the momentum
    residual off) and runs it with :func:`run_scenario`.

    Args:
        robot: the plant (and the controller's and monitor's model).
        trajectory: e.g. :func:`~elasticjoint.trajectories.joint_trajectory` or
            :func:`~elasticjoint.trajectories.cartesian_trajectory` (grid from
            t = 0; its step is the control period, its span the duration).
        contacts: point forces on any link or frame of ``robot``.
        gains: default :func:`~elasticjoint.simulation.gains.motor_pd_gains` at ``trajectory.q[0]``.
        feedforward: ``"gravity"`` (eq. 22) or ``"full"``.
        monitor_gain: ``k_sigma`` [1/s].
        monitor_friction: ``"plant"`` (the robot's motor friction), None (no
            friction term, eq. 26), or a friction model / viscous coefficient.
        threshold: ``eps_sigma`` [W] of the detector.
        sensors: measurement model (default ideal).
        plant_step: integrator step [s].
        initial_state: default the equilibrium at ``trajectory.q[0]``.
        progress: show a progress bar.
        name: the scenario's name.
        metadata: more metadata for the log.

    Returns:
        The :class:`ScenarioRun`: the log with ``sigma`` and the columns of
        :func:`~elasticjoint.experiments.columns.add_log_columns`, the events, one
        :class:`~elasticjoint.experiments.scenario_run.ContactSummary` per contact.
    """
    t = np.asarray(trajectory.t, dtype=float)
    if t.size < 2 or abs(t[0]) > 1e-12:
        raise ParameterError("trajectory.t", t[:2], "must be a grid of at least two times starting at 0")
    scenario = Scenario(
        name,
        f"{robot.name}: {name}",
        duration=float(t[-1]),
        plant_step=plant_step,
        control_period=float(t[1] - t[0]),
        plant_friction="robot",
        sensors=sensors or SensorModel(),
        monitor=MonitorSettings(
            gain=monitor_gain, threshold=threshold, friction=monitor_friction,
            momentum=MomentumSettings(enabled=False),
        ),
        gains=gains,
        feedforward=feedforward,
        contacts=contacts if isinstance(contacts, ContactSchedule) else ContactSchedule(contacts),
        phases=(),
        robot=robot,
        trajectory=trajectory,
        initial_state=initial_state,
        metadata=dict(metadata or {}),
    )
    return run_scenario(scenario, progress=progress)
