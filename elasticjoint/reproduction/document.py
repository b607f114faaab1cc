"""Write docs/REPRODUCTION.md: the report's claims beside this project's measured results.

Every number in the document and every verdict comes from a ``summary.json``
written by ``elasticjoint reproduce``: :data:`REPORT_CLAIMS` states what the
report expects per case and phase (a detection, and for some a delay), the
verdict compares that with the measured detection and first-detection time,
and the explanations are templates filled with the measured values. Only the
cases present in the summary are rendered; a case of the summary that
:data:`REPORT_CLAIMS` does not list is rendered without claims.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

__all__ = ["verdict", "render_reproduction", "write_reproduction"]


class Claim(NamedTuple):
    """What the report says about one phase of one case.

    Attributes:
        text: the report's words.
        detected: the detection the report expects (True, False), or None if
            the report states none (no verdict then).
        delay: the report's first-detection time [s] after ``since``, or None
            (the detection alone is compared).
        since: the time [s] the report counts ``delay`` from, or None for the
            start of the phase's contact.
        tolerance: how far [s] the measured delay may lie from ``delay`` and
            still agree ("about 1.5 s").
    """

    text: str
    detected: bool | None
    delay: float | None = None
    since: float | None = None
    tolerance: float = 0.3


@dataclass(frozen=True)
class CaseClaims(Mapping[str, Claim]):
    """The report's claims for one case: phase letter -> :class:`Claim`, and the explanations
    (keys of :data:`EXPLANATIONS`) that follow the case's table."""

    phases: Mapping[str, Claim]
    topics: tuple[str, ...] = field(default=())

    def __getitem__(self, letter: str) -> Claim:
        return self.phases[letter]

    def __iter__(self) -> Iterator[str]:
        return iter(self.phases)

    def __len__(self) -> int:
        return len(self.phases)


_NOISE_CROSSINGS = "frequent threshold crossings without contact"

#: What the report says, per case: one entry per case (claims per phase and the explanations).
REPORT_CLAIMS: dict[str, CaseClaims] = {
    "ideal": CaseClaims(
        {
            "A": Claim("no contact: sigma stays at 0", False),
            "B": Claim("contact at the tool tip detected at once", True, delay=0.0, tolerance=0.05),
            "C": Claim("no contact; the robot stops at the arc's end", False),
            "D": Claim("not detected: the robot is at rest", False),
            "E": Claim("no contact, robot at rest", False),
            # eq. 17: the line motion starts at T2 = 20 s
            "F": Claim("detected about 1.5 s after the motion starts", True, delay=1.5, since=20.0),
            "G": Claim("not detected: the force is orthogonal to the velocity", False),
        },
        ("solver", "rest", "ramp", "orthogonal"),
    ),
    "encoder-noise": CaseClaims(
        {letter: Claim(_NOISE_CROSSINGS, None) for letter in ("A", "C", "E")},
        ("encoder_noise",),
    ),
    "torque-noise": CaseClaims(
        {
            "A": Claim("residual as in the ideal case", False),
            "B": Claim("collision recognised", True),
            "C": Claim("residual as in the ideal case", False),
            "E": Claim("residual as in the ideal case", False),
            "F": Claim("collision recognised", True),
        },
        ("torque_noise",),
    ),
    "encoder-noise-original": CaseClaims(
        {letter: Claim(_NOISE_CROSSINGS, None) for letter in ("A", "C", "E")},
        ("encoder_noise_original",),
    ),
    "torque-noise-original": CaseClaims(
        {
            "A": Claim("residual as in the ideal case", False),
            "B": Claim("collision recognised", True),
            "C": Claim("residual as in the ideal case", False),
            "E": Claim("residual as in the ideal case", False),
            "F": Claim("collision recognised", True),
        },
        ("torque_noise_original",),
    ),
    "no-friction-model": CaseClaims(
        {
            "A": Claim("no significant change from the ideal profile", False),
            "B": Claim("collision still identified", True),
            "C": Claim("no significant change from the ideal profile", False),
            "F": Claim("collision still identified", True),
        },
        ("no_friction",),
    ),
}
for _dv in ("0.8", "2", "5", "10"):
    REPORT_CLAIMS[f"friction-sweep-{_dv}"] = CaseClaims(
        {
            "B": Claim("collision detected", True),
            "C": Claim("fluctuations after the contact, within eps: no false positive", False),
            "D": Claim("the report says every collision is detected", True),
            "F": Claim("collision detected", True),
            "G": Claim("the report says every collision is detected", True),
        },
        ("friction_sign", "rest", "orthogonal"),
    )


