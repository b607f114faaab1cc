"""The report's experiments as named scenarios, and the code that runs and summarises them.

A :class:`Scenario` bundles what a run needs besides the robot: trajectory,
controller settings, contact schedule, plant friction, sensor model, monitor
settings, plant step and control rate. :data:`SCENARIOS` holds the report's
cases (section 5); :func:`run_scenario` runs one and returns a
:class:`ScenarioRun` with the log, the detector's events and the phase-by-phase
summary that ``elasticjoint reproduce`` writes to ``summary.json``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from .contacts import ContactSchedule, report_contacts
from .control import ControlGains, MotorPDController
from .errors import ParameterError
from .friction import ViscousFriction
from .monitors import EnergyResidual, Event, find_events
from .robot import ElasticRobot, load_robot
from .sensors import SensorModel
from .simulation import SimulationResult, check_rates, simulate
from .trajectory import report_joint_trajectory

__all__ = [
    "Phase",
    "PHASES",
    "MonitorSettings",
    "Scenario",
    "ScenarioRun",
    "SCENARIOS",
    "CASE_GROUPS",
    "REPORT_SIGN_VARIANT",
    "ENCODER_VARIANT",
    "expand_cases",
    "run_scenario",
    "run_cases",
    "build_monitors",
    "summarize_phases",
    "summarize_signal",
    "quiet_mask",
]


@dataclass(frozen=True)
class Phase:
    """An interval of the report's experiment.

    Attributes:
        letter: the report's letter (A-G), or this project's label for the two
            intervals the report leaves unnamed.
        start, end: the interval [s].
        contact: label of the contact acting in it, or None.
        named_by: ``"report"`` or ``"elasticjoint"``.
    """

    letter: str
    start: float
    end: float
    contact: str | None = None
    named_by: str = "report"


#: Phases of section 5.1; "FG" (23-26 s) and "H" (29-30 s) are this project's labels.
PHASES: tuple[Phase, ...] = (
    Phase("A", 0.0, 3.0),
    Phase("B", 3.0, 6.0, "B"),
    Phase("C", 6.0, 12.0),
    Phase("D", 12.0, 16.0, "D"),
    Phase("E", 16.0, 18.0),
    Phase("F", 18.0, 23.0, "F"),
    Phase("FG", 23.0, 26.0, named_by="elasticjoint"),
    Phase("G", 26.0, 29.0, "G"),
    Phase("H", 29.0, 30.0, named_by="elasticjoint"),
)


@dataclass(frozen=True)
class MonitorSettings:
    """Settings of the energy-residual monitor and its detector.

    Attributes:
        gain: ``k_sigma`` [1/s] (report: 900).
        threshold: ``eps_sigma`` [W] (report: 2).
        friction: the monitor's viscous coefficient [Nms/rad]: ``"plant"`` (the
            plant's own, exact), None (no friction term, eq. 26) or a number (a
            wrong coefficient, say).
        friction_sign: ``"physical"`` or ``"report"`` (see :mod:`elasticjoint.monitors.energy`).
        elastic_energy: ``"encoders"`` or ``"torque"``.
        variants: further residuals logged beside ``sigma``, as (column name,
            settings changed) pairs, e.g. ``("sigma_report", {"friction_sign": "report"})``.
    """

    gain: float = 900.0
    threshold: float = 2.0
    friction: Any = "plant"
    friction_sign: str = "physical"
    elastic_energy: str = "encoders"
    variants: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()

    @property
    def settling_time(self) -> float:
        """``5 / k_sigma`` [s]: after a contact ends, sigma needs this long to decay by e^-5."""
        return 5.0 / self.gain


@dataclass(frozen=True)
class Scenario:
    """One experiment: everything a run needs besides the robot.

    Attributes:
        name: the preset's name (``elasticjoint reproduce --case NAME``).
        title: one line for plots and tables.
        section: the report's section.
        figures: the report's figure numbers this case reproduces.
        duration: [s].
        plant_step: integrator step [s].
        control_period: controller and monitor period [s].
        plant_friction: viscous motor friction ``D_v`` of the plant [Nms/rad].
        sensors: the measurement model.
        monitor: :class:`MonitorSettings`.
        gains: :class:`~elasticjoint.control.ControlGains`.
        feedforward: ``"gravity"`` (eq. 22) or ``"full"``.
        contacts: the contact schedule.
        phases: the phases summarised.
    """

    name: str
    title: str
    section: str = ""
    figures: tuple[int, ...] = ()
    duration: float = 30.0
    plant_step: float = 1e-4
    control_period: float = 1e-3
    plant_friction: float = 0.0
    sensors: SensorModel = field(default_factory=SensorModel)
    monitor: MonitorSettings = field(default_factory=MonitorSettings)
    gains: ControlGains = field(default_factory=ControlGains)
    feedforward: str = "gravity"
    contacts: ContactSchedule = field(default_factory=report_contacts)
    phases: tuple[Phase, ...] = PHASES

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def parameters(self) -> dict[str, Any]:
        """The scenario's settings as plain data (for summary.json)."""
        return {
            "duration": self.duration,
            "plant_step": self.plant_step,
            "control_period": self.control_period,
            "plant_friction": self.plant_friction,
            "sensors": asdict(self.sensors),
            "monitor": asdict(self.monitor),
            "gains": {"kp": _plain(self.gains.kp), "kd": _plain(self.gains.kd)},
            "feedforward": self.feedforward,
            "contacts": [asdict(c) for c in self.contacts],
        }


