"""What a run with compliant bodies ends with: the contact, the reaction, the verdict, the summary row."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..model.robot import ElasticRobot
from ..simulation.result import SimulationResult
from .body_contact import BodyContact
from .classification import Classification, ClassificationRules, classify_run
from .reactions import ReactionController

if TYPE_CHECKING:
    from ..experiments.scenario import Scenario
    from ..experiments.scenario_run import ScenarioRun

__all__ = ["BodyOutcome", "body_contact_row"]


@dataclass(frozen=True)
class BodyOutcome:
    """A body-contact run's contact model (with its statistics), its reaction controller and its verdict.

    Attributes:
        robot: the plant.
        contact: the compliant bodies' contact model after the run (``stats``, ``onset``).
        controller: the reaction controller (``events``), or None for a run without reaction.
        classification: the classified contact, or None if nothing was detected (or no reaction ran).
    """

    robot: ElasticRobot
    contact: BodyContact
    controller: ReactionController | None
    classification: Classification | None


def body_outcome(s: Scenario, robot: ElasticRobot, result: SimulationResult, contact: BodyContact,
                 controller: Any) -> BodyOutcome:
    """The outcome of a finished run of ``s``: its contact, its reaction controller and the classification
    of the main contact from the reaction's momentum residual (the log's ``reaction`` column)."""
    reaction = controller if isinstance(controller, ReactionController) else None
    verdict = None
    if reaction is not None:
        r = result.signals["reaction"][:, 2:]
        verdict = classify_run(robot, result.t, result.q, result.dq, r, reaction.residual.thresholds,
                               s.bodies[0].region, s.classification or ClassificationRules())  # type: ignore[arg-type]
    return BodyOutcome(robot, contact, reaction, verdict)


def body_contact_row(run: ScenarioRun) -> dict[str, Any]:
    """The ``"body_contact"`` row of ``summary.json`` for a run with compliant bodies.

    Raises:
        ParameterError: the run has no compliant bodies.
    """
    from ..errors import ParameterError

    if run.body is None:
        raise ParameterError("run", run.name, "has no compliant bodies (Scenario.bodies)")
    s, outcome = run.scenario, run.body
    body = s.bodies[0]
    st = outcome.contact.stats[0]
    events = outcome.controller.events if outcome.controller is not None else []
    first = events[0] if events else None
    start = st.first_contact
    detection_delay = None if (first is None or start is None) else first.detected - start
    reaction_time = None if (first is None or first.reacted is None) else first.reacted - first.detected
    permissible = float(body.permissible_force)  # type: ignore[arg-type]
    signal = run.result.signals["body"]
    force_at_detection = None
    if first is not None:
        k = int(round(first.detected / s.control_period))
        force_at_detection = float(signal[k, 0])
    onset = outcome.contact.onset[0]
    impact_bound = None if onset is None else onset["speed"] * math.sqrt(onset["mass"] * body.contact_stiffness)
    return {
        "scenario": s.name,
        "reaction": s.reaction,
        "robot": outcome.robot.name,
        "body_region": body.region.name,  # type: ignore[union-attr]
        "contact_kind": s.contact_kind,
        "peak_force": float(st.peak_force),
        "detection_time": detection_delay,
        "reaction_time": reaction_time,
        "contact_duration": float(st.duration),
        "energy_transferred": float(st.peak_work),
        "permissible_force": permissible,
        "within_limit": bool(st.peak_force <= permissible),
        "classified_as": None if outcome.classification is None else outcome.classification.label,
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