# ------------------------------------------------------------------ formatting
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


def _measured_delay(claim: Claim, row: Mapping[str, Any]) -> float | None:
    first = row.get("first_detection")
    if first is None:
        return None
    return float(first) - (float(row["start"]) if claim.since is None else claim.since)


def verdict(claim: Claim | None, row: Mapping[str, Any]) -> str:
    """``"agrees"``, ``"**differs**"`` or ``""`` (no expectation) for one phase row of a summary.

    The measured detection must be the claimed one; where the claim gives a
    delay, the measured first detection must also lie within its tolerance.
    A differing delay is written beside the verdict, with the report's.
    """
    if claim is None or claim.detected is None:
        return ""
    if bool(row["detected"]) != claim.detected:
        return "**differs**"
    if claim.delay is None or not claim.detected:
        return "agrees"
    measured = _measured_delay(claim, row)
    assert measured is not None  # detected: it has a first detection
    if abs(measured - claim.delay) <= claim.tolerance:
        return "agrees"
    return f"**differs** (delay {_fmt(measured)} s, the report {_fmt(claim.delay)} s)"


# ---------------------------------------------------------------- explanations
def _phase(case: Mapping[str, Any], letter: str) -> Mapping[str, Any] | None:
    return case["phases"].get(letter)


def _monitor(case: Mapping[str, Any]) -> Mapping[str, Any]:
    return case["parameters"]["monitor"]


def _quiet_max(case: Mapping[str, Any]) -> float | None:
    quiet = [r["max_abs_sigma_quiet"] for r in case["phases"].values() if r.get("max_abs_sigma_quiet") is not None]
    return max(quiet) if quiet else None


def _against_eps(value: float | None, eps: float) -> str:
    if value is None:
        return "not measured"
    return f"{_fmt(value)} W, {'below' if value < eps else 'above'} eps = {_fmt(eps)} W"


