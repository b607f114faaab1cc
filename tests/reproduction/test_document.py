"""Tests of elasticjoint.reproduction: the Markdown document from a summary.json's content.

A small handmade summary is enough: the document states the report's claims
beside the measured numbers and flags "differs" where the detection disagrees.
"""

from __future__ import annotations

import copy

import pytest

from elasticjoint.reproduction.document import (
    EXPLANATIONS,
    REPORT_CLAIMS,
    CaseClaims,
    Claim,
    render_reproduction,
    verdict,
    write_reproduction,
)


def phase(start, end, contact=None, *, detected=False, max_abs=0.01, quiet=0.01, first=None, delay=None, fp=0.0):
    return {
        "start": start, "end": end, "contact": contact, "named_by": "report",
        "max_abs_sigma": max_abs, "max_abs_sigma_quiet": quiet, "detected": detected,
        "first_detection": first, "detection_delay": delay, "false_positive_time": fp,
    }


CONTACTS = [
    {"link": "tool_tip", "force": [-30.0, -20.0, 0.0], "start": 3.0, "end": 6.0, "offset": [0.0, 0.0, 0.0],
     "profile": "constant", "label": "B"},
    {"link": "tool_tip", "force": [25.0, -50.0, 0.0], "start": 18.0, "end": 23.0, "offset": [0.0, 0.0, 0.0],
     "profile": "ramp", "label": "F"},
]


def case(title, phases, detected, *, fp=0.0, friction=0.0, sensors=None, variants=None, elastic="encoders"):
    return {
        "title": title, "section": "5.1", "figures": [5, 6],
        "parameters": {
            "duration": 30.0, "plant_step": 1e-4, "control_period": 1e-3, "integrator": "euler",
            "trajectory": "report", "contacts": CONTACTS,
            "plant_friction": friction,
            "sensors": {"link_encoder": 0.0, "motor_encoder": 0.0, "torque": 0.0, **(sensors or {})},
            "monitor": {"gain": 900.0, "threshold": 2.0, "friction": "plant",
                        "friction_sign": "physical", "elastic_energy": elastic},
        },
        "contacts_detected": detected, "contacts_detected_count": f"{len(detected)}/4",
        "false_positive_time": fp, "wall_time": 3.25, "phases": phases, "variants": variants or {},
    }


@pytest.fixture
def summary():
    ideal = {
        "A": phase(0, 3, quiet=5.19e-05, max_abs=5.19e-05),
        # B not detected although the report says it is: must be flagged
        "B": phase(3, 6, "B", detected=False, max_abs=1.5, quiet=None),
        "C": phase(6, 12, quiet=0.00726, max_abs=3.49),
        # D detected although the report says it is not: flagged too
        "D": phase(12, 16, "D", detected=True, max_abs=2.5, first=12.1234, delay=0.1234),
        "F": phase(18, 23, "F", detected=True, max_abs=3.32, first=21.503, delay=3.503),
    }
    noisy = {"A": phase(0, 3, detected=True, max_abs=195.4, quiet=195.4, first=0.001, fp=2.861)}
    torque = {
        "A": phase(0, 3, quiet=3.71, max_abs=3.71, detected=True, first=0.5, fp=0.12),
        "B": phase(3, 6, "B", detected=True, max_abs=9.0, quiet=None, first=3.004, delay=0.004),
    }
    return {
        "generated_by": "elasticjoint test",
        "phase_labels_note": "PHASE NOTE.",
        "cases": {
            "ideal": case("Ideal conditions", ideal, ["D", "F"]),
            "encoder-noise": case("Noise on the position encoders", noisy, [], fp=2.861, friction=0.8,
                                  sensors={"link_encoder": 0.001, "motor_encoder": 0.001}),
            "torque-noise": case("Noise on the torque sensors", torque, ["B"], fp=0.12, friction=0.8,
                                 sensors={"torque": 0.01}, elastic="torque",
                                 variants={"sigma_encoders": {"max_abs": 7.96, "max_abs_quiet": 0.00817,
                                                              "false_positive_time": 0.0}}),
        },
    }


def table_row(text, case_name, letter):
    section = text.split(f"### `{case_name}`", 1)[1]
    return next(line for line in section.splitlines() if line.startswith(f"| {letter} |"))


