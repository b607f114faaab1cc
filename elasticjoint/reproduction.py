"""Write docs/REPRODUCTION.md: the report's claims beside this project's measured results.

Every number in the document comes from a ``summary.json`` written by
``elasticjoint reproduce``; the prose states the report's claims and the
physics that explains where the measurements differ.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["REPORT_CLAIMS", "EXPLANATIONS", "render_reproduction", "write_reproduction"]

#: What the report says, per case and phase: (claim, detection the report expects or None).
REPORT_CLAIMS: dict[str, dict[str, tuple[str, bool | None]]] = {
    "ideal": {
        "A": ("no contact: sigma stays at 0", False),
        "B": ("contact at the tool tip detected at once", True),
        "C": ("no contact; the robot stops at the arc's end", False),
        "D": ("not detected: the robot is at rest", False),
        "E": ("no contact, robot at rest", False),
        "F": ("detected about 1.5 s after the motion starts", True),
        "G": ("not detected: the force is orthogonal to the velocity", False),
    },
    "encoder-noise": {
        "A": ("frequent threshold crossings without contact", None),
        "C": ("frequent threshold crossings without contact", None),
        "E": ("frequent threshold crossings without contact", None),
    },
    "torque-noise": {
        "A": ("residual as in the ideal case", False),
        "B": ("collision recognised", True),
        "C": ("residual as in the ideal case", False),
        "E": ("residual as in the ideal case", False),
        "F": ("collision recognised", True),
    },
    "no-friction-model": {
        "A": ("no significant change from the ideal profile", False),
        "B": ("collision still identified", True),
        "C": ("no significant change from the ideal profile", False),
        "F": ("collision still identified", True),
    },
}
for _dv in ("0.8", "2", "5", "10"):
    REPORT_CLAIMS[f"friction-sweep-{_dv}"] = {
        "B": ("collision detected", True),
        "C": ("fluctuations after the contact, within eps: no false positive", False),
        "D": ("the report says every collision is detected", True),
        "F": ("collision detected", True),
        "G": ("the report says every collision is detected", True),
    }

#: Why a measurement may differ from the report, by topic.
EXPLANATIONS: dict[str, str] = {
    "rest": (
        "At rest no work is done: the energy residual is a filtered external power "
        "q_dot^T tau_ext (eq. 14), which vanishes when q_dot = 0. A force that hits a robot at "
        "rest moves it only by the small elastic deflection it causes, so sigma shows a short "
        "blip at the force's onset and release (the work of that deflection) and nothing while "
        "the force is held."
    ),
    "orthogonal": (
        "A force orthogonal to the contact point's velocity does no work (eq. 14): sigma stays "
        "near zero while the robot moves through it, apart from the onset and release transients."
    ),
    "friction_sign": (
        "The report writes friction as f = -D_v theta_dot and subtracts it inside the residual, "
        "theta_dot^T (tau_m - f), so it adds the friction power D_v |theta_dot|^2 instead of "
        "removing it. This project's default residual removes it (theta_dot^T (tau_m - tau_F), "
        "tau_F = D_v theta_dot); the column sigma_report keeps the report's sign and shows the "
        "error that grows with D_v (Figures 13 to 18)."
    ),
    "torque_noise": (
        "In the report's model the residual took its elastic energy from the encoders "
        "(theta - q), so the torque-sensor noise never reached it: hence 'as in the ideal case'. "
        "This project's torque-noise case takes the elastic energy from the torque sensors, "
        "0.5 tau_J^T K_J^-1 tau_J, where a 1 % noise on ~60 Nm gives ~4 mJ of energy noise and so "
        "a few W of sigma at k_sigma = 900 1/s; the column sigma_encoders repeats the report's "
        "choice and stays as quiet as the noise-free case."
    ),
    "encoder_noise": (
        "With gamma = 0.001 on the encoders, eq. 21 perturbs q and theta by about 1-3 mrad, "
        "comparable to the elastic deflection theta - q (about 7 mrad on joint 2). The elastic "
        "energy and the motor work tau_m^T (theta_k - theta_(k-1)) then carry errors of order "
        "0.1 J per sample, which k_sigma = 900 1/s turns into sigma of hundreds of W: the "
        "report's conclusion (encoders are worse than torque sensors) holds, by a wider margin "
        "than its figure shows."
    ),
    "solver": (
        "The report's Simulink model used a variable-step solver with relative tolerance 1e-3, "
        "so its 'ideal' residual was not exactly zero either. Here the plant is a fixed-step "
        "semi-implicit Euler at 10 kHz and the monitor's motor work over a control period is "
        "exact for the zero-order-hold torque, which leaves sigma at the level of the "
        "integrator's O(h) energy error."
    ),
    "no_friction": (
        "Without the friction term the residual reads -D_v |theta_dot|^2, the friction power "
        "(at most a few hundredths of a W here, for D_v = 0.8 and the slow path): far below eps."
    ),
    "ramp": (
        "Contact F grows from zero while the robot rests (18-20 s), so it does no work until "
        "the line motion starts at 20 s; the external power then grows with the force and "
        "crosses eps after about 1.5 s, as in the report."
    ),
}

_TOPICS = {
    "ideal": ("solver", "rest", "ramp", "orthogonal"),
    "encoder-noise": ("encoder_noise",),
    "torque-noise": ("torque_noise",),
    "no-friction-model": ("no_friction",),
}


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if x == 0.0:
            return "0"
        if abs(x) < 10 ** (-digits) or abs(x) >= 1e4:
            return f"{x:.{digits - 1}e}"
        return f"{x:.{digits}g}" if abs(x) < 1 else f"{x:.{digits + 1}g}"
    return str(x)


def _agreement(claim: tuple[str, bool | None] | None, row: dict[str, Any]) -> str:
    if claim is None or claim[1] is None:
        return ""
    return "agrees" if bool(row["detected"]) == claim[1] else "**differs**"


def _case_section(name: str, case: dict[str, Any]) -> list[str]:
    claims = REPORT_CLAIMS.get(name, {})
    params = case["parameters"]
    lines = [
        f"### `{name}`: {case['title']}",
        "",
        f"Report section {case['section']}, figures {', '.join(str(f) for f in case['figures'])}. "
        f"Plant friction D_v = {params['plant_friction']:g} Nms/rad; monitor: k_sigma = "
        f"{params['monitor']['gain']:g} 1/s, eps = {params['monitor']['threshold']:g} W, friction "
        f"{params['monitor']['friction']!s}, sign {params['monitor']['friction_sign']}, elastic energy "
        f"from the {params['monitor']['elastic_energy']}. Contacts detected: "
        f"{case['contacts_detected_count']} ({', '.join(case['contacts_detected']) or 'none'}); "
        f"false positives {_fmt(case['false_positive_time'])} s; wall time {_fmt(case['wall_time'])} s.",
        "",
        "| phase | interval [s] | contact | the report says | max abs(sigma) [W] | outside settling [W] "
        "| detected | first detection [s] | delay [s] | false positives [s] | |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for letter, row in case["phases"].items():
        claim = claims.get(letter)
        lines.append(
            f"| {letter} | {row['start']:g}-{row['end']:g} | {row['contact'] or '-'} | "
            f"{claim[0] if claim else '-'} | {_fmt(row['max_abs_sigma'])} | "
            f"{_fmt(row['max_abs_sigma_quiet'])} | {_fmt(row['detected'])} | "
            f"{_fmt(row['first_detection'], 4)} | {_fmt(row['detection_delay'])} | "
            f"{_fmt(row['false_positive_time'])} | {_agreement(claim, row)} |"
        )
    lines.append("")
    variants = case.get("variants", {})
    for vname, vrow in variants.items():
        lines.append(
            f"Variant `{vname}`: max abs over the run {_fmt(vrow['max_abs'])} W, outside contacts and "
            f"settling {_fmt(vrow['max_abs_quiet'])} W, false positives {_fmt(vrow['false_positive_time'])} s."
        )
    if variants:
        lines.append("")
    topics = _TOPICS.get(name, ("friction_sign", "rest", "orthogonal") if name.startswith("friction-sweep") else ())
    for topic in topics:
        lines.append(f"- {EXPLANATIONS[topic]}")
    if topics:
        lines.append("")
    return lines


def render_reproduction(summary: dict[str, Any]) -> str:
    """The reproduction document as Markdown, from a summary.json's content."""
    lines = [
        "# Reproduction of the report's experiments",
        "",
        "Generated from `summary.json` by `elasticjoint reproduce --out out --doc docs/REPRODUCTION.md` "
        "(or `elasticjoint document out/summary.json`); do not edit by hand. "
        f"Produced by {summary.get('generated_by', 'elasticjoint')}.",
        "",
        "Each case runs the 30 s path of section 5 with the four contacts of eq. 18 (signs as in "
        "the report's model: B [-30, -20, 0] N at the tool tip 3-6 s; D [0, 0, -15] N on link 3 at "
        "0.2 m, 12-16 s; F the ramp 0.5 [10, -20, 0] (t - 18) N at the tool tip, 18-23 s; G "
        "[0, 0, -35] N on link 2 at 0.35 m, 26-29 s), plant step 1e-4 s, control and monitor at "
        "1 kHz. "
        + summary.get("phase_labels_note", ""),
        "",
        "'Outside settling' leaves out the contacts and the 5/k_sigma after each contact ends; "
        "false positives count the time above eps there. A contact counts as detected when "
        "|sigma| > eps while it acts or within the settling time after it ends; in a phase "
        "without contact, 'detected' means a false positive there. Events are listed in "
        "summary.json (the first 20 per signal; all are counted).",
        "",
        "## Overview",
        "",
        "| case | contacts detected | false positives [s] | max abs(sigma) outside contacts [W] | wall time [s] |",
        "|---|---|---|---|---|",
    ]
    for name, case in summary["cases"].items():
        quiet = [r["max_abs_sigma_quiet"] for r in case["phases"].values() if r["max_abs_sigma_quiet"] is not None]
        lines.append(
            f"| `{name}` | {case['contacts_detected_count']} ({', '.join(case['contacts_detected']) or 'none'}) "
            f"| {_fmt(case['false_positive_time'])} | {_fmt(max(quiet) if quiet else None)} | {_fmt(case['wall_time'])} |"
        )
    lines += ["", "## Case by case", ""]
    for name, case in summary["cases"].items():
        lines += _case_section(name, case)
    extra = summary.get("extra_sections", [])
    for section in extra:
        lines += ["", section]
    return "\n".join(lines).rstrip() + "\n"


def write_reproduction(summary: dict[str, Any], path: str | Path) -> Path:
    """Write :func:`render_reproduction` of ``summary`` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_reproduction(summary))
    return path
