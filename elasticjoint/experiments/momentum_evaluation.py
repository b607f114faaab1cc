"""Reading a run's log: the momentum residual's detections, isolation, identification and location.

Detection of a contact: some ``|r_j| > eps_j`` while it acts or within
``window_factor / K_I`` after it ends. False positives: the time with some
``|r_j| > eps_j`` outside contacts and those windows. The isolated link of a
contact is the most frequent :func:`~elasticjoint.detection.isolation.isolate`
answer over its detected samples while it acts. Identification compares the
tool-tip force ``F_hat`` with the true force over the settled part of each
contact; location finds the point along the isolated link.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..detection.events import find_events, quiet_mask
from ..detection.isolation import isolate_series
from ..model.robot import ElasticRobot
from ..simulation.point_forces import PointForce, contact_labels
from ..simulation.result import SimulationResult
from .scenario import Scenario
from .scenario_run import MAX_EVENTS_LISTED, MomentumSummary

__all__ = ["summarize_momentum"]

#: Relative error under which an identified force counts as identified.
IDENTIFICATION_TOLERANCE = 0.05
#: Samples of a contact's settled window used to locate the contact along its link.
LOCATION_SAMPLES = 20


def _labelled(s: Scenario) -> list[tuple[str, PointForce]]:
    """(label, contact) pairs, with the labels of the log's columns."""
    return list(zip(contact_labels(s.contacts), s.contacts, strict=True))


def _link_frame(robot: ElasticRobot, joint: int) -> str | None:
    """The body frame of the link moved by ``joint`` (1-based), the one closest to the joint."""
    best = None
    for f in robot.model.frames:
        if f.parentJoint == joint and f.type == pin.FrameType.BODY:
            d = float(np.linalg.norm(f.placement.translation))
            if best is None or d < best[0]:
                best = (d, f.name)
    return None if best is None else best[1]


def _per_joint_max(values: np.ndarray, mask: np.ndarray) -> list[float] | None:
    return np.max(np.abs(values[mask]), axis=0).tolist() if mask.any() else None


def _contact_detections(
    t: np.ndarray, r: np.ndarray, thresholds: np.ndarray, s: Scenario, robot: ElasticRobot
) -> dict[str, dict[str, Any]]:
    """Per contact: detection by any ``|r_j| > eps_j``, the signals that fired, the isolated link."""
    window = s.monitor.momentum.window
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    above = np.abs(r) > thresholds
    det = above.any(axis=1)
    iso = isolate_series(r, thresholds)
    names = [f"r_{j + 1}" for j in range(r.shape[1])]
    out = {}
    for label, c in _labelled(s):
        win = (t > c.start) & (t <= c.end + window)
        acting = (t > c.start) & (t < c.end)
        hits = np.flatnonzero(det & win)
        links = iso[det & acting]
        counts = {int(k): int(v) for k, v in zip(*np.unique(links, return_counts=True), strict=True)} if links.size else {}
        mode = max(counts, key=counts.get) if counts else None
        expected = int(robot.model.frames[robot.frame_id(c.link)].parentJoint)
        out[label] = {
            "link": c.link,
            "expected_link": expected,
            "detected": bool(hits.size),
            "first_detection": float(t[hits[0]]) if hits.size else None,
            "detection_delay": float(t[hits[0]] - c.start) if hits.size else None,
            "time_detected": float(hits.size * dt),
            "fired_by": [names[j] for j in np.flatnonzero(above[hits[0]])] if hits.size else [],
            "signals_above": [names[j] for j in range(len(names)) if (above[:, j] & win).any()],
            "max_abs_r": _per_joint_max(r, acting),
            "isolated_link": mode,
            "isolation_share": (counts[mode] / links.size) if mode is not None else None,
            "isolation_counts": counts,
            "isolated_correctly": mode == expected if mode is not None else False,
        }
    return out