def _explain_rest(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    row, eps = _phase(case, "D"), _monitor(case)["threshold"]
    measured = (
        f" Here, during D, max |sigma| = {_against_eps(row['max_abs_sigma'], eps)}: "
        f"{'detected' if row['detected'] else 'not detected'}."
        if row is not None else ""
    )
    return (
        "At rest no work is done: the energy residual is a filtered external power "
        "q_dot^T tau_ext (eq. 14), which vanishes when q_dot = 0. A force that hits a robot at "
        "rest moves it only by the small elastic deflection it causes, so sigma shows a short "
        "blip at the force's onset and release (the work of that deflection) and nothing while "
        "the force is held." + measured
    )


def _explain_orthogonal(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    row, eps = _phase(case, "G"), _monitor(case)["threshold"]
    measured = (
        f" Here, during G, max |sigma| = {_against_eps(row['max_abs_sigma'], eps)}: "
        f"{'detected' if row['detected'] else 'not detected'}."
        if row is not None else ""
    )
    return (
        "A force orthogonal to the contact point's velocity does no work (eq. 14): sigma stays "
        "near zero while the robot moves through it, apart from the onset and release transients." + measured
    )


def _explain_friction_sign(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    report = case.get("variants", {}).get("sigma_report")
    dv = case["parameters"]["plant_friction"]
    measured = (
        f" Here (D_v = {dv:g} Nms/rad) sigma_report reaches {_fmt(report['max_abs_quiet'])} W outside the contacts "
        f"and their settling, sigma {_fmt(_quiet_max(case))} W."
        if report is not None else ""
    )
    return (
        "The report writes friction as f = -D_v theta_dot and subtracts it inside the residual, "
        "theta_dot^T (tau_m - f), so it adds the friction power D_v |theta_dot|^2 instead of "
        "removing it. This project's default residual removes it (theta_dot^T (tau_m - tau_F), "
        "tau_F = D_v theta_dot); the column sigma_report keeps the report's sign and shows the "
        "error that grows with D_v (Figures 13 to 18)." + measured
    )


def _explain_torque_noise(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    params, mon = case["parameters"], _monitor(case)
    gamma = params["sensors"]["torque"]
    encoders = case.get("variants", {}).get("sigma_encoders")
    text = (
        "In the report's model the residual took its elastic energy from the encoders "
        "(theta - q), so the torque-sensor noise never reached it: hence 'as in the ideal case'. "
        f"This case takes the elastic energy from the {_SOURCES.get(mon['elastic_energy'], mon['elastic_energy'])}, "
        "0.5 tau_J^T K_J^-1 tau_J when from the torque sensors, where a torque noise of "
        f"gamma = {gamma:g} becomes energy noise and, through k_sigma = {mon['gain']:g} 1/s, "
        f"sigma noise: max |sigma| outside contacts and settling = {_against_eps(_quiet_max(case), mon['threshold'])}."
    )
    if encoders is not None:
        text += (
            " The column sigma_encoders repeats the report's choice: "
            f"{_against_eps(encoders['max_abs_quiet'], mon['threshold'])} there."
        )
    at_rest = [c for c in ("D", "G") if c in case["contacts_detected"]]
    if at_rest:
        text += (
            f" Its detections of {' and '.join(at_rest)} (contacts that do little work) are noise crossings "
            "while those contacts act, not their power."
        )
    return text


def _explain_encoder_noise(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    params, mon = case["parameters"], _monitor(case)
    sensors = params["sensors"]
    quiet = _quiet_max(case)
    text = (
        f"With gamma = {sensors['link_encoder']:g} (link) and {sensors['motor_encoder']:g} (motor) on the "
        "encoders, eq. 21 perturbs q and theta by gamma times their values, comparable to the elastic "
        "deflection theta - q. The elastic energy and the motor work tau_m^T (theta_k - theta_(k-1)) then "
        f"carry errors that k_sigma = {mon['gain']:g} 1/s turns into sigma of {_against_eps(quiet, mon['threshold'])} "
        f"outside contacts, with false positives for {_fmt(case['false_positive_time'])} s."
    )
    torque = summary["cases"].get("torque-noise")
    torque_quiet = None if torque is None else _quiet_max(torque)
    if quiet is not None and torque_quiet is not None:
        holds = quiet > torque_quiet
        text += (
            f" The report's conclusion (encoders are worse than torque sensors) "
            f"{'holds' if holds else 'does not hold'} here: {_fmt(quiet)} W against {_fmt(torque_quiet)} W "
            "with torque-sensor noise."
        )
    at_rest = [c for c in ("D", "G") if c in case["contacts_detected"]]
    if at_rest and quiet is not None and quiet > mon["threshold"]:
        text += f" With sigma above eps outside the contacts, its detections of {' and '.join(at_rest)} say nothing about them."
    return text


def _quiet_of(summary: Mapping[str, Any], name: str) -> float | None:
    case = summary["cases"].get(name)
    return None if case is None else _quiet_max(case)


def _explain_torque_noise_original(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    params, mon = case["parameters"], _monitor(case)
    sensors = params["sensors"]
    quiet = _quiet_max(case)
    text = (
        f"This case follows the report's own model: the noise, gamma = {sensors['torque']:g}, multiplies the plant's "
        f"elastic torque itself, K_J (theta - q)(1 + gamma n), with one standard normal n shared by the joints and held "
        f"{_fmt(sensors['hold'])} s; the residual takes its elastic energy from the encoders and the report's friction "
        "sign. Such a disturbance reaches the energy balance only through the power it injects, (q' - theta')^T "
        "delta_tau, tiny because q' and theta' nearly agree: max |sigma| outside contacts and settling = "
        f"{_against_eps(quiet, mon['threshold'])}."
    )
    physical, ideal = _quiet_of(summary, "torque-noise"), _quiet_of(summary, "ideal")
    if physical is not None:
        text += (
            f" The physical torque sensors of the case torque-noise, read by a residual that takes its elastic "
            f"energy from them, give {_fmt(physical)} W"
        )
        text += f", and the ideal case {_fmt(ideal)} W." if ideal is not None else "."
    variant = case.get("variants", {}).get("sigma_physical")
    if variant is not None:
        text += f" With the physical friction sign (sigma_physical): {_fmt(variant['max_abs_quiet'])} W."
    return text


def _explain_encoder_noise_original(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    params, mon = case["parameters"], _monitor(case)
    sensors = params["sensors"]
    quiet = _quiet_max(case)
    text = (
        f"This case follows the report's own model: the encoders read q (1 + gamma n) and theta (1 + gamma n), "
        f"gamma = {sensors['encoder']:g}, with one number n shared by the joints and held {_fmt(sensors['hold'])} s, "
        "and these readings also drive the plant's elastic torque; the velocities carry no noise. The residual's "
        "elastic energy 0.5 (theta - q)^T K_J (theta - q) and the motor work tau_m^T (theta_k - theta_(k-1)) jump "
        "with every new n: max |sigma| outside contacts and settling = "
        f"{_against_eps(quiet, mon['threshold'])}, false positives for {_fmt(case['false_positive_time'])} s."
    )
    physical = _quiet_of(summary, "encoder-noise")
    if physical is not None:
        text += f" The physical encoders of the case encoder-noise (independent noise per sample) give {_fmt(physical)} W."
    return text


def _explain_solver(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    params, mon = case["parameters"], _monitor(case)
    return (
        "The report's Simulink model ran a fixed-step solver with a 1 ms step (PARAMETERS.md), "
        f"so its 'ideal' residual was not exactly zero either. Here the plant is the fixed-step "
        f"'{params.get('integrator', '?')}' integrator at {1.0 / params['plant_step']:g} Hz and the monitor runs "
        f"at {1.0 / params['control_period']:g} Hz; its motor work over a control period is exact for the "
        "zero-order-hold torque, which leaves sigma at the level of the integrator's energy error: max |sigma| "
        f"outside contacts and settling = {_against_eps(_quiet_max(case), mon['threshold'])}."
    )


def _explain_no_friction(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    dv, mon = case["parameters"]["plant_friction"], _monitor(case)
    return (
        "Without the friction term the residual reads -D_v |theta_dot|^2, the friction power "
        f"(D_v = {dv:g} Nms/rad here): max |sigma| outside contacts and settling = "
        f"{_against_eps(_quiet_max(case), mon['threshold'])}."
    )


def _explain_ramp(name: str, case: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    row = _phase(case, "F")
    claim = REPORT_CLAIMS["ideal"]["F"]
    since = claim.since
    text = (
        f"Contact F grows from zero while the robot rests, so it does no work until the line motion starts "
        f"at {since:g} s (eq. 17); the external power then grows with the force."
    )
    if row is None:
        return text
    measured = _measured_delay(claim, row) if row["detected"] else None
    if measured is None:
        return text + f" Here sigma never crosses eps during F (max |sigma| = {_fmt(row['max_abs_sigma'])} W)."
    agrees = abs(measured - claim.delay) <= claim.tolerance if claim.delay is not None else False
    return text + (
        f" Here sigma crosses eps at {_fmt(row['first_detection'], 4)} s, {_fmt(measured)} s after the motion "
        f"starts; the report says about {_fmt(claim.delay)} s: {'agrees' if agrees else '**differs**'}."
    )


#: Why a measurement may differ from the report, by topic: ``f(case name, case, summary) -> str``,
#: a paragraph whose numbers are the case's.
EXPLANATIONS: dict[str, Callable[[str, Mapping[str, Any], Mapping[str, Any]], str]] = {
    "rest": _explain_rest,
    "orthogonal": _explain_orthogonal,
    "friction_sign": _explain_friction_sign,
    "torque_noise": _explain_torque_noise,
    "encoder_noise": _explain_encoder_noise,
    "torque_noise_original": _explain_torque_noise_original,
    "encoder_noise_original": _explain_encoder_noise_original,
    "solver": _explain_solver,
    "no_friction": _explain_no_friction,
    "ramp": _explain_ramp,
}

_SOURCES = {"encoders": "encoders (theta - q)", "torque": "torque sensors"}


# --------------------------------------------------------------------- sections
def _case_section(name: str, case: dict[str, Any], summary: Mapping[str, Any]) -> list[str]:
    claims = REPORT_CLAIMS.get(name)
    params = case["parameters"]
    lines = [
        f"### `{name}`: {case['title']}",
        "",
        f"Report section {case['section']}, figures {', '.join(str(f) for f in case['figures'])}. "
        f"Plant friction D_v = {params['plant_friction']:g} Nms/rad; monitor: k_sigma = "
        f"{params['monitor']['gain']:g} 1/s, eps = {params['monitor']['threshold']:g} W, friction "
        f"{params['monitor']['friction']!s}, sign {params['monitor']['friction_sign']}, elastic energy "
        f"from the {_SOURCES.get(params['monitor']['elastic_energy'], params['monitor']['elastic_energy'])}. Contacts detected: "
        f"{case['contacts_detected_count']} ({', '.join(case['contacts_detected']) or 'none'}); "
        f"false positives {_fmt(case['false_positive_time'])} s.",
        "",
        "| phase | interval [s] | contact | the report says | max abs(sigma) [W] | outside settling [W] "
        "| detected | first detection [s] | delay [s] | false positives [s] | |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for letter, row in case["phases"].items():
        claim = claims.get(letter) if claims is not None else None
        lines.append(
            f"| {letter} | {row['start']:g}-{row['end']:g} | {row['contact'] or '-'} | "
            f"{claim.text if claim else '-'} | {_fmt(row['max_abs_sigma'])} | "
            f"{_fmt(row['max_abs_sigma_quiet'])} | {_fmt(row['detected'])} | "
            f"{_fmt(row['first_detection'], 4)} | {_fmt(row['detection_delay'])} | "
            f"{_fmt(row['false_positive_time'])} | {verdict(claim, row)} |"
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
    topics = claims.topics if claims is not None else ()
    for topic in topics:
        lines.append(f"- {EXPLANATIONS[topic](name, case, summary)}")
    if topics:
        lines.append("")
    return lines


def _vector(x: Any) -> str:
    return "[" + ", ".join(f"{float(v):g}" for v in x) + "]"


def _contact_text(c: Mapping[str, Any]) -> str:
    """One contact of a scenario's parameters, in words: label, force, link, interval."""
    offset = c.get("offset") or (0.0, 0.0, 0.0)
    where = c["link"] + (f" at {_vector(offset)} m" if any(float(v) != 0.0 for v in offset) else "")
    profile = c.get("profile", "constant")
    force = f"{_vector(c['force'])} N" if profile == "constant" else f"a {profile} to {_vector(c['force'])} N"
    return f"{c.get('label', '?')} {force} on {where}, {c['start']:g}-{c['end']:g} s"


def _setup_text(summary: Mapping[str, Any]) -> str:
    """The runs' set-up, from the cases' parameters (shared values once, differing ones per case)."""
    cases = summary["cases"]
    if not cases:
        return "The summary holds no case."
    params = [c["parameters"] for c in cases.values()]
    first = params[0]

    def shared(key: str) -> bool:
        return all(p.get(key) == first.get(key) for p in params)

    parts = []
    if shared("duration") and shared("trajectory"):
        parts.append(f"Each case runs the {first['duration']:g} s '{first.get('trajectory', '?')}' path")
    else:
        parts.append("The cases run " + ", ".join(f"`{n}` {c['parameters']['duration']:g} s" for n, c in cases.items()))
    if shared("contacts"):
        contacts = first.get("contacts") or []
        parts.append(" with the contacts " + "; ".join(_contact_text(c) for c in contacts) if contacts else " without contacts")
    else:
        parts.append(" with the contacts listed in each case's parameters")
    if shared("plant_step") and shared("control_period"):
        parts.append(
            f", plant step {first['plant_step']:g} s, control and monitor at {1.0 / first['control_period']:g} Hz."
        )
    else:
        parts.append(", with the plant step and control period of each case's parameters.")
    return "".join(parts)


def render_reproduction(summary: dict[str, Any]) -> str:
    """The reproduction document as Markdown, from a summary.json's content."""
    lines = [
        "# Reproduction of the report's experiments",
        "",
        "Generated from `summary.json` by `elasticjoint reproduce --out out --doc docs/REPRODUCTION.md` "
        "(or `elasticjoint document out/summary.json`); do not edit by hand. "
        f"Produced by {summary.get('generated_by', 'elasticjoint')}.",
        "",
        _setup_text(summary) + (" " + summary["phase_labels_note"] if summary.get("phase_labels_note") else ""),
        "",
        "'Outside settling' leaves out the contacts and the 5/k_sigma after each contact ends; "
        "false positives count the time above eps there. A contact counts as detected when "
        "|sigma| > eps while it acts or within the settling time after it ends; in a phase "
        "without contact, 'detected' means a false positive there. The verdict compares the "
        "report's expected detection (and, where the report gives one, its delay) with the "
        "measured one. Events are listed in summary.json (the first 20 per signal; all are counted).",
        "",
        "## Overview",
        "",
        "| case | contacts detected | false positives [s] | max abs(sigma) outside contacts [W] "
        "| phases that agree with the report | that differ |",
        "|---|---|---|---|---|---|",
    ]
    for name, case in summary["cases"].items():
        claims = REPORT_CLAIMS.get(name)
        verdicts = {
            letter: verdict(claims.get(letter) if claims is not None else None, row)
            for letter, row in case["phases"].items()
        }
        agree = [k for k, v in verdicts.items() if v == "agrees"]
        differ = [k for k, v in verdicts.items() if v.startswith("**differs**")]
        lines.append(
            f"| `{name}` | {case['contacts_detected_count']} ({', '.join(case['contacts_detected']) or 'none'}) "
            f"| {_fmt(case['false_positive_time'])} | {_fmt(_quiet_max(case))} "
            f"| {', '.join(agree) or '-'} | {', '.join(differ) or '-'} |"
        )
    lines += ["", "## Case by case", ""]
    for name, case in summary["cases"].items():
        lines += _case_section(name, case, summary)
    if any("momentum" in case for case in summary["cases"].values()):
        lines += ["", *render_momentum_section(summary)]
    extra = summary.get("extra_sections", [])
    for section in extra:
        lines += ["", section]
    return "\n".join(lines).rstrip() + "\n"


#: What the momentum section explains, in order.
MOMENTUM_NOTES: tuple[str, ...] = (
    "Method (Haddadin, De Luca, Albu-Schaeffer, IEEE T-RO 2017): with the link momentum p = M(q) q_dot "
    "and M_dot = C + C^T, r = K_I (p - p(0) - int (tau_J + C^T q_dot - g + r) ds) obeys "
    "r_dot = K_I (tau_ext - r): each component is a first-order filter of the external torque on "
    "its joint, whatever the velocity. Motor inertia and motor friction do not enter (the torque "
    "sensor measures what crosses the joint). The torque-free variant r_total uses the total "
    "momentum M q_dot + B theta_dot, the commanded torque and the monitor's friction model instead "
    "of tau_J.",
    "Discrete time (the monitor's period T): r_k = a r_(k-1) + (1 - a) u_k / T with a = exp(-K_I T) and "
    "u_k = p_k - p_(k-1) - T/2 (h_(k-1) + h_k) (- T tau_m for r_total), h = tau_J + C^T q_dot - g: "
    "the momentum change is exact, the held motor torque's impulse is exact, the trapezoid on h "
    "errs by T^2/12 |h''|, small while the joint torque's elastic oscillation is slow against T.",
    "Isolation: the struck link is the last joint j with |r_j| > eps_j (a force on link k reaches "
    "joints 1..k only). It answers a lower link when the force exerts no moment about the struck "
    "link's joint axis (its line meets the axis or is parallel to it): the horizontal tool-tip force of "
    "B is, while the arm's vertical plane is perpendicular to it, parallel to the axes of joints 2 and 3, "
    "so only joint 1 feels it and the rule answers link 1; the isolation share in the table counts the "
    "samples where it answers the struck link.",
    "Identification at the tool tip: F_hat = (J_tip^T)^+ r, logged as F_hat_x/y/z wherever a "
    "collision is detected (NaN elsewhere). It is the right force only for a contact at the tool "
    "tip (B, F); for D and G the same formula shows what a wrong contact point gives. For the ramp F, "
    "r lags the force by 1/K_I, which is a large relative error while the force is small.",
    "Contact point along the isolated link: for a pure force, J_c(d) is affine in the distance d; "
    "on the 3R three joint torques cannot separate a 3-D force from its point (3 equations, 4 "
    "unknowns: every d explains r exactly), so the point is only found when the force's direction "
    "is known (one unknown magnitude and d). On link 3 (B, D, F) that determines d. On link 2 (G) "
    "it never does: joint 2 lies on joint 1's axis, so every torque a point force on link 2 exerts "
    "is proportional to d (for G, a vertical force, the single equation r_2 = |F| d cos(q2)); r "
    "fixes the moment, not the point.",
)


def _links(case: dict[str, Any]) -> str:
    m = case["momentum"]
    iso = m.get("isolated_links", {})
    exp = {lab: c.get("expected_link") for lab, c in m.get("contacts", {}).items()}
    parts = []
    for lab, link in iso.items():
        mark = "" if link == exp.get(lab) else "*"
        parts.append(f"{lab}:{link if link else '-'}{mark}")
    return ", ".join(parts) or "-"


def _vec(x: Any, digits: int = 2) -> str:
    if x is None:
        return "-"
    return ", ".join(_fmt(float(v), digits) for v in x)


def _pct(x: Any) -> str:
    return "-" if x is None else f"{100.0 * float(x):.2f} %"


def render_momentum_section(summary: dict[str, Any]) -> list[str]:
    """The momentum-residual section of the reproduction document (Markdown lines)."""
    cases = {name: c for name, c in summary["cases"].items() if "momentum" in c}
    if not cases:
        return []
    first = next(iter(cases.values()))["momentum"]
    lines = [
        "## Momentum residual: the report's remedy",
        "",
        "The report's conclusion names the energy residual's blind spots (a robot at rest, a force "
        "orthogonal to the contact point's velocity: contacts D and G) and proposes a signal based on "
        "the external joint torque. Every case below also logs the generalized-momentum residual "
        f"r (columns r_1..r_n; gain K_I = {_vec(first['gain'], 3)} 1/s, thresholds eps = "
        f"{_vec(first['thresholds'], 3)} Nm) and its torque-free variant r_total. A contact is "
        f"detected when some |r_j| > eps_j while it acts or within {_fmt(first['window'])} s after it "
        "ends; false positives count the time above a threshold outside those windows. Isolated "
        "links are the most frequent answer over the detected samples (* where it is not the struck "
        "link). The force error is |F_hat - F| / |F| at the tool tip once r has settled "
        f"({_fmt(first['settling_time'])} s = 5/K_I after the contact starts); the settle time is "
        "when it stays below 5 %.",
        "",
        "| case | sigma: contacts | r: contacts | isolated links | B force error mean / max | B settle [s] "
        "| r false positives [s] | max abs r outside contacts [Nm] | r_total: contacts, false positives [s], max abs outside [Nm] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, case in cases.items():
        m = case["momentum"]
        ident = m.get("identification", {}).get("B", {})
        tot = m.get("variants", {}).get("r_total")
        tot_s = (
            f"{tot['contacts_detected_count']}, {_fmt(tot['false_positive_time'])}, {_vec(tot['max_abs_quiet'])}"
            if tot
            else "-"
        )
        lines.append(
            f"| `{name}` | {case['contacts_detected_count']} ({', '.join(case['contacts_detected']) or 'none'}) "
            f"| {m['contacts_detected_count']} ({', '.join(m['contacts_detected']) or 'none'}) | {_links(case)} "
            f"| {_pct(ident.get('mean_rel_error'))} / {_pct(ident.get('max_rel_error'))} "
            f"| {_fmt(ident.get('settle_time'))} | {_fmt(m['false_positive_time'])} "
            f"| {_vec(m['max_abs_quiet'])} | {tot_s} |"
        )
    lines.append("")
    ideal_name = "ideal" if "ideal" in cases else next(iter(cases))
    case = cases[ideal_name]
    m = case["momentum"]
    lines += [
        f"### `{ideal_name}`, phase by phase",
        "",
        "| phase | contact | sigma detected | r detected | fired by | delay [s] | isolated link (struck) "
        "| share | max abs r_j [Nm] | F_hat error at the tool tip (mean / max) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for letter, row in m["phases"].items():
        contact = row.get("contact")
        c = m["contacts"].get(contact) if contact else None
        erow = case["phases"].get(letter, {})
        ident = m.get("identification", {}).get(contact, {}) if contact else {}
        if c is not None:
            lines.append(
                f"| {letter} | {contact} | {_fmt(erow.get('detected'))} | {_fmt(c['detected'])} "
                f"| {', '.join(c['fired_by']) or '-'} | {_fmt(c['detection_delay'])} "
                f"| {c['isolated_link'] or '-'} ({c['expected_link']}) | {_pct(c['isolation_share'])} "
                f"| {_vec(c['max_abs_r'])} | {_pct(ident.get('mean_rel_error'))} / {_pct(ident.get('max_rel_error'))}"
                f"{'' if ident.get('contact_at_frame', True) else ' (not at the tip)'} |"
            )
        else:
            lines.append(
                f"| {letter} | - | false positive: {_fmt(erow.get('detected'))} | false positive: "
                f"{_fmt(row['detected'])} | - | - | - | - | {_vec(row['max_abs_r_quiet'] or row['max_abs_r'])} "
                "(outside settling) | - |"
            )
    lines.append("")
    loc = m.get("location", {})
    if loc:
        lines += [
            "Contact point along the isolated link (median over 20 settled samples; direction known: "
            "the true force's direction, magnitude and point unknown):",
            "",
            "| contact | link searched | true distance [m] | distance, direction known [m] | force error, "
            "direction known | point identifiable with a 3-D force |",
            "|---|---|---|---|---|---|",
        ]
        for lab, e in loc.items():
            known, unknown = e["direction_known"], e["direction_unknown"]
            dist = "not identifiable" if known["distance"] is None else _fmt(known["distance"], 4)
            ferr = "-" if known["force_rel_error"] is None else _pct(known["force_rel_error"])
            lines.append(
                f"| {lab} | {e['link']} | {_fmt(e['true_distance'], 4)} | {dist} | {ferr} "
                f"| {'yes' if unknown['identifiable_share'] >= 0.5 else 'no'} |"
            )
        lines.append("")
    comb = m.get("combined")
    if comb:
        lines += [
            f"Rule `{comb['rule']}` (energy or momentum): contacts detected "
            f"{', '.join(comb['contacts_detected']) or 'none'}; {comb['event_count']} events over the run.",
            "",
        ]
    figs = [f for f in summary.get("figures", []) if "momentum" in f]
    if figs:
        lines += ["Figures: " + ", ".join(f"`{f}`" for f in figs) + " (sigma beside the components of r, phase by phase).", ""]
    for note in MOMENTUM_NOTES:
        lines.append(f"- {note}")
    noisy = [n for n in cases if n != ideal_name]
    if noisy:
        lines.append(
            "- Noisy and friction cases: the link-side r sees the torque-sensor noise directly (white, "
            "std of r about std(noise) sqrt(K_I T / 2)) and the encoder and velocity noise through the "
            "momentum difference (std of r about K_I std(p noise)); r_total is immune to torque-sensor "
            "noise but reads any error of its friction model as an external torque (the "
            "no-friction-model case: D_v theta_dot). The table above gives each case's quiet peaks "
            "against the thresholds."
        )
    lines.append("")
    return lines


def write_reproduction(summary: dict[str, Any], path: str | Path) -> Path:
    """Write :func:`render_reproduction` of ``summary`` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_reproduction(summary))
    return path
