"""Tests of elasticjoint.experiments: the report's experiments (section 5) and their summaries.

The ideal case (5.1, plant 10 kHz, monitor 1 kHz) is run once per session
(tests/_runs.py); the noisy cases (5.2.1, 5.2.2) over their first 7 s.
Numbers measured on the ideal case, max |sigma| outside contacts and the
settling window 5/k_sigma after each: A 5.2e-5 W, C 7.3e-3 W, E 1.2e-3 W,
FG 8.3e-3 W, H 1.2e-3 W.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _runs import EPS, K_SIGMA, SHORT, encoder_noise_run, ideal_run, torque_noise_run

from elasticjoint import ParameterError
from elasticjoint.experiments import (
    CASE_GROUPS,
    PHASES,
    SCENARIOS,
    ContactSummary,
    MomentumSummary,
    PhaseSummary,
    expand_cases,
    run_scenario,
    run_scenarios,
)
from elasticjoint.experiments.evaluation import quiet_mask, summarize_phases

QUIET_PHASES = ("A", "C", "E", "FG", "H")
SETTLE = 5.0 / K_SIGMA


def contact(label):
    return next(c for c in SCENARIOS["ideal"].contacts if c.label == label)


def acting_or_settling(t, label):
    c = contact(label)
    return (t > c.start) & (t <= c.end + SETTLE)


# ------------------------------------------------------------------ the cases
def test_cases_and_phases_are_the_reports():
    assert list(SCENARIOS)[:4] == ["ideal", "encoder-noise", "torque-noise", "no-friction-model"]
    assert CASE_GROUPS["friction-sweep"] == tuple(f"friction-sweep-{v}" for v in ("0.8", "2", "5", "10"))
    ideal = SCENARIOS["ideal"]
    assert (ideal.plant_step, ideal.control_period, ideal.duration, ideal.plant_friction) == (1e-4, 1e-3, 30.0, 0.0)
    assert (ideal.monitor.gain, ideal.monitor.threshold) == (K_SIGMA, EPS)
    assert ideal.sensors.is_ideal
    assert ideal.monitor.settling_time == pytest.approx(SETTLE)
    assert [(p.letter, p.start, p.end, p.contact) for p in PHASES] == [
        ("A", 0, 3, None), ("B", 3, 6, "B"), ("C", 6, 12, None), ("D", 12, 16, "D"), ("E", 16, 18, None),
        ("F", 18, 23, "F"), ("FG", 23, 26, None), ("G", 26, 29, "G"), ("H", 29, 30, None),
    ]
    assert SCENARIOS["encoder-noise"].sensors.link_encoder == 1e-3
    assert SCENARIOS["torque-noise"].sensors.torque == 1e-2
    assert {SCENARIOS[n].plant_friction for n in ("encoder-noise", "torque-noise", "no-friction-model")} == {0.8}


def test_expand_cases():
    assert expand_cases(["ideal", "friction-sweep", "ideal"]) == ["ideal", *CASE_GROUPS["friction-sweep"]]
    assert expand_cases(["all"]) == list(SCENARIOS)
    with pytest.raises(ParameterError, match="nope"):
        expand_cases(["nope"])


def test_run_scenario_refuses_an_unknown_name():
    """run_scenario("nope") raises the project's ParameterError naming the case (like
    expand_cases), not a bare KeyError."""
    with pytest.raises(ParameterError, match="nope"):
        run_scenario("nope")


def test_quiet_mask_leaves_out_contacts_and_the_settling_time():
    t = np.round(np.arange(30001) * 1e-3, 9)
    quiet = quiet_mask(t, SCENARIOS["ideal"].contacts, SCENARIOS["ideal"].monitor.settling_time)
    at = dict(zip(t.tolist(), quiet.tolist(), strict=True))
    assert at[3.0] and not at[3.001] and not at[6.0] and not at[6.005] and at[6.006]
    assert at[12.0] and not at[16.005] and at[16.006] and not at[23.005] and at[23.006] and at[30.0]
    assert np.count_nonzero(~quiet) == 3005 + 4005 + 5005 + 3005


# ------------------------------------------------------------------ the ideal case
@pytest.mark.parametrize("phase", QUIET_PHASES)
def test_ideal_sigma_is_small_in_every_phase_without_contact(phase):
    """Ideal case: max |sigma| < 0.05 W in each phase without contact, outside the settling
    window 5/k_sigma after each contact ends (measured at most 8.3e-3 W, in FG)."""
    run = ideal_run()
    t, sigma = run.result.t, run.result.signals["sigma"]
    ph = next(p for p in PHASES if p.letter == phase)
    in_phase = (t >= ph.start) & ((t < ph.end) if ph.end < 30.0 else (t <= ph.end))
    mask = in_phase & quiet_mask(t, run.scenario.contacts, run.scenario.monitor.settling_time)
    assert mask.sum() >= (ph.end - ph.start) * 1000 - 6
    worst = np.max(np.abs(sigma[mask]))
    assert worst < 0.05
    assert run.phases[phase].max_abs_sigma_quiet == pytest.approx(worst, rel=1e-12)


def test_ideal_sigma_is_small_outside_contacts_over_the_whole_run():
    run = ideal_run()
    quiet = quiet_mask(run.result.t, run.scenario.contacts, run.scenario.monitor.settling_time)
    assert np.max(np.abs(run.result.signals["sigma"][quiet])) < 0.05


def test_tool_tip_contact_B_is_detected_within_5_ms():
    """The first |sigma| > 2 W after the contact starts at 3 s is at t <= 3.005 s (measured 3.002 s)."""
    run = ideal_run()
    t, sigma = run.result.t, run.result.signals["sigma"]
    assert not np.any(np.abs(sigma[t <= 3.0]) > EPS)
    first = t[np.flatnonzero((np.abs(sigma) > EPS) & (t > 3.0))[0]]
    assert 3.0 < first <= 3.005
    assert run.phases["B"].first_detection == pytest.approx(first)
    assert np.max(np.abs(sigma[acting_or_settling(t, "B")])) > 7.0  # ~ 8.0 W peak


@pytest.mark.parametrize("label", ["D", "G"])
def test_contacts_at_rest_and_orthogonal_to_the_motion_are_not_detected(label):
    """Contact D (12-16 s, robot at rest) and G (26-29 s, force along z while the tip moves in
    the xy plane) do (almost) no work, q_dot^T tau_ext ~ 0 (eq. 14), so the energy residual
    cannot see them: |sigma| <= eps while they act and during the settling after them.
    This is the method's known limit (report, section 3), not a fault.

    The force is there (|tau_ext| ~ 9 Nm); sigma shows only the work of the arm yielding
    to it at onset (the soft motor PD lets it move), 1.32 W (D) and 1.35 W (G) at most.
    """
    run = ideal_run()
    res = run.result
    t, sigma = res.t, res.signals["sigma"]
    window = acting_or_settling(t, label)
    c = contact(label)
    acting = (t > c.start) & (t < c.end)
    assert np.min(np.linalg.norm(res.tau_ext[acting], axis=1)) > 5.0  # 9.1 Nm (D), 8.5 Nm (G) at least
    assert np.max(np.abs(sigma[window])) <= EPS
    assert np.max(np.abs(sigma[window])) < 1.5
    # the external power is what is small, not the force: after the first second of the
    # contact |dq^T tau_ext| < 0.2 W (measured 0.03 W for D, 0.07 W for G)
    power = np.sum(res.dq * res.tau_ext, axis=1)
    later = (t > c.start + 1.0) & (t < c.end)
    assert np.max(np.abs(power[later])) < 0.2
    assert run.phases[label].detected is False
    assert run.phases[label].first_detection is None


def test_ramp_contact_F_is_detected_after_the_line_motion_starts():
    """The ramp F grows from 18 s while the robot rests; it does no work until the line
    motion starts at 20 s, and sigma crosses eps about 1.5 s later (report: ~1.5 s).
    Measured first detection 21.503 s."""
    run = ideal_run()
    t, sigma = run.result.t, run.result.signals["sigma"]
    above = np.abs(sigma) > EPS
    first = t[np.flatnonzero(above & acting_or_settling(t, "F"))[0]]
    assert first > 20.0
    assert 21.0 < first < 22.5
    assert np.max(np.abs(sigma[(t > 18.0) & (t < 20.0)])) < 0.5
    assert run.phases["F"].first_detection == pytest.approx(first)
    assert run.phases["F"].detection_delay == pytest.approx(first - 18.0)


def test_ideal_summary():
    run = ideal_run()
    summary = run.summary()
    assert summary["contacts_detected"] == ["B", "F"]
    assert summary["contacts_detected_count"] == "2/4"
    assert summary["false_positive_time"] == 0.0
    for phase in QUIET_PHASES:
        row = summary["phases"][phase]
        assert row["false_positive_time"] == 0.0
        assert row["detected"] is False
    assert summary["phases"]["B"]["detection_delay"] <= 0.005
    assert summary["phases"]["B"]["detected"] is True
    assert summary["event_counts"] == {"sigma": 2}
    starts = [e["start"] for e in summary["events"]["sigma"]]
    assert starts == pytest.approx([3.002, 21.503], abs=1.5e-3)
    assert summary["parameters"]["monitor"]["gain"] == K_SIGMA
    assert len(summary["parameters"]["contacts"]) == 4
    collision = run.result.columns["collision"]
    np.testing.assert_array_equal(collision, np.abs(run.result.signals["sigma"]) > EPS)


def test_summarize_phases_counts_false_positives_outside_settling():
    """A synthetic sigma: 3 W during 1.0-1.1 s (phase A) is 0.1 s of false positives; a spike
    just after contact B ends (inside 5/k_sigma) is not; one during B is its detection."""
    s = SCENARIOS["ideal"]
    t = np.arange(30001) * 1e-3
    sigma = np.zeros(t.size)
    sigma[1000:1100] = 3.0
    sigma[6003] = -5.0  # 6.003 s, settling after B
    sigma[4000] = 2.5  # 4.0 s, during B
    phases = summarize_phases(t, sigma, s)
    assert phases["A"].false_positive_time == pytest.approx(0.1)
    assert phases["A"].detected is True and phases["A"].first_detection == pytest.approx(1.0)
    assert phases["C"].false_positive_time == 0.0 and phases["C"].max_abs_sigma == 5.0
    assert phases["B"].detected is True and phases["B"].first_detection == pytest.approx(4.0)
    assert phases["B"].detection_delay == pytest.approx(1.0)
    assert phases["D"].detected is False and phases["D"].detection_delay is None


# ------------------------------------------------------------------ noise
def test_encoder_noise_gives_more_false_positives_than_torque_noise():
    """Same eps = 2 W: encoder noise (gamma = 0.001) puts sigma above eps for 3.8 s of the
    first 7 s outside contacts, torque-sensor noise (gamma = 0.01, elastic energy from the
    torque sensors) for 0.84 s (report, 5.2.1-5.2.2: encoders are worse)."""
    enc = encoder_noise_run().summary()
    tor = torque_noise_run().summary()
    assert enc["false_positive_time"] > tor["false_positive_time"] > 0.0
    assert enc["false_positive_time"] > 2.0 * tor["false_positive_time"]
    assert enc["phases"]["A"]["false_positive_time"] > tor["phases"]["A"]["false_positive_time"]
    # both still see contact B
    assert enc["phases"]["B"]["detected"] and tor["phases"]["B"]["detected"]


def test_torque_noise_does_not_reach_the_encoder_based_residual():
    """The variant sigma_encoders (the report's model: elastic energy from the encoders) is
    as quiet as the ideal case in the torque-noise case: < 0.05 W outside contacts."""
    run = torque_noise_run()
    variant = run.summary()["variants"]["sigma_encoders"]
    assert variant["max_abs_quiet"] < 0.05
    assert variant["false_positive_time"] == 0.0


@pytest.mark.parametrize("name", ["encoder-noise", "torque-noise"])
def test_same_seed_same_numbers_other_seed_differs(name):
    s = SCENARIOS[name].with_(duration=0.2)
    a, b = run_scenario(s).result, run_scenario(s).result
    for field in ("q", "theta", "dq", "dtheta", "tau_m", "tau_J", "energy"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    np.testing.assert_array_equal(a.signals["sigma"], b.signals["sigma"])
    # the same draws as the longer cached run of the same case
    longer = (encoder_noise_run() if name == "encoder-noise" else torque_noise_run()).result
    assert longer.t.size == int(SHORT * 1000) + 1
    np.testing.assert_array_equal(a.signals["sigma"], longer.signals["sigma"][: a.t.size])
    other = run_scenario(s.with_(sensors=dataclasses.replace(s.sensors, seed=s.sensors.seed + 100))).result
    assert np.max(np.abs(other.signals["sigma"] - a.signals["sigma"])) > 0.1


# ------------------------------------------------------------------ the one runner
def assert_same_run(a, b):
    """Two runs of the same scenario agree: arrays to round-off (the engine may batch), summaries alike."""
    assert b.name == a.name and b.scenario == a.scenario
    for name in ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext", "energy"):
        np.testing.assert_allclose(getattr(b.result, name), getattr(a.result, name), rtol=0, atol=1e-9, err_msg=name)
    assert set(b.result.signals) == set(a.result.signals)
    for k, v in a.result.signals.items():
        np.testing.assert_allclose(b.result.signals[k], v, rtol=0, atol=1e-8, err_msg=k)
    assert set(b.result.columns) == set(a.result.columns)
    for k, v in a.result.columns.items():
        np.testing.assert_allclose(np.asarray(b.result.columns[k], float), np.asarray(v, float),
                                   rtol=1e-9, atol=1e-9, err_msg=k)
    assert b.result.metadata == a.result.metadata
    sa, sb = a.summary(), b.summary()
    for key in ("wall_time", "real_time_factor"):
        sa.pop(key), sb.pop(key)
    assert_alike(sb, sa)


def assert_alike(x, y, where="summary"):
    if isinstance(y, dict):
        assert isinstance(x, dict) and x.keys() == y.keys(), where
        for k in y:
            assert_alike(x[k], y[k], f"{where}/{k}")
    elif isinstance(y, list):
        assert isinstance(x, list) and len(x) == len(y), where
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            assert_alike(u, v, f"{where}[{i}]")
    elif isinstance(y, float) and not isinstance(x, bool):
        assert x == pytest.approx(y, rel=1e-9, abs=1e-9), where
    else:
        assert x == y, where


@pytest.fixture()
def spec_calls(monkeypatch):
    """The spec lists passed to simulate_runs by the runner (which still runs them)."""
    import elasticjoint.experiments.run as run_module

    calls = []
    real = run_module.simulate_runs

    def recording(specs, *, progress=False):
        calls.append(list(specs))
        return real(specs, progress=progress)

    monkeypatch.setattr(run_module, "simulate_runs", recording)
    return calls


def test_run_scenarios_equals_run_scenario_one_by_one(spec_calls):
    """Three 2 s variants (noise seeds, frictions) in one simulate_runs call, on one shared
    Pinocchio model (so the engine may batch them), equal the same scenarios run alone."""
    torque = SCENARIOS["torque-noise"].with_(duration=2.0)
    variants = [
        SCENARIOS["ideal"].with_(duration=2.0),
        torque,
        torque.with_(sensors=dataclasses.replace(torque.sensors, seed=7), plant_friction=2.0),
    ]
    together = run_scenarios(variants)
    assert len(spec_calls) == 1 and len(spec_calls[0]) == 3
    assert len({id(spec.robot.model) for spec in spec_calls[0]}) == 1
    alone = [run_scenario(s) for s in variants]
    assert len(spec_calls) == 4
    for a, b in zip(alone, together, strict=True):
        assert_same_run(a, b)
    # the variants differ from each other: the seeds and frictions reached the plant and sensors
    assert np.max(np.abs(together[1].result.signals["sigma"] - together[2].result.signals["sigma"])) > 0.1
    assert together[2].scenario.plant_friction == 2.0


def test_run_scenarios_on_the_report_cases_shortened(spec_calls):
    """Every preset over 3.5 s (phase A and the start of contact B), names or objects, in order."""
    cases = [SCENARIOS[n].with_(duration=3.5) for n in SCENARIOS]
    together = run_scenarios(cases)
    assert len(spec_calls) == 1 and [s.metadata["scenario"] for s in spec_calls[0]] == list(SCENARIOS)
    assert [r.name for r in together] == list(SCENARIOS)
    for case, b in zip(cases, together, strict=True):
        assert_same_run(run_scenario(case), b)
        assert b.phases["B"].detected  # contact B starts at 3 s and is seen in every case


def test_summaries_are_typed_records_of_summary_json():
    run = ideal_run()
    b = run.phases["B"]
    assert isinstance(b, PhaseSummary) and b.letter == "B" and b.detected is True
    assert b.to_dict() == run.summary()["phases"]["B"] and b["detection_delay"] == b.detection_delay
    assert "time_detected" not in run.phases["A"].to_dict() and "time_detected" in b.to_dict()
    contacts = {c.label: c for c in run.contacts}
    assert list(contacts) == ["B", "D", "F", "G"] and all(isinstance(c, ContactSummary) for c in contacts.values())
    # the per-contact and the per-phase energy detections agree (the same window)
    for label, c in contacts.items():
        assert c.detected == run.phases[label].detected
        assert c.first_detection == run.phases[label].first_detection
    assert run.contact("B") is contacts["B"]
    with pytest.raises(ParameterError, match="Z"):
        run.contact("Z")
    assert isinstance(run.momentum, MomentumSummary)
    assert run.summary()["momentum"] == run.momentum.to_dict()
    assert run.summary()["contacts"] == [c.to_dict() for c in run.contacts]


def test_the_report_path_needs_the_3r_elbow():
    with pytest.raises(ParameterError, match="give a trajectory"):
        run_scenario(SCENARIOS["ideal"].with_(robot="panda", duration=0.1))


def test_a_trajectory_must_cover_the_duration():
    from elasticjoint.trajectories import joint_trajectory

    q0 = np.array([np.pi / 2, -0.8230, 1.9823])
    traj = joint_trajectory([q0, q0 + 0.1], [0.0, 0.5])
    with pytest.raises(ParameterError, match="duration"):
        run_scenario(SCENARIOS["ideal"].with_(trajectory=traj, duration=1.0))
    run = run_scenario(SCENARIOS["ideal"].with_(trajectory=traj, duration=0.5, phases=()))
    np.testing.assert_allclose(run.result.columns["tip_d_x"][0], run.result.columns["tip_x"][0], atol=1e-3)
    assert run.phases == {} and len(run.contacts) == 4
