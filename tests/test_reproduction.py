"""Tests of elasticjoint.reproduction: the Markdown document from a summary.json's content.

A small handmade summary is enough: the document states the report's claims
beside the measured numbers and flags "differs" where the detection disagrees.
"""

from __future__ import annotations

import copy

import pytest

from elasticjoint.reproduction import EXPLANATIONS, REPORT_CLAIMS, render_reproduction, write_reproduction


def phase(start, end, contact=None, *, detected=False, max_abs=0.01, quiet=0.01, first=None, delay=None, fp=0.0):
    return {
        "start": start, "end": end, "contact": contact, "named_by": "report",
        "max_abs_sigma": max_abs, "max_abs_sigma_quiet": quiet, "detected": detected,
        "first_detection": first, "detection_delay": delay, "false_positive_time": fp,
    }


def case(title, phases, detected, *, fp=0.0, friction=0.0):
    return {
        "title": title, "section": "5.1", "figures": [5, 6],
        "parameters": {
            "plant_friction": friction,
            "monitor": {"gain": 900.0, "threshold": 2.0, "friction": "plant",
                        "friction_sign": "physical", "elastic_energy": "encoders"},
        },
        "contacts_detected": detected, "contacts_detected_count": f"{len(detected)}/4",
        "false_positive_time": fp, "wall_time": 3.25, "phases": phases, "variants": {},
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
    return {
        "generated_by": "elasticjoint test",
        "phase_labels_note": "PHASE NOTE.",
        "cases": {
            "ideal": case("Ideal conditions", ideal, ["D", "F"]),
            "encoder-noise": case("Noise on the position encoders", noisy, [], fp=2.861, friction=0.8),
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
    assert text.count("**differs**") == 2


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
    for topic in ("solver", "rest", "ramp", "orthogonal"):
        assert EXPLANATIONS[topic] in ideal_part
    assert EXPLANATIONS["encoder_noise"] in text.split("### `encoder-noise`", 1)[1]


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
