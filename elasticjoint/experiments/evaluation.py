"""Reading a run's log: the energy residual phase by phase and contact by contact, and its quiet level.

Evaluation only reads a log (:class:`~elasticjoint.simulation.result.SimulationResult`)
and the scenario that produced it; it never reaches back into the simulation.
A sample is *quiet* when no contact acts and none ended within the settling
time ``5 / k_sigma`` before it; ``|sigma| > threshold`` on a quiet sample is a
false positive. The momentum residual's evaluation is in
:mod:`~elasticjoint.experiments.momentum_evaluation`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from ..detection.events import quiet_mask
from ..simulation.point_forces import ContactSchedule, PointForce, contact_labels
from ..simulation.result import SimulationResult
from .scenario import Scenario
from .scenario_run import ContactSummary, PhaseSummary

__all__ = ["summarize_signal", "summarize_phases", "summarize_contacts"]


def _schedule(contacts: ContactSchedule | Iterable[PointForce]) -> ContactSchedule:
    return contacts if isinstance(contacts, ContactSchedule) else ContactSchedule(contacts)


def _step(t: np.ndarray) -> float:
    return float(t[1] - t[0]) if t.size > 1 else 0.0


def summarize_signal(t: np.ndarray, values: np.ndarray, s: Scenario) -> dict[str, Any]:
    """Max |value| over the run and outside contacts and settling; false-positive time there."""
    quiet = quiet_mask(t, s.contacts, s.monitor.settling_time)
    v = np.abs(values)
    return {
        "max_abs": float(v.max()) if v.size else 0.0,
        "max_abs_quiet": float(v[quiet].max()) if quiet.any() else None,
        "false_positive_time": float(np.count_nonzero((v > s.monitor.threshold) & quiet) * _step(t)),
    }


def summarize_phases(t: np.ndarray, sigma: np.ndarray, s: Scenario) -> dict[str, PhaseSummary]:
    """Per phase of ``s``: max |sigma|, detection, first detection, delay, false positives.

    A sample counts as a false positive when ``|sigma| > threshold`` while no
    contact acts and the last contact ended more than the settling time
    ``5/k_sigma`` before. Detection in a contact phase means ``|sigma| >
    threshold`` at some sample while that contact acts (or within the settling
    time after it ends).

    Args:
        t: the log's times [s].
        sigma: the energy residual [W] at those times.
        s: the scenario (phases, contacts, monitor settings).

    Returns:
        :class:`~elasticjoint.experiments.scenario_run.PhaseSummary` by phase letter
        (empty for a scenario without phases).
    """
    threshold = s.monitor.threshold
    settle = s.monitor.settling_time
    dt = _step(t)
    above = np.abs(sigma) > threshold
    quiet = quiet_mask(t, s.contacts, s.monitor.settling_time)
    contacts = {c.label: c for c in s.contacts}
    out: dict[str, PhaseSummary] = {}
    for ph in s.phases:
        m = (t >= ph.start) & (t < ph.end) if ph.end < t[-1] else (t >= ph.start) & (t <= ph.end)
        common = {
            "letter": ph.letter,
            "start": ph.start,
            "end": ph.end,
            "contact": ph.contact,
            "named_by": ph.named_by,
            "max_abs_sigma": float(np.max(np.abs(sigma[m]))) if m.any() else 0.0,
            "max_abs_sigma_quiet": float(np.max(np.abs(sigma[m & quiet]))) if (m & quiet).any() else None,
            "false_positive_time": float(np.count_nonzero(above & m & quiet) * dt),
        }
        if ph.contact and ph.contact in contacts:
            c = contacts[ph.contact]
            window = (t > c.start) & (t <= c.end + settle)
            hits = np.flatnonzero(above & window)
            out[ph.letter] = PhaseSummary(
                **common,
                detected=bool(hits.size),
                first_detection=float(t[hits[0]]) if hits.size else None,
                detection_delay=float(t[hits[0]] - c.start) if hits.size else None,
                time_detected=float(hits.size * dt),
            )
        else:  # a detection here is a false positive (settling windows left out)
            hits = np.flatnonzero(above & m & quiet)
            out[ph.letter] = PhaseSummary(
                **common,
                detected=bool(hits.size),
                first_detection=float(t[hits[0]]) if hits.size else None,
                detection_delay=None,
            )
    return out


def summarize_contacts(
    result: SimulationResult,
    contacts: ContactSchedule | Iterable[PointForce],
    threshold: float = 2.0,
    settling: float = 5.0 / 900.0,
    signal: str = "sigma",
) -> tuple[ContactSummary, ...]:
    """Per contact: was ``|signal| > threshold`` while it acted (or within ``settling`` after)?

    Args:
        result: the log (``t``, ``dq``, ``tau_ext`` and the signal).
        contacts: the contacts of the run.
        threshold: the detector's threshold [W].
        settling: time after a contact's end still counted as its detection [s].
        signal: the energy residual's column.

    Returns:
        One :class:`~elasticjoint.experiments.scenario_run.ContactSummary` per contact,
        in schedule order.
    """
    schedule = _schedule(contacts)
    t = result.t
    sigma = np.asarray(result.signals[signal])
    power = np.einsum("ij,ij->i", result.dq, result.tau_ext)
    dt = _step(t)
    out = []
    for label, c in zip(contact_labels(schedule), schedule, strict=True):
        window = (t > c.start) & (t <= c.end + settling)
        hits = np.flatnonzero(window & (np.abs(sigma) > threshold))
        out.append(
            ContactSummary(
                label=label,
                link=c.link,
                start=c.start,
                end=c.end,
                detected=bool(hits.size),
                first_detection=float(t[hits[0]]) if hits.size else None,
                detection_delay=float(t[hits[0]] - c.start) if hits.size else None,
                time_detected=float(hits.size * dt),
                max_abs_sigma=float(np.max(np.abs(sigma[window]))) if window.any() else 0.0,
                max_abs_external_power=float(np.max(np.abs(power[window]))) if window.any() else 0.0,
            )
        )
    return tuple(out)


def quiet_sigma(
    result: SimulationResult,
    contacts: ContactSchedule | Iterable[PointForce] = (),
    settling: float = 5.0 / 900.0,
    signal: str = "sigma",
) -> float:
    """Largest ``|sigma|`` [W] while no contact acts and none ended within ``settling`` [s]."""
    quiet = quiet_mask(result.t, _schedule(contacts), settling)
    v = np.abs(np.asarray(result.signals[signal]))[quiet]
    return float(v.max()) if v.size else 0.0
