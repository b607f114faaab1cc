"""Reactions inside the control loop: latency, what stop and reflex do to a clamp, the post-collision phase."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elasticjoint import ParameterError
from elasticjoint.bodies import Box, Capsule, Obstacle
from elasticjoint.bodies.outcome import body_contact_row
from elasticjoint.bodies.scenarios import body_scenario, run_body_scenarios
from elasticjoint.experiments import Scenario
from elasticjoint.trajectories.cartesian import TipWaypoints


def _clamp(duration: float = 1.6) -> Scenario:
    hand = Obstacle("hand", Box((0.09, 0.18, 0.03)), (0.0, 0.6, 0.315), region="hand", kind="clamped")
    table = Obstacle("table", Box((0.6, 0.6, 0.04)), (0.0, 0.6, 0.28), stiffness=5e5, damping_ratio=0.0)
    return body_scenario(
        "clamp", "3R presses a hand on a table", "elbow3r", duration, hand, (table,),
        tip=TipWaypoints(((0.0, 0.6, 0.40), (0.0, 0.6, 0.30)), (0.0, 1.5), (math.pi / 2, 0.6, -1.6)), bandwidth=40.0,
    )


@pytest.fixture(scope="module")
def clamp_runs():
    return {r.scenario.reaction: r for r in run_body_scenarios(reactions=("none", "stop", "reflex"), scenarios=[_clamp()])}


def test_reaction_within_two_control_periods(clamp_runs) -> None:
    none, stop = clamp_runs["none"], clamp_runs["stop"]
    ev = stop.body.controller.events[0]
    assert ev.reacted is not None and ev.reacted - ev.detected <= 2 * 1e-3
    k = int(round(ev.detected / 1e-3))
    # the same run up to the detection, another command from the detection instant on
    np.testing.assert_array_equal(stop.result.tau_m[:k], none.result.tau_m[:k])
    assert np.max(np.abs(stop.result.tau_m[k] - none.result.tau_m[k])) > 1e-3
    assert stop.result.signals["reaction"][k, 0] == 1.0  # reacting, logged at the detection sample
    assert none.body.controller.events[0].detected == ev.detected
    row = body_contact_row(stop)
    assert row["reaction_time"] <= 2e-3 and 0.0 < row["detection_time"] < 0.02


def test_stop_and_reflex_halve_the_clamping_force(clamp_runs) -> None:
    peak = {k: r.body.contact.stats[0].peak_force for k, r in clamp_runs.items()}
    assert peak["none"] > 140.0  # without reaction the clamp exceeds the hand's quasi-static limit
    for reaction in ("stop", "reflex"):
        assert peak[reaction] <= 0.5 * peak["none"]
        assert peak[reaction] <= 140.0
    # reflex moves away: the contact ends; stop holds it (still in contact at the end)
    assert clamp_runs["reflex"].body.contact.stats[0].last_contact < clamp_runs["stop"].body.contact.stats[0].last_contact
    assert clamp_runs["stop"].body.contact.stats[0].last_contact == pytest.approx(1.6, abs=2e-3)
    # the verdicts: a rising force while still is a clamp; a held stop is quasi-static
    assert clamp_runs["none"].body.classification.time_course == "clamping"
    assert clamp_runs["none"].body.classification.severity == "severe"
    assert clamp_runs["stop"].body.classification.time_course == "quasi-static"


def test_post_collision_resume_and_abort() -> None:
    from elasticjoint.trajectories import ReportPath

    path = ReportPath()
    p, v = path.evaluate(0.5, 1)
    arm = Obstacle("forearm", Capsule(0.04, 0.25), tuple(p + 0.03 * v / np.linalg.norm(v)), (math.pi / 2, 0, 0),
                   region="forearm", kind="transient")
    s = body_scenario("strike", "3R strikes a free forearm", "elbow3r", 2.0, arm)
    runs = run_body_scenarios(reactions=("stop",), scenarios=[s])
    ev = runs[0].body.controller.events[0]
    assert ev.outcome == "resumed" and ev.cleared - ev.detected >= 0.5
    state = runs[0].result.signals["reaction"][:, 0]
    assert 2.0 in state and state[-1] == 0.0  # resumed the task, back in state "task"
    assert runs[0].body.classification.time_course == "transient"

    from elasticjoint.bodies.reactions import ReactionController
    from elasticjoint.experiments.run import prepare_run
    from elasticjoint.simulation.loop import simulate_runs

    prepared = prepare_run(s.with_(reaction="stop"))
    ctrl = prepared.controller
    ctrl.after = "abort"
    simulate_runs([prepared.spec])
    assert ctrl.events[0].outcome == "aborted" and ctrl.state_name == "aborted"
    with pytest.raises(ParameterError, match="reaction"):
        ReactionController(ctrl.task, "duck")