def test_document_states_the_claims_and_flags_disagreements(summary):
    text = render_reproduction(summary)
    assert text.startswith("# Reproduction of the report's experiments")
    for letter in ("A", "B", "C", "D", "F"):
        assert REPORT_CLAIMS["ideal"][letter][0] in table_row(text, "ideal", letter)
    assert table_row(text, "ideal", "B").rstrip().endswith("| **differs** |")
    assert table_row(text, "ideal", "D").rstrip().endswith("| **differs** |")
    for letter in ("A", "C", "F"):
        row = table_row(text, "ideal", letter)
        assert "agrees" in row and "differs" not in row
    ideal_part = text.split("### `ideal`", 1)[1].split("### `encoder-noise`", 1)[0]
    assert ideal_part.count("**differs**") == 2
    # torque noise: a false positive in A, where the report has the ideal residual
    assert table_row(text, "torque-noise", "A").rstrip().endswith("| **differs** |")
    assert "| `ideal` | 2/4 (D, F) | 0 | 0.01 | A, C, F | B, D |" in text
    assert "| `torque-noise` | 1/4 (B) | 0.12 | 3.71 | B | A |" in text


def test_document_numbers_and_flags_per_cell(summary):
    text = render_reproduction(summary)
    row_f = table_row(text, "ideal", "F")
    assert "| 18-23 | F |" in row_f
    assert "| 3.32 |" in row_f and "| yes |" in row_f and "| 21.503 |" in row_f and "| 3.503 |" in row_f
    row_a = table_row(text, "ideal", "A")
    assert "| 5.19e-05 | 5.19e-05 | no | - | - | 0 |" in row_a
    assert "| - |" in table_row(text, "ideal", "B")  # quiet max None
    assert "| `ideal` | 2/4 (D, F) | 0 |" in text
    assert "| `encoder-noise` | 0/4 (none) | 2.861 | 195.4 |" in text
    assert "PHASE NOTE." in text and "elasticjoint test" in text


def test_claims_without_an_expected_detection_are_not_flagged(summary):
    """The encoder-noise claims (frequent crossings) carry no expected detection: no flag."""
    row = table_row(render_reproduction(summary), "encoder-noise", "A")
    assert REPORT_CLAIMS["encoder-noise"]["A"][0] in row
    assert "agrees" not in row and "differs" not in row


def test_explanations_follow_each_case(summary):
    text = render_reproduction(summary)
    ideal_part = text.split("### `ideal`", 1)[1].split("### `encoder-noise`", 1)[0]
    ideal = summary["cases"]["ideal"]
    for topic in ("solver", "rest", "ramp", "orthogonal"):
        assert EXPLANATIONS[topic]("ideal", ideal, summary) in ideal_part
    encoder = text.split("### `encoder-noise`", 1)[1].split("### `torque-noise`", 1)[0]
    assert EXPLANATIONS["encoder_noise"]("encoder-noise", summary["cases"]["encoder-noise"], summary) in encoder


def test_a_case_the_report_does_not_cover_has_no_claims(summary):
    s = copy.deepcopy(summary)
    s["cases"] = {"custom": copy.deepcopy(summary["cases"]["ideal"])}
    text = render_reproduction(s)
    row = table_row(text, "custom", "B")
    assert "agrees" not in row and "differs" not in row
    assert REPORT_CLAIMS["ideal"]["B"][0] not in text


def test_write_reproduction_creates_the_file(summary, tmp_path):
    path = write_reproduction(summary, tmp_path / "docs" / "REPRODUCTION.md")
    assert path.read_text() == render_reproduction(summary)
    assert path.read_text().endswith("\n")


def test_a_summary_doctored_to_differ_gives_differs_and_its_numbers(summary):
    """Everything the document says about a run comes from the summary: change the run, the text follows."""
    s = copy.deepcopy(summary)
    ideal = s["cases"]["ideal"]["phases"]
    ideal["B"].update(detected=True, first=None, first_detection=3.4217, detection_delay=0.4217)  # late
    ideal["F"].update(first_detection=24.125, detection_delay=6.125)  # 4.125 s after the motion starts
    ideal["C"]["max_abs_sigma_quiet"] = 0.0417
    text = render_reproduction(s)
    row_b = table_row(text, "ideal", "B")
    assert "| 3.4217 |" in row_b and row_b.rstrip().endswith("| **differs** (delay 0.422 s, the report 0 s) |")
    row_f = table_row(text, "ideal", "F")
    assert row_f.rstrip().endswith("| **differs** (delay 4.125 s, the report 1.5 s) |")
    ideal_part = text.split("### `ideal`", 1)[1].split("### `encoder-noise`", 1)[0]
    assert "crosses eps at 24.125 s, 4.125 s after the motion starts; the report says about 1.5 s: **differs**" in ideal_part
    assert "as in the report" not in text
    assert "outside contacts and settling = 0.0417 W, below eps = 2 W" in ideal_part  # the solver note's number
    assert "| `ideal` | 2/4 (D, F) | 0 | 0.0417 | A, C | B, D, F |" in text
    # and the undoctored run agrees on F, with its own numbers
    original = render_reproduction(summary)
    assert "crosses eps at 21.503 s, 1.503 s after the motion starts; the report says about 1.5 s: agrees" in original


