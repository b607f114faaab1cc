"""Random runs of a campaign: motions, contacts on the collision geometry, and collision-free twins.

Everything random in a campaign comes from :class:`numpy.random.SeedSequence`
``(seed, spawn_key=(run, stream))``: the motion (stream 0), the contacts
(stream 1) and the sensor noise (stream 2) of run ``i`` depend on the
campaign's seed and on ``i`` alone, never on how the runs are chunked or on
which worker simulates them. A run with contacts has a twin: the same
motion, the same noise draws (the same sensor seed), no contacts; the twins
are the false-alarm side of a campaign.

* :class:`CampaignConfig`: what a campaign draws and simulates.
* :func:`base_scenario`: the case's sensors, friction, controller and
  monitors on the campaign's robot.
* :func:`draw_run`: run ``i`` as data (:class:`RunDraw`).
* :func:`run_scenario_of`: the :class:`~elasticjoint.experiments.Scenario` of
  a draw, with its contacts or as its twin.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ModelError, ParameterError
from ..experiments.presets import SCENARIOS
from ..experiments.scenario import MomentumSettings, Scenario
from ..model.loading import load_robot
from ..model.robot import ElasticRobot
from ..monitors.torque_level import TorqueLevel
from ..simulation.point_forces import ContactSchedule, PointForce
from ..trajectories.joint import joint_trajectory
from ..trajectories.report_path import report_joint_trajectory
from .detectors import LEVEL_SIGNAL
from .surfaces import LinkSurfaces

__all__ = ["CampaignConfig", "ContactDraw", "RunDraw", "draw_run"]

#: Contact time profiles: a step (constant force), a ramp (linear rise, then released), a short pulse.
CONTACT_PROFILES = ("step", "ramp", "pulse")
#: Motions: ``"report"`` (the 3R's path of eqs. 15-17), ``"random"`` (joint-space waypoints), ``"auto"``.
MOTIONS = ("auto", "report", "random")
#: The report's robot, the one robot whose default motion is the report's path.
REPORT_ROBOT = "elbow3r"


@dataclass(frozen=True)
class CampaignConfig:
    """What a campaign draws and simulates (plain data: it travels to the workers).

    Attributes:
        robot: a robot name for :func:`~elasticjoint.model.loading.load_robot`.
        case: the report's case whose sensors, friction, controller and monitor
            settings the runs take (:data:`~elasticjoint.experiments.SCENARIOS`);
            a robot other than the 3R takes its sidecar's friction, the
            :func:`~elasticjoint.simulation.motor_pd_gains` controller and the
            case's sensors and monitors.
        runs: number of motions. With ``contacts="random"`` each gives a run
            with contacts and its collision-free twin (2 ``runs`` simulations);
            with ``"none"``, one collision-free run.
        duration: of each run [s].
        seed: the campaign's seed.
        contacts: ``"random"`` or ``"none"``.
        target_false_alarms_per_hour: the rate the thresholds are calibrated for.
        detectors: the detectors evaluated (:mod:`~elasticjoint.campaigns.detectors`).
        magnitude: range of the contact force's magnitude [N], drawn uniformly.
        profiles: the profiles drawn from (:data:`CONTACT_PROFILES`), uniformly.
        pulse_duration: range of a pulse's duration [s].
        hold_duration: range of a step's or ramp's duration [s].
        contacts_per_run: contacts per run, in disjoint time slots.
        motion: ``"auto"`` (the report's path on the 3R, random elsewhere), ``"report"`` or ``"random"``.
        amplitude: half-range of the random waypoints about the middle of the joint limits [rad].
        segment: range of the duration of one move between waypoints [s].
        window: the block length of the false-alarm statistics [s] (an alarm is a
            window in which the detector fires).
        detect_after: time after a contact's end in which an alarm still detects it [s]
            (10 / K_I of the momentum residual: 0.2 s at 50 1/s).
        settle: time after a contact's end left out of the false-alarm count [s]: the
            residuals' decay and the arm's recovery (the report's gains give the 3R a
            closed-loop pole at K_P / K_D = 3 rad/s; residual alarms from the
            released arm's transient follow for about a second).
        start_margin: no contact starts before this time [s].
        chunk: runs per chunk (one batch of the engine, one task of the cluster).
        torque_floor: the floor of the torque level that scales ``r_scaled``'s thresholds, as a
            fraction of each joint's effort limit (:func:`torque_level`).
    """

    robot: str = REPORT_ROBOT
    case: str = "torque-noise"
    runs: int = 100
    duration: float = 10.0
    seed: int = 0
    contacts: str = "random"
    target_false_alarms_per_hour: float = 1.0
    detectors: tuple[str, ...] = ("sigma", "r", "r_total", "r_scaled", "any(sigma,r)")
    magnitude: tuple[float, float] = (5.0, 40.0)
    profiles: tuple[str, ...] = CONTACT_PROFILES
    pulse_duration: tuple[float, float] = (0.02, 0.1)
    hold_duration: tuple[float, float] = (0.3, 1.5)
    contacts_per_run: int = 1
    motion: str = "auto"
    amplitude: float = 0.5
    segment: tuple[float, float] = (1.0, 2.5)
    window: float = 0.25
    detect_after: float = 0.2
    settle: float = 1.0
    start_margin: float = 0.5
    chunk: int = 50
    torque_floor: float = 0.01

    def __post_init__(self) -> None:
        from .detectors import parse_detector

        if self.case not in SCENARIOS:
            raise ParameterError("case", self.case, f"unknown case; known: {sorted(SCENARIOS)}")
        if self.contacts not in ("random", "none"):
            raise ParameterError("contacts", self.contacts, "must be 'random' or 'none'")
        if self.motion not in MOTIONS:
            raise ParameterError("motion", self.motion, f"must be one of {MOTIONS}")
        if self.motion == "report" and self.robot != REPORT_ROBOT:
            raise ParameterError("motion", self.motion, f"the report's path needs the {REPORT_ROBOT!r} robot")
        if int(self.runs) != self.runs or self.runs < 1:
            raise ParameterError("runs", self.runs, "must be a whole number >= 1")
        if int(self.chunk) != self.chunk or self.chunk < 1:
            raise ParameterError("chunk", self.chunk, "must be a whole number >= 1")
        for name in ("duration", "window", "target_false_alarms_per_hour", "torque_floor"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ParameterError(name, getattr(self, name), "must be a positive number")
        for name in ("magnitude", "pulse_duration", "hold_duration", "segment"):
            lo, hi = (float(x) for x in getattr(self, name))
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
                raise ParameterError(name, getattr(self, name), "must be a range 0 < low <= high")
        for p in self.profiles:
            if p not in CONTACT_PROFILES:
                raise ParameterError("profiles", p, f"unknown profile; known: {CONTACT_PROFILES}")
        if not self.profiles:
            raise ParameterError("profiles", self.profiles, "needs at least one profile")
        if int(self.contacts_per_run) != self.contacts_per_run or self.contacts_per_run < 1:
            raise ParameterError("contacts_per_run", self.contacts_per_run, "must be a whole number >= 1")
        slot = (self.duration - self.start_margin) / self.contacts_per_run
        if not (0.0 <= self.detect_after <= self.settle):
            raise ParameterError("detect_after", self.detect_after, f"must be between 0 and settle ({self.settle:g} s)")
        need = min(self.pulse_duration[0], self.hold_duration[0]) + self.settle
        if self.contacts == "random" and slot < need:
            raise ParameterError(
                "duration", self.duration,
                f"leaves {slot:g} s per contact; a contact and its settling need at least {need:g} s",
            )
        for d in self.detectors:
            parse_detector(d)

    @property
    def motion_kind(self) -> str:
        """``"report"`` or ``"random"``."""
        if self.motion == "auto":
            return "report" if self.robot == REPORT_ROBOT else "random"
        return self.motion

    @property
    def simulations(self) -> int:
        """Simulated runs: twins and contact runs."""
        return self.runs * (2 if self.contacts == "random" else 1)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CampaignConfig:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@dataclass(frozen=True)
class ContactDraw:
    """One random contact.

    Attributes:
        label: ``c0``, ``c1``, ... within the run.
        link: the frame the point is fixed to; joint: its joint (1-based).
        offset: the point in the link frame's axes [m]; normal: its outward normal there.
        force: the force in world axes [N] (into the surface at the onset).
        magnitude: its norm [N]; profile: one of :data:`CONTACT_PROFILES`.
        start, end: the interval [s].
    """

    label: str
    link: str
    joint: int
    offset: tuple[float, float, float]
    normal: tuple[float, float, float]
    force: tuple[float, float, float]
    magnitude: float
    profile: str
    start: float
    end: float

    def point_force(self) -> PointForce:
        """The :class:`~elasticjoint.simulation.point_forces.PointForce` the plant feels."""
        return PointForce(
            self.link, self.force, self.start, self.end, offset=self.offset,
            profile="ramp" if self.profile == "ramp" else "constant", label=self.label,
        )


@dataclass(frozen=True)
class RunDraw:
    """Run ``index`` of a campaign as data.

    Attributes:
        index: the run's number.
        noise_seed: the sensor seed (the twin shares it).
        trajectory: the desired joint trajectory.
        contacts: the run's contacts (empty with ``contacts="none"``).
    """

    index: int
    noise_seed: int
    trajectory: Any
    contacts: tuple[ContactDraw, ...]


def run_seeds(seed: int, index: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence, int]:
    """The motion and contact seed sequences and the sensor seed of run ``index``."""
    motion = np.random.SeedSequence(int(seed), spawn_key=(int(index), 0))
    contact = np.random.SeedSequence(int(seed), spawn_key=(int(index), 1))
    noise = np.random.SeedSequence(int(seed), spawn_key=(int(index), 2))
    return motion, contact, int(noise.generate_state(1, np.uint32)[0])


# -------------------------------------------------------------- per-process cache
_CACHE: dict[tuple, Any] = {}


def _cached(key: tuple, make: Any) -> Any:
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def campaign_robot(name: str, expect: str | None = None) -> ElasticRobot:
    """The robot, loaded once per process.

    With ``expect``, the digest of :func:`~.integrity.robot_identity` the campaign was started
    with: a robot loaded before its files changed is loaded again (with its surfaces), and a
    robot that still differs (other files on this machine) is refused.

    Raises:
        ModelError: with ``expect``, the robot's files here are not those the campaign was started with.
    """
    robot = _cached(("robot", name), lambda: load_robot(name))
    if expect is None:
        return robot
    from .integrity import robot_identity

    digest = _cached(("identity", name), lambda: robot_identity(robot)["sha256"])
    if digest != expect:
        for key in [k for k in _CACHE if k[0] in ("robot", "surfaces", "identity") and k[1] == name]:
            del _CACHE[key]
        robot = _cached(("robot", name), lambda: load_robot(name))
        digest = _cached(("identity", name), lambda: robot_identity(robot)["sha256"])
        if digest != expect:
            import socket

            raise ModelError(
                f"robot {name!r} on host {socket.gethostname()} is not the robot the campaign was started with "
                f"(content sha256 {digest[:12]}... here, {expect[:12]}... there): its URDF, sidecar, meshes or "
                "parameters differ on this machine", name,
            )
    return robot


def campaign_surfaces(name: str) -> LinkSurfaces:
    """The robot's collision surfaces, built once per process."""
    return _cached(("surfaces", name), lambda: LinkSurfaces(campaign_robot(name)))


def base_scenario(config: CampaignConfig) -> Scenario:
    """The case's settings on the campaign's robot, without contacts or phases.

    The monitors are the detectors' signals only: ``sigma`` (no logged
    variants), the link momentum residual ``r`` and the total one ``r_total``.
    """
    case = SCENARIOS[config.case]
    monitor = replace(case.monitor, variants=())
    s = case.with_(
        name=f"campaign-{config.case}", duration=float(config.duration), contacts=ContactSchedule(), phases=(),
        monitor=monitor, robot=config.robot,
    )
    if config.robot != REPORT_ROBOT:
        # another robot: its sidecar's friction and torque limits, gains sized for it; the momentum
        # thresholds are placeholders (a campaign calibrates its own)
        s = s.with_(
            plant_friction="robot", gains=None, torque_limit="robot",
            monitor=replace(monitor, momentum=replace(monitor.momentum, thresholds=(0.5,))),
        )
    if not isinstance(s.monitor.momentum, MomentumSettings) or not s.monitor.momentum.enabled:
        raise ParameterError("case", config.case, "a campaign needs the momentum residuals enabled")
    return s


def torque_level(config: CampaignConfig, robot: ElasticRobot) -> TorqueLevel:
    """The torque-level monitor of the campaign's runs (``r_scaled``'s thresholds follow it): the momentum
    residual's gain, a floor of ``config.torque_floor`` times each joint's URDF effort limit.

    Raises:
        ParameterError: a joint without an effort limit (the floor would be zero).
    """
    effort = np.asarray(robot.model.effortLimit, dtype=float)[: robot.n]
    for j, e in enumerate(effort):
        if not (math.isfinite(e) and e > 0.0):
            raise ParameterError("robot", config.robot, f"joint {robot.joint_names[j]!r} has effort limit {e:g}: "
                                 "the torque level's floor is a fraction of it (r_scaled needs it > 0)")
    gain = base_scenario(config).monitor.momentum.gain
    return TorqueLevel(robot.n, gain, config.torque_floor * effort, name=LEVEL_SIGNAL)


def _report_trajectory(config: CampaignConfig, control_period: float) -> Any:
    def make() -> Any:
        periods = int(round(config.duration / control_period))
        return report_joint_trajectory(np.arange(periods + 1) * control_period, order=2)

    return _cached(("report-path", float(config.duration), float(control_period)), make)


def _random_trajectory(config: CampaignConfig, robot: ElasticRobot, rng: np.random.Generator, period: float) -> Any:
    lo, hi = robot.model.lowerPositionLimit.copy(), robot.model.upperPositionLimit.copy()
    margin = np.minimum(0.1, 0.1 * (hi - lo))
    lo, hi = lo + margin, hi - margin
    centre = 0.5 * (lo + hi)
    low = np.maximum(lo, centre - config.amplitude)
    high = np.minimum(hi, centre + config.amplitude)
    times = [0.0]
    while times[-1] < config.duration:
        times.append(times[-1] + float(rng.uniform(*config.segment)))
    waypoints = rng.uniform(low, high, size=(len(times), robot.n))
    return joint_trajectory(waypoints, times, period=period, duration=config.duration, law="quintic", robot=robot)


def _inward(rng: np.random.Generator, normal_world: np.ndarray) -> np.ndarray:
    """A direction uniform on the hemisphere pointing into the surface."""
    u = rng.standard_normal(3)
    u /= np.linalg.norm(u)
    return -u if u @ normal_world > 0.0 else u


def _contacts(config: CampaignConfig, rng: np.random.Generator, trajectory: Any, robot: ElasticRobot) -> tuple[ContactDraw, ...]:
    surfaces = campaign_surfaces(config.robot)
    model = robot.model
    data = model.createData()
    k = int(config.contacts_per_run)
    slot = (config.duration - config.start_margin) / k
    t = np.asarray(trajectory.t)
    out = []
    for j in range(k):
        s0 = config.start_margin + j * slot
        profile = config.profiles[int(rng.integers(len(config.profiles)))]
        span = config.pulse_duration if profile == "pulse" else config.hold_duration
        longest = slot - config.settle - 3e-3
        dur = max(round(min(float(rng.uniform(*span)), longest), 3), 1e-3)
        latest = s0 + slot - config.settle - dur - 2e-3
        start = float(rng.uniform(s0, max(s0, latest)))
        start = math.floor(start * 1e3) / 1e3 + 5e-4  # between two control instants: the open interval is unambiguous
        end = start + dur
        point = surfaces.draw(rng)
        q = np.asarray(trajectory.q[min(int(round(start / (t[1] - t[0]))), t.size - 1)])
        pin.framesForwardKinematics(model, data, q)
        R = data.oMf[robot.frame_id(point.link)].rotation
        direction = _inward(rng, R @ np.asarray(point.normal))
        magnitude = float(rng.uniform(*config.magnitude))
        force = tuple(float(x) for x in magnitude * direction)
        out.append(ContactDraw(f"c{j}", point.link, point.joint, point.offset, point.normal, force,  # type: ignore[arg-type]
                               magnitude, profile, start, end))
    return tuple(out)


def draw_run(config: CampaignConfig, index: int) -> RunDraw:
    """Run ``index``: its motion, its contacts and its sensor seed (see the module docstring)."""
    if not (0 <= int(index) < config.runs):
        raise ParameterError("index", index, f"must be a run of the campaign (0 .. {config.runs - 1})")
    robot = campaign_robot(config.robot)
    s = base_scenario(config)
    motion_ss, contact_ss, noise_seed = run_seeds(config.seed, index)
    if config.motion_kind == "report":
        traj = _report_trajectory(config, s.control_period)
    else:
        traj = _random_trajectory(config, robot, np.random.default_rng(motion_ss), s.control_period)
    contacts = () if config.contacts == "none" else _contacts(config, np.random.default_rng(contact_ss), traj, robot)
    return RunDraw(int(index), noise_seed, traj, contacts)


def run_scenario_of(config: CampaignConfig, draw: RunDraw, *, twin: bool) -> Scenario:
    """The scenario of a draw: with its contacts, or (``twin=True``) without them."""
    s = base_scenario(config)
    contacts = ContactSchedule(()) if twin else ContactSchedule(c.point_force() for c in draw.contacts)
    return s.with_(
        name=f"{s.name}-{draw.index}{'-twin' if twin else ''}",
        sensors=replace(s.sensors, seed=draw.noise_seed),
        contacts=contacts,
        trajectory=draw.trajectory,
        metadata={"run": draw.index, "twin": twin},
    )