def _plain(x: Any) -> Any:
    return np.asarray(x).tolist()


_REAL = 0.8  # D_v of section 5.2 [Nms/rad]

#: The residual with the report's friction sign, logged as ``sigma_report``.
REPORT_SIGN_VARIANT = ("sigma_report", (("friction_sign", "report"),))
#: The residual with the elastic energy from the encoders (as in the report's model).
ENCODER_VARIANT = ("sigma_encoders", (("elastic_energy", "encoders"),))

#: The report's cases (section 5), by name.
SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("ideal", "Ideal conditions", "5.1", (5, 6)),
        Scenario(
            "encoder-noise",
            "Noise on the position encoders (gamma = 0.001)",
            "5.2.1",
            (7, 8),
            plant_friction=_REAL,
            sensors=SensorModel(link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=1),
        ),
        Scenario(
            "torque-noise",
            "Noise on the joint torque sensors (gamma = 0.01)",
            "5.2.2",
            (9, 10),
            plant_friction=_REAL,
            sensors=SensorModel(torque=1e-2, seed=2),
            monitor=MonitorSettings(elastic_energy="torque", variants=(ENCODER_VARIANT,)),
        ),
        Scenario(
            "no-friction-model",
            "Friction in the plant, none in the residual (eq. 26)",
            "5.2.3",
            (11, 12),
            plant_friction=_REAL,
            monitor=MonitorSettings(friction=None),
        ),
        *(
            Scenario(
                f"friction-sweep-{dv:g}",
                f"Viscous friction D_v = {dv:g} Nms/rad in plant and residual",
                "5.2.4",
                (fig,),
                plant_friction=dv,
                monitor=MonitorSettings(variants=(REPORT_SIGN_VARIANT,)),
            )
            for dv, fig in ((0.8, 13), (2.0, 14), (5.0, 15), (10.0, 16))
        ),
    )
}

#: At most this many events per signal are listed in summary.json (all are counted).
MAX_EVENTS_LISTED = 20

#: Names that stand for several cases.
CASE_GROUPS: dict[str, tuple[str, ...]] = {
    "friction-sweep": tuple(n for n in SCENARIOS if n.startswith("friction-sweep-")),
    "all": tuple(SCENARIOS),
}


def expand_cases(names: Iterable[str]) -> list[str]:
    """Case names with groups expanded, in order, without repeats; ParameterError if unknown."""
    out: list[str] = []
    for name in names:
        members = CASE_GROUPS.get(name, (name,))
        for m in members:
            if m not in SCENARIOS:
                known = sorted([*SCENARIOS, *CASE_GROUPS])
                raise ParameterError("case", name, f"unknown case; known: {known}")
            if m not in out:
                out.append(m)
    return out