def test_explanations_follow_the_measurements(summary):
    s = copy.deepcopy(summary)
    text = render_reproduction(s)
    torque = text.split("### `torque-noise`", 1)[1]
    assert "gamma = 0.01" in torque and "k_sigma = 900 1/s" in torque
    assert "3.71 W, above eps = 2 W" in torque and "sigma_encoders repeats the report's choice: 0.00817 W" in torque
    assert "noise crossings" not in torque  # D and G are not detected here
    encoder = text.split("### `encoder-noise`", 1)[1].split("### `torque-noise`", 1)[0]
    assert "holds here: 195.4 W against 3.71 W" in encoder
    # doctored: D detected with torque noise, encoders quieter than the torque sensors
    s["cases"]["torque-noise"]["contacts_detected"] = ["B", "D"]
    s["cases"]["encoder-noise"]["phases"]["A"]["max_abs_sigma_quiet"] = 1.25
    text = render_reproduction(s)
    assert "Its detections of D (contacts that do little work) are noise crossings" in text
    assert "does not hold here: 1.25 W against 3.71 W" in text
    # the rest explanation reads phase D's measured peak
    assert "during D, max |sigma| = 2.5 W, above eps = 2 W: detected." in text


def test_the_setup_paragraph_comes_from_the_parameters(summary):
    text = render_reproduction(summary)
    assert "Each case runs the 30 s 'report' path with the contacts B [-30, -20, 0] N on tool_tip, 3-6 s; " in text
    assert "F a ramp to [25, -50, 0] N on tool_tip, 18-23 s, plant step 0.0001 s, control and monitor at 1000 Hz." in text
    s = copy.deepcopy(summary)
    for c in s["cases"].values():
        c["parameters"]["plant_step"] = 5e-5
        c["parameters"]["contacts"] = [{**CONTACTS[0], "force": [-31.0, -20.0, 0.0]}]
    text = render_reproduction(s)
    assert "B [-31, -20, 0] N on tool_tip" in text and "plant step 5e-05 s" in text
    assert "at 20000 Hz" in text  # the solver note: the plant rate of the case


def test_cases_are_rendered_as_the_summary_lists_them(summary, monkeypatch):
    """Only the summary's cases; a new case's claims are one REPORT_CLAIMS entry."""
    s = copy.deepcopy(summary)
    del s["cases"]["encoder-noise"]
    text = render_reproduction(s)
    assert "### `encoder-noise`" not in text and "`encoder-noise`" not in text
    s["cases"]["torque-noise-copy"] = copy.deepcopy(summary["cases"]["torque-noise"])
    row_a = table_row(render_reproduction(s), "torque-noise-copy", "A")
    assert "agrees" not in row_a and "differs" not in row_a  # no claims yet
    monkeypatch.setitem(REPORT_CLAIMS, "torque-noise-copy", CaseClaims(
        {"A": Claim("residual as in the ideal case", False), "B": Claim("collision recognised", True)},
        ("torque_noise",),
    ))
    text = render_reproduction(s)
    section = text.split("### `torque-noise-copy`", 1)[1]
    assert table_row(text, "torque-noise-copy", "A").rstrip().endswith("| **differs** |")
    assert table_row(text, "torque-noise-copy", "B").rstrip().endswith("| agrees |")
    assert "sigma_encoders repeats the report's choice" in section


def test_verdict_rules():
    row = {"start": 18.0, "detected": True, "first_detection": 21.6}
    assert verdict(None, row) == ""
    assert verdict(Claim("x", None), row) == ""
    assert verdict(Claim("x", False), row) == "**differs**"
    assert verdict(Claim("x", True), row) == "agrees"
    assert verdict(Claim("x", True, delay=1.5, since=20.0), row) == "agrees"  # 1.6 s, within 0.3 s
    assert verdict(Claim("x", True, delay=1.5, since=20.0, tolerance=0.05), row) == (
        "**differs** (delay 1.6 s, the report 1.5 s)")
    assert verdict(Claim("x", True, delay=3.6), row) == "agrees"  # counted from the phase's start, 18 s
    assert verdict(Claim("x", True, delay=1.0), {**row, "detected": False, "first_detection": None}) == "**differs**"
    assert verdict(Claim("x", False, delay=1.0), {**row, "detected": False, "first_detection": None}) == "agrees"