def _identification(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, f_hat: np.ndarray
) -> dict[str, dict[str, Any]]:
    """Per contact with identified samples: F_hat (tool-tip hypothesis) against the true force."""
    from ..detection.identification import force_errors

    mm = s.monitor.momentum
    tip = mm.tip_frame or robot.tip_frame
    t = result.t
    out = {}
    for label, c in _labelled(s):
        cols = [f"contact_{label}_f{a}" for a in "xyz"]
        if any(k not in result.columns for k in cols):
            continue
        truth = np.stack([result.columns[k] for k in cols], axis=1)
        at_tip = c.link == tip and not any(c.offset)
        settled = (t > c.start + mm.settling_time) & (t < c.end)
        errs = force_errors(f_hat[settled], truth[settled])
        acting = np.flatnonzero((t > c.start) & (t < c.end))
        settle_time = None
        if acting.size:
            rel = np.full(acting.size, np.inf)
            ok = np.all(np.isfinite(f_hat[acting]), axis=1) & (np.linalg.norm(truth[acting], axis=1) > 0)
            rel[ok] = np.linalg.norm(f_hat[acting][ok] - truth[acting][ok], axis=1) / np.linalg.norm(
                truth[acting][ok], axis=1
            )
            bad = np.flatnonzero(rel > IDENTIFICATION_TOLERANCE)
            if bad.size == 0:
                settle_time = float(t[acting[0]] - c.start)
            elif bad[-1] + 1 < acting.size:
                settle_time = float(t[acting[bad[-1] + 1]] - c.start)
        row = {
            "frame": tip,
            "contact_at_frame": at_tip,
            "settled_from": c.start + mm.settling_time,
            "mean_rel_error": errs["mean_rel"] if errs["samples"] else None,
            "max_rel_error": errs["max_rel"] if errs["samples"] else None,
            "mean_abs_error": errs["mean_abs"] if errs["samples"] else None,
            "samples": errs["samples"],
            "settle_time": settle_time,
            "tolerance": IDENTIFICATION_TOLERANCE,
        }
        if errs["samples"]:
            m = settled & np.all(np.isfinite(f_hat), axis=1)
            row["F_hat_mean"] = f_hat[m].mean(axis=0).tolist()
            row["F_true_mean"] = truth[m].mean(axis=0).tolist()
        out[label] = row
    return out


def _location(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, detections: dict[str, dict[str, Any]]
) -> dict[str, dict[str, Any]]:
    """Per contact: the point along the isolated link, with the force's direction known, and with it unknown."""
    from ..detection.identification import locate_contact

    mm = s.monitor.momentum
    t = result.t
    r = result.signals["r"]
    out = {}
    for label, c in _labelled(s):
        link = detections[label]["isolated_link"]
        frame = _link_frame(robot, link) if link else None
        settled = np.flatnonzero((t > c.start + mm.settling_time) & (t < c.end))
        pcols = [f"contact_{label}_p{a}" for a in "xyz"]
        if frame is None or settled.size == 0 or any(k not in result.columns for k in pcols):
            continue
        pick = settled[np.linspace(0, settled.size - 1, min(LOCATION_SAMPLES, settled.size)).astype(int)]
        force = np.asarray(c.force, dtype=float)
        direction = force / np.linalg.norm(force)
        rows: dict[str, list[Any]] = {"known": [], "unknown": []}
        truth_d = []
        for k in pick:
            q = result.q[k]
            o = robot.point_position(q, frame)
            axis = robot.point_position(q, frame, (1.0, 0.0, 0.0)) - o
            p = np.array([result.columns[n][k] for n in pcols])
            truth_d.append(float(np.dot(p - o, axis)))
            rows["known"].append(locate_contact(robot, q, r[k], frame, direction=direction))
            rows["unknown"].append(locate_contact(robot, q, r[k], frame, direction=None))
        f_true = np.stack([[result.columns[f"contact_{label}_f{a}"][k] for a in "xyz"] for k in pick])
        entry: dict[str, Any] = {
            "link": frame,
            "true_link": c.link,
            "true_distance": float(np.median(truth_d)),
            "samples": int(pick.size),
        }
        for key, ests in rows.items():
            d = np.array([e.distance for e in ests])
            f = np.array([e.force for e in ests])
            ident = [e.identifiable for e in ests]
            rel = np.linalg.norm(f - f_true, axis=1) / np.maximum(np.linalg.norm(f_true, axis=1), 1e-12)
            share = float(np.mean(ident))
            ok = share >= 0.5  # a point (and force) only where the geometry determines them
            entry["direction_" + key] = {
                "identifiable_share": share,
                "distance": float(np.median(d)) if ok else None,
                "distance_error": float(np.median(np.abs(d - np.array(truth_d)))) if ok else None,
                "force": np.median(f, axis=0).tolist() if ok else None,
                "force_rel_error": float(np.median(rel)) if ok else None,
            }
        out[label] = entry
    return out