@dataclass
class ScenarioRun:
    """A scenario's run: the log, the desired path, events and the phase summary."""

    scenario: Scenario
    result: SimulationResult
    events: dict[str, list[Event]]
    phases: dict[str, dict[str, Any]]

    @property
    def name(self) -> str:
        return self.scenario.name

    def summary(self) -> dict[str, Any]:
        """Everything summary.json records about this run."""
        contacts = [p for p in self.scenario.phases if p.contact]
        detected = [p.letter for p in contacts if self.phases[p.letter]["detected"]]
        return {
            "title": self.scenario.title,
            "section": self.scenario.section,
            "figures": list(self.scenario.figures),
            "parameters": self.scenario.parameters(),
            "wall_time": self.result.wall_time,
            "real_time_factor": self.result.real_time_factor,
            "contacts_detected": detected,
            "contacts_detected_count": f"{len(detected)}/{len(contacts)}",
            "false_positive_time": sum(self.phases[p.letter]["false_positive_time"] for p in self.scenario.phases),
            "event_counts": {k: len(v) for k, v in self.events.items()},
            "events": {k: [e.to_dict() for e in v[:MAX_EVENTS_LISTED]] for k, v in self.events.items()},
            "variants": {
                name: summarize_signal(self.result.t, values, self.scenario)
                for name, values in self.result.signals.items()
                if name.startswith("sigma_")
            },
            "phases": self.phases,
        }


def _monitor_friction(s: Scenario) -> float | None:
    f = s.monitor.friction
    if isinstance(f, str):
        if f != "plant":
            raise ParameterError("monitor.friction", f, "must be 'plant', None or a number [Nms/rad]")
        return s.plant_friction if s.plant_friction > 0 else None
    return f


def build_monitors(s: Scenario, robot: ElasticRobot) -> list[EnergyResidual]:
    """The monitors a scenario logs: ``sigma`` and its variants."""
    friction = _monitor_friction(s)
    m = s.monitor
    base = {"friction_sign": m.friction_sign, "elastic_energy": m.elastic_energy}
    monitors = [EnergyResidual(robot, m.gain, friction, name="sigma", **base)]
    for name, changes in m.variants:
        monitors.append(EnergyResidual(robot, m.gain, friction, name=name, **{**base, **dict(changes)}))
    return monitors


def run_scenario(
    scenario: Scenario | str,
    robot: ElasticRobot | None = None,
    *,
    progress: bool = False,
) -> ScenarioRun:
    """Run one scenario on the 3R elbow (or a given robot with the same joints) and summarise it.

    The robot starts in static equilibrium at the exact inverse kinematics of
    the path's start point (PARAMETERS.md). The log gains the columns
    ``sigma`` (and ``sigma_report``), ``collision``, the tool tip's desired and
    actual position and velocity, and each contact's point and force.
    """
    s = SCENARIOS[scenario] if isinstance(scenario, str) else scenario
    if isinstance(scenario, str) and scenario not in SCENARIOS:
        expand_cases([scenario])
    _, periods = check_rates(s.plant_step, s.control_period, s.duration)
    base = robot or load_robot("elbow3r")
    plant = base.with_parameters(motor_friction=ViscousFriction(s.plant_friction) if s.plant_friction > 0 else None)
    times = np.arange(periods + 1) * s.control_period
    traj = report_joint_trajectory(times)
    controller = MotorPDController(plant, traj, s.gains, s.feedforward)
    monitors = build_monitors(s, plant)
    schedule = s.contacts.bind(plant)
    result = simulate(
        plant,
        s.duration,
        plant.equilibrium_state(traj.q[0]),
        controller=controller,
        external=schedule,
        sensors=s.sensors,
        monitors=monitors,
        plant_step=s.plant_step,
        control_period=s.control_period,
        progress=progress,
        metadata={"scenario": s.name, "title": s.title},
    )
    _add_columns(result, plant, traj, schedule, s)
    events = {m.name: find_events(result.t, result.signals[m.name], s.monitor.threshold, m.name) for m in monitors}
    phases = summarize_phases(result.t, result.signals["sigma"], s, result.tau_ext)
    return ScenarioRun(s, result, events, phases)


