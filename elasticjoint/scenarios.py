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

from .contacts import ContactSchedule, contact_labels, report_contacts
from .control import ControlGains, MotorPDController
from .errors import ParameterError
from .friction import ViscousFriction
from .monitors import EnergyResidual, Event, find_events
from .monitors.momentum import MOMENTUM_VARIANTS, MomentumResidual, isolate_series
from .robot import ElasticRobot, load_robot
from .sensors import SensorModel
from .simulation import SimulationResult, check_rates, simulate
from .trajectory import report_joint_trajectory

__all__ = [
    "Phase",
    "PHASES",
    "MomentumSettings",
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
    "add_log_columns",
    "build_monitors",
    "summarize_phases",
    "summarize_signal",
    "quiet_mask",
    "summarize_momentum",
    "momentum_quiet_mask",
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
class MomentumSettings:
    """Settings of the generalized-momentum residual ``r`` and its per-joint thresholds.

    Attributes:
        enabled: log the momentum residual (columns ``r_1 .. r_n``).
        gain: ``K_I`` [1/s], scalar or per joint. 50 1/s: time constant 20 ms,
            detection within a few ms for contact torques well above eps, r
            settled (5 time constants) 0.1 s after a contact starts; the noise the
            residual passes grows like ``K_I`` (encoder/velocity noise, through
            the momentum difference) or ``sqrt(K_I)`` (torque-sensor noise), so the
            energy residual's 900 1/s would multiply the noisy cases' quiet level
            by about 4 to 18.
        thresholds: ``eps_j`` [Nm] per joint. The noise-free run's quiet level
            (outside contacts and 10/K_I after each) is 4e-4, 1e-3, 4.5e-4 Nm;
            eps = (0.5, 0.5, 0.2) Nm keeps a margin of about 500 over it, of 1.8 or
            more over the noisy cases' quiet peaks at K_I = 50 1/s (worst: 0.27 Nm on
            joint 2 with torque-sensor noise, 0.09 Nm on joints 1-2 with encoder
            noise), and stays a fifth or less of the smallest contact torque to
            detect (contact D on joint 3: 2.7 Nm). Joint 3 gets the lower value:
            its quiet level is 2 to 5 times lower in every case.
        variant: the logged ``r``: ``"link"`` (torque sensors; the report's robot has them)
            or ``"total"``.
        friction: the monitor's motor friction for the ``"total"`` variant:
            ``"monitor"`` (whatever the energy residual uses: the case's friction
            model), ``"plant"``, None or a viscous coefficient.
        variants: further momentum residuals logged beside ``r``, as (column name,
            variant) pairs (default: the torque-free one as ``r_total``).
        tip_frame: where the identified force ``F_hat`` is computed (None: the robot's tool tip).
        window_factor: detections count ``window_factor / K_I`` after a contact ends,
            and false positives leave that time out (10: r has decayed to 4.5e-5 of
            the contact torque, below 1e-3 Nm here).
    """

    enabled: bool = True
    gain: Any = 50.0
    thresholds: tuple[float, ...] = (0.5, 0.5, 0.2)
    variant: str = "link"
    friction: Any = "monitor"
    variants: tuple[tuple[str, str], ...] = (("r_total", "total"),)
    tip_frame: str | None = None
    window_factor: float = 10.0

    @property
    def settling_time(self) -> float:
        """``5 / min(K_I)`` [s]: r reaches 99.3 % of a step in tau_ext."""
        return 5.0 / float(np.min(np.atleast_1d(np.asarray(self.gain, dtype=float))))

    @property
    def window(self) -> float:
        """``window_factor / min(K_I)`` [s]: the detection and settling window after a contact."""
        return self.window_factor / float(np.min(np.atleast_1d(np.asarray(self.gain, dtype=float))))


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
        momentum: :class:`MomentumSettings` of the momentum residual logged beside.
    """

    gain: float = 900.0
    threshold: float = 2.0
    friction: Any = "plant"
    friction_sign: str = "physical"
    elastic_energy: str = "encoders"
    variants: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    momentum: MomentumSettings = field(default_factory=MomentumSettings)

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
    momentum: dict[str, Any] | None = None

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
            **({"momentum": self.momentum} if self.momentum is not None else {}),
        }


def _monitor_friction(s: Scenario) -> float | None:
    f = s.monitor.friction
    if isinstance(f, str):
        if f != "plant":
            raise ParameterError("monitor.friction", f, "must be 'plant', None or a number [Nms/rad]")
        return s.plant_friction if s.plant_friction > 0 else None
    return f


def _momentum_friction(s: Scenario) -> float | None:
    f = s.monitor.momentum.friction
    if isinstance(f, str):
        if f == "monitor":
            return _monitor_friction(s)
        if f == "plant":
            return s.plant_friction if s.plant_friction > 0 else None
        raise ParameterError("monitor.momentum.friction", f, "must be 'monitor', 'plant', None or a number [Nms/rad]")
    return f


def build_momentum_monitors(s: Scenario, robot: ElasticRobot) -> list[MomentumResidual]:
    """The momentum residuals a scenario logs: ``r`` and its variants (none if disabled)."""
    mm = s.monitor.momentum
    if not mm.enabled:
        return []
    for variant in (mm.variant, *(v for _, v in mm.variants)):
        if variant not in MOMENTUM_VARIANTS:
            raise ParameterError("monitor.momentum.variant", variant, f"must be one of {MOMENTUM_VARIANTS}")
    friction = _momentum_friction(s)
    thresholds = _momentum_thresholds(mm, robot.n)
    out = [MomentumResidual(robot, mm.gain, mm.variant, friction, thresholds, name="r")]
    for name, variant in mm.variants:
        out.append(MomentumResidual(robot, mm.gain, variant, friction, thresholds, name=name))
    return out


def _momentum_thresholds(mm: MomentumSettings, n: int) -> np.ndarray:
    eps = np.atleast_1d(np.asarray(mm.thresholds, dtype=float))
    if eps.size == 1:
        eps = np.full(n, eps[0])
    if eps.shape != (n,) or not np.all(np.isfinite(eps)) or np.any(eps < 0.0):
        raise ParameterError("monitor.momentum.thresholds", mm.thresholds, f"must be one value or {n} values >= 0 [Nm]")
    return eps


def build_monitors(s: Scenario, robot: ElasticRobot) -> list[Any]:
    """The monitors a scenario logs: ``sigma`` and its variants, then ``r`` and its variants."""
    friction = _monitor_friction(s)
    m = s.monitor
    base = {"friction_sign": m.friction_sign, "elastic_energy": m.elastic_energy}
    monitors: list[Any] = [EnergyResidual(robot, m.gain, friction, name="sigma", **base)]
    for name, changes in m.variants:
        monitors.append(EnergyResidual(robot, m.gain, friction, name=name, **{**base, **dict(changes)}))
    monitors.extend(build_momentum_monitors(s, robot))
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
    actual position and velocity, and each contact's point and force; with the
    momentum residual (``monitor.momentum.enabled``, the default) also
    ``r_1 .. r_n`` (link-side variant), ``r_total_1 .. r_total_n`` (torque-free
    variant), ``collision_momentum`` (some ``|r_j| > eps_j``), ``isolated_link``
    (:func:`~elasticjoint.monitors.momentum.isolate`, 0 where none) and
    ``F_hat_x, F_hat_y, F_hat_z``, the force identified at the tool tip,
    ``(J_tip^T)^+ r`` [N], computed wherever a collision is detected (the
    tool-tip hypothesis, wrong for a contact elsewhere), NaN elsewhere (an
    empty field in the CSV).
    """
    if isinstance(scenario, str) and scenario not in SCENARIOS:
        raise ParameterError("scenario", scenario, f"unknown case; known: {sorted(SCENARIOS)}")
    s = SCENARIOS[scenario] if isinstance(scenario, str) else scenario
    _, periods = check_rates(s.plant_step, s.control_period, s.duration)
    base = robot or load_robot("elbow3r")
    plant = base.with_parameters(motor_friction=ViscousFriction(s.plant_friction) if s.plant_friction > 0 else None)
    times = np.arange(periods + 1) * s.control_period
    traj = report_joint_trajectory(times, order=3 if s.feedforward == "full" else 2)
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
    add_log_columns(result, plant, traj, schedule, s.monitor.threshold)
    energy = [m for m in monitors if isinstance(m, EnergyResidual)]
    events = {m.name: find_events(result.t, result.signals[m.name], s.monitor.threshold, m.name) for m in energy}
    phases = summarize_phases(result.t, result.signals["sigma"], s, result.tau_ext)
    momentum = None
    if any(isinstance(m, MomentumResidual) for m in monitors):
        from .identification import contact_forces

        mm = s.monitor.momentum
        eps = _momentum_thresholds(mm, plant.n)
        r = result.signals["r"]
        above = np.abs(r) > eps
        detected = above.any(axis=1)
        isolated = isolate_series(r, eps)
        tip = mm.tip_frame or plant.tip_frame
        f_hat = contact_forces(plant, result.q, r, detected, tip)  # the tool-tip hypothesis
        cols = result.columns
        cols["collision_momentum"] = detected.astype(np.int8)
        cols["isolated_link"] = isolated
        for i, ax in enumerate("xyz"):
            cols[f"F_hat_{ax}"] = f_hat[:, i]
        momentum = summarize_momentum(result, s, plant, f_hat)
    return ScenarioRun(s, result, events, phases, momentum)


def add_log_columns(
    result: SimulationResult, robot: ElasticRobot, traj: Any, bound: Any, threshold: float
) -> None:
    """Add to a run's log the tool tip (desired and actual), each contact's point and force,
    and the detector's state.

    Columns ``tip_x..``, ``tip_d_x..`` (desired), ``tip_v_x..``, ``tip_vd_x..`` [m, m/s],
    ``contact_<label>_px..`` [m] and ``contact_<label>_fx..`` [N] (zero while the
    force does not act), and ``collision`` (``|sigma| > threshold``), as the replay reads them.

    Args:
        result: the run (its ``columns`` are extended).
        robot: the robot (the tip frame is ``robot.tip_frame``).
        traj: the desired joint trajectory (``q``, ``dq`` on the log's grid).
        bound: the contact schedule bound to ``robot`` (:class:`~elasticjoint.contacts.BoundSchedule`).
        threshold: the energy residual's ``eps`` [W].
    """
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(robot.tip_frame)
    N = result.t.size
    qd, dqd = np.asarray(traj.q), np.asarray(traj.dq)
    arrays = {name: np.empty((N, 3)) for name in ("tip", "tip_d", "tip_v", "tip_vd")}
    for k in range(N):
        J = pin.computeFrameJacobian(model, data, result.q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        arrays["tip"][k] = data.oMf[fid].translation
        arrays["tip_v"][k] = J @ result.dq[k]
        J = pin.computeFrameJacobian(model, data, qd[k], fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        arrays["tip_d"][k] = data.oMf[fid].translation
        arrays["tip_vd"][k] = J @ dqd[k]
    cols = result.columns
    for name, arr in arrays.items():
        for i, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = arr[:, i]
    labels = contact_labels(bound.schedule)
    if labels:
        points = np.empty((N, len(labels), 3))
        forces = np.empty((N, len(labels), 3))
        for k in range(N):
            points[k], forces[k] = bound.points_and_forces(result.t[k], result.q[k])
        for j, lab in enumerate(labels):
            for i, ax in enumerate("xyz"):
                cols[f"contact_{lab}_p{ax}"] = points[:, j, i]
            for i, ax in enumerate("xyz"):
                cols[f"contact_{lab}_f{ax}"] = forces[:, j, i]
    cols["collision"] = (np.abs(result.signals["sigma"]) > threshold).astype(np.int8)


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



# --------------------------------------------------------------- momentum residual
#: Relative error under which an identified force counts as identified.
IDENTIFICATION_TOLERANCE = 0.05
#: Samples of a contact's settled window used to locate the contact along its link.
LOCATION_SAMPLES = 20


def momentum_quiet_mask(t: np.ndarray, s: Scenario) -> np.ndarray:
    """True where no contact acts and none ended within ``window_factor / K_I`` (0.2 s by default)."""
    window = s.monitor.momentum.window
    quiet = np.ones(t.size, dtype=bool)
    for c in s.contacts:
        quiet &= ~((t > c.start) & (t <= c.end + window))
    return quiet


def _link_frame(robot: ElasticRobot, joint: int) -> str | None:
    """The body frame of the link moved by ``joint`` (1-based), the one closest to the joint."""
    best = None
    for f in robot.model.frames:
        if f.parentJoint == joint and f.type == pin.FrameType.BODY:
            d = float(np.linalg.norm(f.placement.translation))
            if best is None or d < best[0]:
                best = (d, f.name)
    return None if best is None else best[1]


def _per_joint_max(values: np.ndarray, mask: np.ndarray) -> list[float] | None:
    return np.max(np.abs(values[mask]), axis=0).tolist() if mask.any() else None


def _contact_detections(
    t: np.ndarray, r: np.ndarray, eps: np.ndarray, s: Scenario, robot: ElasticRobot
) -> dict[str, dict[str, Any]]:
    """Per contact: detection by any ``|r_j| > eps_j``, the signals that fired, the isolated link."""
    window = s.monitor.momentum.window
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    above = np.abs(r) > eps
    det = above.any(axis=1)
    iso = isolate_series(r, eps)
    names = [f"r_{j + 1}" for j in range(r.shape[1])]
    out = {}
    for c in s.contacts:
        win = (t > c.start) & (t <= c.end + window)
        acting = (t > c.start) & (t < c.end)
        hits = np.flatnonzero(det & win)
        links = iso[det & acting]
        counts = {int(k): int(v) for k, v in zip(*np.unique(links, return_counts=True), strict=True)} if links.size else {}
        mode = max(counts, key=counts.get) if counts else None
        expected = int(robot.model.frames[robot.frame_id(c.link)].parentJoint)
        out[c.label] = {
            "link": c.link,
            "expected_link": expected,
            "detected": bool(hits.size),
            "first_detection": float(t[hits[0]]) if hits.size else None,
            "detection_delay": float(t[hits[0]] - c.start) if hits.size else None,
            "time_detected": float(hits.size * dt),
            "fired_by": [names[j] for j in np.flatnonzero(above[hits[0]])] if hits.size else [],
            "signals_above": [names[j] for j in range(len(names)) if (above[:, j] & win).any()],
            "max_abs_r": _per_joint_max(r, acting),
            "isolated_link": mode,
            "isolation_share": (counts[mode] / links.size) if mode is not None else None,
            "isolation_counts": counts,
            "isolated_correctly": mode == expected if mode is not None else False,
        }
    return out


def _identification(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, f_hat: np.ndarray
) -> dict[str, dict[str, Any]]:
    """Per contact with identified samples: F_hat (tool-tip hypothesis) against the true force."""
    from .identification import force_errors

    mm = s.monitor.momentum
    tip = mm.tip_frame or robot.tip_frame
    t = result.t
    out = {}
    for c in s.contacts:
        cols = [f"contact_{c.label}_f{a}" for a in "xyz"]
        if any(k not in result.columns for k in cols):
            continue
        truth = np.stack([result.columns[k] for k in cols], axis=1)
        at_tip = c.link == tip and not any(c.offset)
        settled = (t > c.start + mm.settling_time) & (t < c.end)
        errs = force_errors(f_hat[settled], truth[settled])
        acting = np.flatnonzero((t > c.start) & (t < c.end))
        settle_time = None
        if acting.size:
            rel = np.full(acting.size, np.inf)
            ok = np.all(np.isfinite(f_hat[acting]), axis=1) & (np.linalg.norm(truth[acting], axis=1) > 0)
            rel[ok] = np.linalg.norm(f_hat[acting][ok] - truth[acting][ok], axis=1) / np.linalg.norm(
                truth[acting][ok], axis=1
            )
            bad = np.flatnonzero(rel > IDENTIFICATION_TOLERANCE)
            if bad.size == 0:
                settle_time = float(t[acting[0]] - c.start)
            elif bad[-1] + 1 < acting.size:
                settle_time = float(t[acting[bad[-1] + 1]] - c.start)
        row = {
            "frame": tip,
            "contact_at_frame": at_tip,
            "settled_from": c.start + mm.settling_time,
            "mean_rel_error": errs["mean_rel"] if errs["samples"] else None,
            "max_rel_error": errs["max_rel"] if errs["samples"] else None,
            "mean_abs_error": errs["mean_abs"] if errs["samples"] else None,
            "samples": errs["samples"],
            "settle_time": settle_time,
            "tolerance": IDENTIFICATION_TOLERANCE,
        }
        if errs["samples"]:
            m = settled & np.all(np.isfinite(f_hat), axis=1)
            row["F_hat_mean"] = f_hat[m].mean(axis=0).tolist()
            row["F_true_mean"] = truth[m].mean(axis=0).tolist()
        out[c.label] = row
    return out


def _location(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, detections: dict[str, dict[str, Any]]
) -> dict[str, dict[str, Any]]:
    """Per contact: the point along the isolated link, with the force's direction known, and with it unknown."""
    from .identification import locate_contact

    mm = s.monitor.momentum
    t = result.t
    r = result.signals["r"]
    out = {}
    for c in s.contacts:
        link = detections[c.label]["isolated_link"]
        frame = _link_frame(robot, link) if link else None
        settled = np.flatnonzero((t > c.start + mm.settling_time) & (t < c.end))
        pcols = [f"contact_{c.label}_p{a}" for a in "xyz"]
        if frame is None or settled.size == 0 or any(k not in result.columns for k in pcols):
            continue
        pick = settled[np.linspace(0, settled.size - 1, min(LOCATION_SAMPLES, settled.size)).astype(int)]
        force = np.asarray(c.force, dtype=float)
        direction = force / np.linalg.norm(force)
        rows: dict[str, list[Any]] = {"known": [], "unknown": []}
        truth_d = []
        for k in pick:
            q = result.q[k]
            o = robot.point_position(q, frame)
            axis = robot.point_position(q, frame, (1.0, 0.0, 0.0)) - o
            p = np.array([result.columns[n][k] for n in pcols])
            truth_d.append(float(np.dot(p - o, axis)))
            rows["known"].append(locate_contact(robot, q, r[k], frame, direction=direction))
            rows["unknown"].append(locate_contact(robot, q, r[k], frame, direction=None))
        f_true = np.stack([[result.columns[f"contact_{c.label}_f{a}"][k] for a in "xyz"] for k in pick])
        entry: dict[str, Any] = {
            "link": frame,
            "true_link": c.link,
            "true_distance": float(np.median(truth_d)),
            "samples": int(pick.size),
        }
        for key, ests in rows.items():
            d = np.array([e.distance for e in ests])
            f = np.array([e.force for e in ests])
            ident = [e.identifiable for e in ests]
            rel = np.linalg.norm(f - f_true, axis=1) / np.maximum(np.linalg.norm(f_true, axis=1), 1e-12)
            share = float(np.mean(ident))
            ok = share >= 0.5  # a point (and force) only where the geometry determines them
            entry["direction_" + key] = {
                "identifiable_share": share,
                "distance": float(np.median(d)) if ok else None,
                "distance_error": float(np.median(np.abs(d - np.array(truth_d)))) if ok else None,
                "force": np.median(f, axis=0).tolist() if ok else None,
                "force_rel_error": float(np.median(rel)) if ok else None,
            }
        out[c.label] = entry
    return out


def summarize_momentum(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, f_hat: np.ndarray | None = None
) -> dict[str, Any]:
    """The momentum residual's summary for summary.json.

    Detection of a contact: some ``|r_j| > eps_j`` while it acts or within
    ``window_factor / K_I`` after it ends (0.2 s). False positives: the time
    with some ``|r_j| > eps_j`` outside contacts and those windows. The
    isolated link of a contact is the most frequent :func:`isolate` answer
    over its detected samples while it acts. Identification compares the
    tool-tip force ``F_hat`` with the true force over the settled part of each
    contact (``5 / K_I`` after its start to its end).
    """
    from .monitors.rules import any_of, detect, energy_rule, momentum_rule

    mm = s.monitor.momentum
    t = result.t
    r = np.asarray(result.signals["r"])
    eps = _momentum_thresholds(mm, r.shape[1])
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    quiet = momentum_quiet_mask(t, s)
    det = (np.abs(r) > eps).any(axis=1)
    contacts = _contact_detections(t, r, eps, s, robot)
    present = [c.label for c in s.contacts if c.start < t[-1]]
    detected = [lab for lab in present if contacts[lab]["detected"]]
    out: dict[str, Any] = {
        "signal": "r",
        "variant": mm.variant,
        "gain": np.broadcast_to(np.asarray(mm.gain, dtype=float), (r.shape[1],)).tolist(),
        "thresholds": eps.tolist(),
        "settling_time": mm.settling_time,
        "window": mm.window,
        "contacts_detected": detected,
        "contacts_detected_count": f"{len(detected)}/{len(present)}",
        "isolated_links": {lab: contacts[lab]["isolated_link"] for lab in present},
        "false_positive_time": float(np.count_nonzero(det & quiet) * dt),
        "max_abs_quiet": _per_joint_max(r, quiet),
        "contacts": {lab: contacts[lab] for lab in present},
    }
    if f_hat is not None:
        out["identification"] = {k: v for k, v in _identification(result, s, robot, f_hat).items() if k in present}
    out["location"] = _location(result, s, robot, contacts)
    phases = {}
    for ph in s.phases:
        m = (t >= ph.start) & (t < ph.end) if ph.end < t[-1] else (t >= ph.start) & (t <= ph.end)
        if not m.any():
            continue
        phases[ph.letter] = {
            "max_abs_r": _per_joint_max(r, m),
            "max_abs_r_quiet": _per_joint_max(r, m & quiet),
            "false_positive_time": float(np.count_nonzero(det & m & quiet) * dt),
            "contact": ph.contact,
            "detected": contacts[ph.contact]["detected"] if ph.contact in contacts else bool((det & m & quiet).any()),
            "isolated_link": contacts[ph.contact]["isolated_link"] if ph.contact in contacts else None,
        }
    out["phases"] = phases
    leaf = {}
    for j in range(r.shape[1]):
        leaf[f"r_{j + 1}"] = find_events(t, r[:, j], float(eps[j]), f"r_{j + 1}")
    out["event_counts"] = {k: len(v) for k, v in leaf.items()}
    out["events"] = {k: [e.to_dict() for e in v[:MAX_EVENTS_LISTED]] for k, v in leaf.items()}
    variants = {}
    for name, variant in mm.variants:
        if name not in result.signals:
            continue
        rv = np.asarray(result.signals[name])
        cv = _contact_detections(t, rv, eps, s, robot)
        dv = [lab for lab in present if cv[lab]["detected"]]
        variants[name] = {
            "variant": variant,
            "contacts_detected": dv,
            "contacts_detected_count": f"{len(dv)}/{len(present)}",
            "isolated_links": {lab: cv[lab]["isolated_link"] for lab in present},
            "false_positive_time": float(np.count_nonzero((np.abs(rv) > eps).any(axis=1) & quiet) * dt),
            "max_abs_quiet": _per_joint_max(rv, quiet),
            "max_abs_difference_to_r": np.max(np.abs(rv - r), axis=0).tolist() if rv.size else None,
        }
    out["variants"] = variants
    # the energy and momentum detectors together
    rule = any_of(energy_rule(s.monitor.threshold), momentum_rule(eps))
    combined = detect(rule, t, {"sigma": result.signals["sigma"], "r": r})
    window = mm.window
    first = {}
    for lab in present:
        c = next(c for c in s.contacts if c.label == lab)
        ev = [e for e in combined.events if c.start < e.start <= c.end + window or e.start <= c.start < e.end]
        first[lab] = ev[0].to_dict() if ev else None
    out["combined"] = {
        "rule": rule.name,
        "contacts_detected": [lab for lab in present if first[lab] is not None],
        "event_count": len(combined.events),
        "first_event_per_contact": first,
    }
    return out
