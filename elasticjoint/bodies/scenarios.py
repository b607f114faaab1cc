"""The body-contact experiments: a robot, a task, a struck body, and each reaction.

A :class:`BodyScenario` is a robot moving along a task (the report's path for
the 3R elbow, or a straight tool-tip path through waypoints) through the
place of a body (:class:`~elasticjoint.bodies.obstacle.Obstacle`), with the
objects around it (a table). :func:`run_body_scenarios` runs every scenario
with every reaction as one :func:`~elasticjoint.simulation.simulate_runs`
call (the runs of one robot are stepped together) and :meth:`BodyRun.row`
summarises a run as a row of ``summary.json``'s ``"body_contact"`` list.

The presets (:func:`body_scenarios`):

* ``elbow3r-forearm``: the report's path (eq. 15, the arc) strikes a free forearm;
* ``elbow3r-hand-clamp``: the 3R's tool moves down onto a hand lying on a table;
* ``panda-head``: the Panda's hand sweeps sideways into a free head (transient
  contact with the head is not permitted: its limit is the quasi-static one);
* ``ur5-hand-clamp``: the UR5's flange moves down onto a hand on a table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.loading import load_robot
from ..model.robot import ElasticRobot
from ..simulation.control import ControlGains, MotorPDController
from ..simulation.gains import motor_pd_gains
from ..simulation.loop import RunSpec, simulate_runs
from ..simulation.result import SimulationResult
from ..trajectories.cartesian import CartesianWaypointPath, cartesian_trajectory
from ..trajectories.report_path import ReportPath, report_joint_trajectory
from .body_contact import BodyContact, ContactLog
from .classification import Classification, ClassificationRules, classify_run
from .obstacle import Box, Capsule, Obstacle, Sphere
from .reactions import REACTIONS, ReactionController, ReactionLog

__all__ = [
    "BodyScenario",
    "BodyRun",
    "body_scenarios",
    "BODY_SCENARIO_NAMES",
    "DEFAULT_REACTIONS",
    "prepare_body_run",
    "run_body_scenarios",
]

#: The reactions every preset runs with.
DEFAULT_REACTIONS = ("none", "stop", "reflex", "float")


@dataclass(frozen=True)
class BodyScenario:
    """A body-contact experiment.

    Attributes:
        name: its key.
        title: one line for plots.
        robot: a catalogue name (:func:`~elasticjoint.model.loading.load_robot`).
        duration: simulated time [s].
        body: the struck body (it has a body region).
        objects: other obstacles (a table).
        waypoints: ``(points (m, 3) [m], times (m,) [s])`` of the tool tip, or None for the report's path.
        q_init: a configuration near the path's start (for its inverse kinematics).
        bandwidth: the motor PD's bandwidth [rad/s] (:func:`~elasticjoint.simulation.gains.motor_pd_gains`),
            or None for the report's gains (150 Nm/rad, 50 Nms/rad).
        thresholds: the momentum residual's ``eps_j`` [Nm].
        plant_step: [s].
        control_period: [s].
        links: the robot links whose collision geometry is tested (None: all that move).
    """

    name: str
    title: str
    robot: str
    duration: float
    body: Obstacle
    objects: tuple[Obstacle, ...] = ()
    waypoints: tuple[tuple[tuple[float, float, float], ...], tuple[float, ...]] | None = None
    q_init: tuple[float, ...] | None = None
    bandwidth: float | None = None
    thresholds: Any = 0.5
    plant_step: float = 1e-4
    control_period: float = 1e-3
    links: tuple[str, ...] | None = None
    rules: ClassificationRules = field(default_factory=ClassificationRules)

    def __post_init__(self) -> None:
        if self.body.region is None:
            raise ParameterError("body", self.body.name, "the struck body needs a body region")

    @property
    def contact_kind(self) -> str:
        """``"transient"`` (the body is free) or ``"clamped"``."""
        return self.body.kind

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The body first, then the objects."""
        return (self.body, *self.objects)


def _table(position: Sequence[float], size: Sequence[float] = (0.6, 0.6, 0.04)) -> Obstacle:
    # a wooden table top: stiff against the hand's 75 N/mm, soft enough for the step check
    return Obstacle("table", Box(tuple(size)), tuple(position), stiffness=5e5, damping_ratio=0.0, color=0x8B6A4E)


