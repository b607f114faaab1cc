"""The body-contact experiments: a robot, a task, a struck body, and each reaction, as scenarios.

A body-contact experiment is a :class:`~elasticjoint.experiments.scenario.Scenario`
with compliant bodies (``bodies``: the struck body with its ISO/TS 15066 region,
then objects such as a table) and a reaction: it runs through the one runner,
:func:`~elasticjoint.experiments.run.run_scenarios`, like every scenario.
:func:`body_scenario` builds one; :func:`run_body_scenarios` runs presets (or
given scenarios) with every reaction in one call (the runs of one robot are
stepped together); :func:`~elasticjoint.bodies.outcome.body_contact_row`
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
from functools import cache
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..experiments.run import run_scenarios
from ..experiments.scenario import MomentumSettings, MonitorSettings, Scenario
from ..experiments.scenario_run import ScenarioRun
from ..simulation.control import ControlGains
from ..simulation.point_forces import ContactSchedule
from ..trajectories.cartesian import TipWaypoints
from ..trajectories.report_path import ReportPath
from .classification import ClassificationRules
from .obstacle import Box, Capsule, Obstacle, Sphere
from .reactions import REACTIONS

__all__ = ["body_scenario", "body_scenarios", "BODY_SCENARIO_NAMES", "run_body_scenarios"]

#: The reactions every preset runs with.
DEFAULT_REACTIONS = ("none", "stop", "reflex", "float")


def body_scenario(
    name: str,
    title: str,
    robot: str,
    duration: float,
    body: Obstacle,
    objects: Sequence[Obstacle] = (),
    *,
    tip: TipWaypoints | None = None,
    bandwidth: float | None = None,
    thresholds: Any = 0.5,
    plant_step: float = 1e-4,
    control_period: float = 1e-3,
    links: Sequence[str] | None = None,
    rules: ClassificationRules | None = None,
    reaction: str | None = None,
) -> Scenario:
    """A body-contact experiment as a :class:`~elasticjoint.experiments.scenario.Scenario`.

    Args:
        name: its key.
        title: one line for plots.
        robot: a catalogue name (:func:`~elasticjoint.model.loading.load_robot`).
        duration: simulated time [s].
        body: the struck body (it needs a body region).
        objects: other obstacles (a table).
        tip: the tool tip's waypoints, or None for the report's path (the 3R elbow).
        bandwidth: the motor PD's bandwidth [rad/s]
            (:func:`~elasticjoint.simulation.gains.motor_pd_gains`), or None for the report's gains
            (150 Nm/rad, 50 Nms/rad).
        thresholds: the reaction's momentum residual ``eps_j`` [Nm] (one value or one per joint).
        plant_step: [s].
        control_period: [s].
        links: the robot links whose collision geometry is tested (None: all that move).
        rules: the classification's rules (None: the defaults).
        reaction: one of :data:`~elasticjoint.bodies.reactions.REACTIONS`, or None (set it per run with
            ``scenario.with_(reaction=...)``).

    Raises:
        ParameterError: the struck body has no body region.
    """
    if body.region is None:
        raise ParameterError("body", body.name, "the struck body needs a body region")
    eps = tuple(float(x) for x in np.atleast_1d(np.asarray(thresholds, dtype=float)))
    return Scenario(
        name,
        title,
        duration=duration,
        plant_step=plant_step,
        control_period=control_period,
        plant_friction="robot",
        monitor=MonitorSettings(momentum=MomentumSettings(enabled=False, thresholds=eps)),
        gains=ControlGains() if bandwidth is None else None,
        gain_bandwidth=20.0 if bandwidth is None else float(bandwidth),
        contacts=ContactSchedule(()),
        phases=(),
        robot=robot,
        trajectory=tip,
        bodies=(body, *objects),
        body_links=None if links is None else tuple(links),
        reaction=reaction,
        classification=rules or ClassificationRules(),
    )


def _table(position: Sequence[float], size: Sequence[float] = (0.6, 0.6, 0.04)) -> Obstacle:
    # a wooden table top: stiff against the hand's 75 N/mm, soft enough for the step check
    return Obstacle("table", Box(tuple(size)), tuple(position), stiffness=5e5, damping_ratio=0.0, color=0x8B6A4E)


def _hand(position: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> Obstacle:
    # a flat hand, palm down: 18 cm long, 9 cm wide, 3 cm thick; pinned on the table
    return Obstacle("hand", Box((0.09, 0.18, 0.03)), tuple(position), tuple(rpy), region="hand", kind="clamped")


@cache
def body_scenarios() -> dict[str, Scenario]:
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
        body_scenario(
            "elbow3r-forearm", "3R, report path: the tip strikes a free forearm", "elbow3r", 4.0, forearm,
        ),
        body_scenario(
            "elbow3r-hand-clamp", "3R: the tool presses a hand against a table", "elbow3r", 4.0,
            _hand((0.0, 0.6, 0.315)),
            (_table((0.0, 0.6, 0.28)),),
            # quickly above the hand, then slowly (at most 6 cm/s) 10 cm down through it
            tip=TipWaypoints((elbow_start, (0.0, 0.6, 0.42), (0.0, 0.6, 0.32)), (0.3, 1.0, 3.5),
                             (math.pi / 2, 0.6, -1.6)),
            bandwidth=40.0,
        ),
        body_scenario(
            "panda-head", "Panda: the hand sweeps into a free head", "panda", 3.0,
            Obstacle("head", Sphere(0.09), (0.307, 0.13, 0.50), region="skull_forehead", kind="transient"),
            tip=TipWaypoints((panda_tcp, (0.307, 0.25, 0.487)), (0.5, 2.5),
                             (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)),
            bandwidth=20.0,
        ),
        body_scenario(
            "ur5-hand-clamp", "UR5: the flange presses a hand against a table", "ur5", 4.0,
            _hand((0.487, 0.109, 0.315)),
            (_table((0.487, 0.109, 0.28)),),
            tip=TipWaypoints((ur5_tool, (0.487, 0.109, 0.40), (0.487, 0.109, 0.27)), (0.3, 1.0, 3.5),
                             (0.0, -1.57, 1.57, -1.57, -1.57, 0.0)),
            bandwidth=40.0,
        ),
    )
    return {s.name: s for s in presets}


#: The preset names, in order.
BODY_SCENARIO_NAMES = ("elbow3r-forearm", "elbow3r-hand-clamp", "panda-head", "ur5-hand-clamp")


def run_body_scenarios(
    names: Sequence[str] | None = None,
    reactions: Sequence[str] = DEFAULT_REACTIONS,
    *,
    progress: bool = False,
    scenarios: Sequence[Scenario] | None = None,
) -> list[ScenarioRun]:
    """Run every scenario with every reaction, through :func:`~elasticjoint.experiments.run.run_scenarios`;
    the runs in scenario-major order (``run.scenario.reaction`` says which reaction).

    Args:
        names: preset names (default: all of :data:`BODY_SCENARIO_NAMES`).
        reactions: the reactions (default :data:`DEFAULT_REACTIONS`).
        progress: progress bars.
        scenarios: scenarios with bodies to run instead of presets.

    Raises:
        ParameterError: an unknown preset or reaction (before anything runs).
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
    for reaction in reactions:
        if reaction not in REACTIONS:
            raise ParameterError("reaction", reaction, f"must be one of {REACTIONS}")
    return run_scenarios([s.with_(reaction=r) for s in chosen for r in reactions], progress=progress)