def _add_columns(result: SimulationResult, robot: ElasticRobot, traj: Any, schedule: Any, s: Scenario) -> None:
    """Tool tip (desired and actual), contact points and forces, detector state."""
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(robot.tip_frame)
    N = result.t.size
    tip = np.empty((N, 3))
    tip_v = np.empty((N, 3))
    tip_d = np.empty((N, 3))
    tip_vd = np.empty((N, 3))
    for k in range(N):
        J = pin.computeFrameJacobian(model, data, result.q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        tip[k] = data.oMf[fid].translation
        tip_v[k] = J @ result.dq[k]
        Jd = pin.computeFrameJacobian(model, data, traj.q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        tip_d[k] = data.oMf[fid].translation
        tip_vd[k] = Jd @ traj.dq[k]
    cols = result.columns
    for name, arr in (("tip", tip), ("tip_d", tip_d), ("tip_v", tip_v), ("tip_vd", tip_vd)):
        for i, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = arr[:, i]
    labels = [c.label or f"c{i + 1}" for i, c in enumerate(s.contacts)]
    points = np.empty((N, len(labels), 3))
    forces = np.empty((N, len(labels), 3))
    for k in range(N):
        points[k], forces[k] = schedule.points_and_forces(result.t[k], result.q[k])
    for j, lab in enumerate(labels):
        for i, ax in enumerate("xyz"):
            cols[f"contact_{lab}_p{ax}"] = points[:, j, i]
        for i, ax in enumerate("xyz"):
            cols[f"contact_{lab}_f{ax}"] = forces[:, j, i]
    cols["collision"] = (np.abs(result.signals["sigma"]) > s.monitor.threshold).astype(np.int8)


def quiet_mask(t: np.ndarray, s: Scenario) -> np.ndarray:
    """True where no contact acts and no contact ended within the settling time ``5/k_sigma``."""
    quiet = np.ones(t.size, dtype=bool)
    for c in s.contacts:
        quiet &= ~((t > c.start) & (t <= c.end + s.monitor.settling_time))
    return quiet


def summarize_signal(t: np.ndarray, values: np.ndarray, s: Scenario) -> dict[str, Any]:
    """Max |value| over the run and outside contacts and settling; false-positive time there."""
    quiet = quiet_mask(t, s)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    v = np.abs(values)
    return {
        "max_abs": float(v.max()) if v.size else 0.0,
        "max_abs_quiet": float(v[quiet].max()) if quiet.any() else None,
        "false_positive_time": float(np.count_nonzero((v > s.monitor.threshold) & quiet) * dt),
    }


def summarize_phases(
    t: np.ndarray, sigma: np.ndarray, s: Scenario, tau_ext: np.ndarray | None = None
) -> dict[str, dict[str, Any]]:
    """Per phase: max |sigma|, detection, first detection, delay, false positives.

    A sample counts as a false positive when ``|sigma| > eps`` while no contact
    acts and the last contact ended more than the settling time ``5/k_sigma``
    before. Detection in a contact phase means ``|sigma| > eps`` at some sample
    while that contact acts (or within the settling time after it ends).
    """
    eps = s.monitor.threshold
    settle = s.monitor.settling_time
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    above = np.abs(sigma) > eps
    quiet = quiet_mask(t, s)
    contacts = {c.label: c for c in s.contacts}
    out: dict[str, dict[str, Any]] = {}
    for ph in s.phases:
        m = (t >= ph.start) & (t < ph.end) if ph.end < t[-1] else (t >= ph.start) & (t <= ph.end)
        row: dict[str, Any] = {
            "start": ph.start,
            "end": ph.end,
            "contact": ph.contact,
            "named_by": ph.named_by,
            "max_abs_sigma": float(np.max(np.abs(sigma[m]))) if m.any() else 0.0,
            "max_abs_sigma_quiet": float(np.max(np.abs(sigma[m & quiet]))) if (m & quiet).any() else None,
            "false_positive_time": float(np.count_nonzero(above & m & quiet) * dt),
        }
        if ph.contact and ph.contact in contacts:
            c = contacts[ph.contact]
            window = (t > c.start) & (t <= c.end + settle)
            hits = np.flatnonzero(above & window)
            row["detected"] = bool(hits.size)
            row["first_detection"] = float(t[hits[0]]) if hits.size else None
            row["detection_delay"] = float(t[hits[0]] - c.start) if hits.size else None
            row["time_detected"] = float(hits.size * dt)
        else:  # a detection here is a false positive (settling windows left out)
            hits = np.flatnonzero(above & m & quiet)
            row["detected"] = bool(hits.size)
            row["first_detection"] = float(t[hits[0]]) if hits.size else None
            row["detection_delay"] = None
        out[ph.letter] = row
    return out


def run_cases(names: Sequence[str], *, progress: bool = False) -> list[ScenarioRun]:
    """Run several cases (groups expanded) one after another."""
    return [run_scenario(n, progress=progress) for n in expand_cases(names)]