def _hand(position: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> Obstacle:
    # a flat hand, palm down: 18 cm long, 9 cm wide, 3 cm thick; pinned on the table
    return Obstacle("hand", Box((0.09, 0.18, 0.03)), tuple(position), tuple(rpy), region="hand", kind="clamped")


@cache
def body_scenarios() -> dict[str, BodyScenario]:
    """The presets, by name (module docstring)."""
    path = ReportPath()
    # the forearm lies across the arc (along y), 4.5 cm ahead of where the tip is due at t = 2 s
    p2 = path.evaluate(2.0, 0)[0]
    v2 = path.evaluate(2.0, 1)[1]
    ahead = p2 + 0.045 * v2 / np.linalg.norm(v2)
    forearm = Obstacle(
        "forearm", Capsule(0.04, 0.25), tuple(ahead), (math.pi / 2, 0.0, 0.0), region="forearm", kind="transient"
    )
    elbow_start = (0.0, 0.6, 0.55)
    panda_tcp = (0.307, -0.25, 0.487)
    ur5_tool = (0.487, 0.109, 0.432)
    presets = (
        BodyScenario(
            "elbow3r-forearm", "3R, report path: the tip strikes a free forearm", "elbow3r", 4.0, forearm,
        ),
        BodyScenario(
            "elbow3r-hand-clamp", "3R: the tool presses a hand against a table", "elbow3r", 4.0,
            _hand((0.0, 0.6, 0.315)),
            (_table((0.0, 0.6, 0.28)),),
            # quickly above the hand, then slowly (at most 6 cm/s) 10 cm down through it
            waypoints=((elbow_start, (0.0, 0.6, 0.42), (0.0, 0.6, 0.32)), (0.3, 1.0, 3.5)),
            q_init=(math.pi / 2, 0.6, -1.6),
            bandwidth=40.0,
        ),
        BodyScenario(
            "panda-head", "Panda: the hand sweeps into a free head", "panda", 3.0,
            Obstacle("head", Sphere(0.09), (0.307, 0.13, 0.50), region="skull_forehead", kind="transient"),
            waypoints=((panda_tcp, (0.307, 0.25, 0.487)), (0.5, 2.5)),
            q_init=(0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
            bandwidth=20.0,
        ),
        BodyScenario(
            "ur5-hand-clamp", "UR5: the flange presses a hand against a table", "ur5", 4.0,
            _hand((0.487, 0.109, 0.315)),
            (_table((0.487, 0.109, 0.28)),),
            waypoints=((ur5_tool, (0.487, 0.109, 0.40), (0.487, 0.109, 0.27)), (0.3, 1.0, 3.5)),
            q_init=(0.0, -1.57, 1.57, -1.57, -1.57, 0.0),
            bandwidth=40.0,
        ),
    )
    return {s.name: s for s in presets}


#: The preset names, in order.
BODY_SCENARIO_NAMES = ("elbow3r-forearm", "elbow3r-hand-clamp", "panda-head", "ur5-hand-clamp")


@dataclass
class BodyRun:
    """One scenario with one reaction: its log, the contact, the controller and the verdict."""

    scenario: BodyScenario
    reaction: str
    robot: ElasticRobot
    result: SimulationResult
    contact: BodyContact
    controller: ReactionController
    classification: Classification | None

    def row(self) -> dict[str, Any]:
        """The ``"body_contact"`` row of ``summary.json`` (module docstring of :mod:`elasticjoint.cli`)."""
        s = self.scenario
        st = self.contact.stats[0]
        events = self.controller.events
        first = events[0] if events else None
        start = st.first_contact
        detection_delay = None if (first is None or start is None) else first.detected - start
        reaction_time = None if (first is None or first.reacted is None) else first.reacted - first.detected
        permissible = float(s.body.permissible_force)  # type: ignore[arg-type]
        signal = self.result.signals["body"]
        force_at_detection = None
        if first is not None:
            k = int(round(first.detected / s.control_period))
            force_at_detection = float(signal[k, 0])
        k_body = s.body.contact_stiffness
        onset = self.contact.onset[0]
        impact_bound = None if onset is None else onset["speed"] * math.sqrt(onset["mass"] * k_body)
        return {
            "scenario": s.name,
            "reaction": self.reaction,
            "robot": self.robot.name,
            "body_region": s.body.region.name,  # type: ignore[union-attr]
            "contact_kind": s.contact_kind,
            "peak_force": float(st.peak_force),
            "detection_time": detection_delay,
            "reaction_time": reaction_time,
            "contact_duration": float(st.duration),
            "energy_transferred": float(st.peak_work),
            "permissible_force": permissible,
            "within_limit": bool(st.peak_force <= permissible),
            "classified_as": None if self.classification is None else self.classification.label,
            "contact_start": start,
            "detected_at": None if first is None else first.detected,
            "force_at_detection": force_at_detection,
            "approach_speed": None if onset is None else onset["speed"],
            "effective_mass": None if onset is None else onset["mass"],
            "impact_bound": impact_bound,
            "peak_time": st.peak_time,
            "episodes": st.episodes,
            "events": len(events),
            "outcome": None if first is None else first.outcome,
        }


def _trajectory(s: BodyScenario, robot: ElasticRobot, periods: int) -> Any:
    times = np.arange(periods + 1) * s.control_period
    if s.waypoints is None:
        return report_joint_trajectory(times)
    points, wtimes = s.waypoints
    pts = np.asarray(points, dtype=float)
    tw = np.asarray(wtimes, dtype=float)
    # at rest at the first point before its time, and after the last one
    pts = np.vstack([pts[:1], pts, pts[-1:]])
    tw = np.concatenate([[0.0], tw, [max(s.duration, tw[-1] + s.control_period)]])
    if tw[1] <= 0.0:
        pts, tw = pts[1:], tw[1:]
    path = CartesianWaypointPath(pts, tw)
    return cartesian_trajectory(robot, path, np.asarray(s.q_init, dtype=float), duration=s.duration,
                                period=s.control_period)


def prepare_body_run(
    s: BodyScenario, reaction: str, robot: ElasticRobot | None = None
) -> tuple[RunSpec, BodyContact, ReactionController, ElasticRobot]:
    """The simulation of ``s`` with ``reaction``: (spec, contact, controller, robot).

    Raises:
        ParameterError: an unknown reaction, or a plant step too large for the contact stiffness.
    """
    if reaction not in REACTIONS:
        raise ParameterError("reaction", reaction, f"must be one of {REACTIONS}")
    robot = robot or load_robot(s.robot)
    periods = int(round(s.duration / s.control_period))
    traj = _trajectory(s, robot, periods)
    q0 = np.asarray(traj.q[0], dtype=float)
    if s.bandwidth is None:
        gains = ControlGains()
    else:
        gains = motor_pd_gains(robot, q0, bandwidth=s.bandwidth, control_period=s.control_period)
    task = MotorPDController(robot, traj, gains)
    controller = ReactionController(task, reaction, thresholds=s.thresholds)
    contact = BodyContact(robot, s.obstacles, links=s.links, plant_step=s.plant_step, q0=q0)
    spec = RunSpec(
        robot=robot,
        duration=s.duration,
        initial_state=robot.equilibrium_state(q0),
        controller=controller,
        external=contact,
        monitors=(ContactLog(contact), ReactionLog(controller)),
        plant_step=s.plant_step,
        control_period=s.control_period,
        metadata={"scenario": s.name, "reaction": reaction, "title": s.title},
    )
    return spec, contact, controller, robot


def run_body_scenarios(
    names: Sequence[str] | None = None,
    reactions: Sequence[str] = DEFAULT_REACTIONS,
    *,
    progress: bool = False,
    scenarios: Sequence[BodyScenario] | None = None,
) -> list[BodyRun]:
    """Run every scenario with every reaction; the runs in scenario-major order.

    Args:
        names: preset names (default: all of :data:`BODY_SCENARIO_NAMES`).
        reactions: the reactions (default :data:`DEFAULT_REACTIONS`).
        progress: progress bars.
        scenarios: scenarios to run instead of presets.
    """
    presets = body_scenarios()
    if scenarios is None:
        chosen = []
        for name in names or BODY_SCENARIO_NAMES:
            if name not in presets:
                raise ParameterError("scenario", name, f"unknown body-contact scenario; known: {sorted(presets)}")
            chosen.append(presets[name])
    else:
        chosen = list(scenarios)
    robots: dict[str, ElasticRobot] = {}
    prepared = []
    for s in chosen:
        robot = robots.setdefault(s.robot, load_robot(s.robot))
        for reaction in reactions:
            prepared.append((s, reaction, *prepare_body_run(s, reaction, robot)))
    results = simulate_runs([p[2] for p in prepared], progress=progress)
    runs = []
    for (s, reaction, _, contact, controller, robot), result in zip(prepared, results, strict=True):
        log = result.signals["reaction"]
        r = log[:, 2:]
        verdict = classify_run(robot, result.t, result.q, result.dq, r, controller.residual.thresholds,
                               s.body.region, s.rules)  # type: ignore[arg-type]
        runs.append(BodyRun(s, reaction, robot, result, contact, controller, verdict))
    return runs