def summarize_momentum(
    result: SimulationResult, s: Scenario, robot: ElasticRobot, f_hat: np.ndarray | None = None
) -> MomentumSummary:
    """The momentum residual's summary (the ``momentum`` entry of summary.json).

    Detection of a contact: some ``|r_j| > eps_j`` while it acts or within
    ``window_factor / K_I`` after it ends (0.2 s). False positives: the time
    with some ``|r_j| > eps_j`` outside contacts and those windows. The
    isolated link of a contact is the most frequent :func:`isolate` answer
    over its detected samples while it acts. Identification compares the
    tool-tip force ``F_hat`` with the true force over the settled part of each
    contact (``5 / K_I`` after its start to its end).
    """
    from ..detection.rules import any_of, detect, energy_rule, momentum_rule

    mm = s.monitor.momentum
    t = result.t
    r = np.asarray(result.signals["r"])
    eps = mm.threshold_array(r.shape[1])
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    quiet = quiet_mask(t, s.contacts, s.monitor.momentum.window)
    det = (np.abs(r) > eps).any(axis=1)
    contacts = _contact_detections(t, r, eps, s, robot)
    present = [lab for lab, c in _labelled(s) if c.start < t[-1]]
    detected = [lab for lab in present if contacts[lab]["detected"]]
    out: dict[str, Any] = {
        "signal": "r",
        "variant": mm.variant,
        "gain": np.broadcast_to(np.asarray(mm.gain, dtype=float), (r.shape[1],)).tolist(),
        "thresholds": eps.tolist(),
        "settling_time": mm.settling_time,
        "window": mm.window,
        "contacts_detected": detected,
        "contacts_detected_count": f"{len(detected)}/{len(present)}",
        "isolated_links": {lab: contacts[lab]["isolated_link"] for lab in present},
        "false_positive_time": float(np.count_nonzero(det & quiet) * dt),
        "max_abs_quiet": _per_joint_max(r, quiet),
        "contacts": {lab: contacts[lab] for lab in present},
    }
    out["identification"] = (
        None if f_hat is None else {k: v for k, v in _identification(result, s, robot, f_hat).items() if k in present}
    )
    out["location"] = _location(result, s, robot, contacts)
    phases = {}
    for ph in s.phases:
        m = (t >= ph.start) & (t < ph.end) if ph.end < t[-1] else (t >= ph.start) & (t <= ph.end)
        if not m.any():
            continue
        phases[ph.letter] = {
            "max_abs_r": _per_joint_max(r, m),
            "max_abs_r_quiet": _per_joint_max(r, m & quiet),
            "false_positive_time": float(np.count_nonzero(det & m & quiet) * dt),
            "contact": ph.contact,
            "detected": contacts[ph.contact]["detected"] if ph.contact in contacts else bool((det & m & quiet).any()),
            "isolated_link": contacts[ph.contact]["isolated_link"] if ph.contact in contacts else None,
        }
    out["phases"] = phases
    leaf = {}
    for j in range(r.shape[1]):
        leaf[f"r_{j + 1}"] = find_events(t, r[:, j], float(eps[j]), f"r_{j + 1}")
    out["event_counts"] = {k: len(v) for k, v in leaf.items()}
    out["events"] = {k: [e.to_dict() for e in v[:MAX_EVENTS_LISTED]] for k, v in leaf.items()}
    variants = {}
    for name, variant in mm.variants:
        if name not in result.signals:
            continue
        rv = np.asarray(result.signals[name])
        cv = _contact_detections(t, rv, eps, s, robot)
        dv = [lab for lab in present if cv[lab]["detected"]]
        variants[name] = {
            "variant": variant,
            "contacts_detected": dv,
            "contacts_detected_count": f"{len(dv)}/{len(present)}",
            "isolated_links": {lab: cv[lab]["isolated_link"] for lab in present},
            "false_positive_time": float(np.count_nonzero((np.abs(rv) > eps).any(axis=1) & quiet) * dt),
            "max_abs_quiet": _per_joint_max(rv, quiet),
            "max_abs_difference_to_r": np.max(np.abs(rv - r), axis=0).tolist() if rv.size else None,
        }
    out["variants"] = variants
    # the energy and momentum detectors together
    rule = any_of(energy_rule(s.monitor.threshold), momentum_rule(eps))
    combined = detect(rule, t, {"sigma": result.signals["sigma"], "r": r})
    window = mm.window
    first = {}
    for lab in present:
        c = dict(_labelled(s))[lab]
        ev = [e for e in combined.events if c.start < e.start <= c.end + window or e.start <= c.start < e.end]
        first[lab] = ev[0].to_dict() if ev else None
    out["combined"] = {
        "rule": rule.name,
        "contacts_detected": [lab for lab in present if first[lab] is not None],
        "event_count": len(combined.events),
        "first_event_per_contact": first,
    }
    return MomentumSummary(**out)
