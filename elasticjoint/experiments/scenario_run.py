"""The result of an experiment: the log, the detector's events and the summaries, as typed records.

:class:`ScenarioRun` is what :func:`~elasticjoint.experiments.run.run_scenario`
returns for any :class:`~elasticjoint.experiments.scenario.Scenario` (a report
preset or an any-robot study): the :class:`~elasticjoint.simulation.result.SimulationResult`
(the log), the energy residual's events, one :class:`PhaseSummary` per phase,
one :class:`ContactSummary` per contact and, when the momentum residual is
logged, a :class:`MomentumSummary`. Each summary is a frozen dataclass with
``to_dict()``, the record written to summary.json; a summary also reads as a
read-only mapping of those keys (``row["detected"]`` is ``row.detected``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from ..detection.events import Event
from ..errors import ParameterError
from ..simulation.result import SimulationResult
from .scenario import Scenario

if TYPE_CHECKING:
    from ..bodies.outcome import BodyOutcome

__all__ = ["PhaseSummary", "ContactSummary", "MomentumSummary", "ScenarioRun"]

#: At most this many events per signal are listed in summary.json (all are counted).
MAX_EVENTS_LISTED = 20


class _Record(Mapping[str, Any]):
    """A frozen record that reads as the mapping :meth:`to_dict` returns."""

    def to_dict(self) -> dict[str, Any]:
        """The record as plain data (summary.json)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())


@dataclass(frozen=True, eq=True)
class PhaseSummary(_Record):
    """The energy residual over one phase.

    Attributes:
        letter: the phase's letter.
        start, end: the interval [s].
        contact: label of the contact acting in it, or None.
        named_by: ``"report"`` or ``"elasticjoint"``.
        max_abs_sigma: largest ``|sigma|`` [W] in the phase.
        max_abs_sigma_quiet: the same outside contacts and their settling time (None if no such sample).
        false_positive_time: time [s] with ``|sigma| > threshold`` outside contacts and settling.
        detected: a contact phase: ``|sigma| > threshold`` while its contact acts or settles;
            another phase: a false positive in it.
        first_detection: time [s] of the first such sample, or None.
        detection_delay: ``first_detection`` minus the contact's start [s] (contact phases), or None.
        time_detected: time [s] above the threshold in the contact's window (contact phases), or None.
    """

    letter: str
    start: float
    end: float
    contact: str | None
    named_by: str
    max_abs_sigma: float
    max_abs_sigma_quiet: float | None
    false_positive_time: float
    detected: bool
    first_detection: float | None
    detection_delay: float | None
    time_detected: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The summary.json row (without the letter, its key there; ``time_detected`` for contact phases)."""
        row = super().to_dict()
        del row["letter"]
        if row["time_detected"] is None:
            del row["time_detected"]
        return row


@dataclass(frozen=True, eq=True)
class ContactSummary(_Record):
    """The energy residual around one contact.

    Attributes:
        label: the contact's label (:func:`~elasticjoint.simulation.point_forces.contact_labels`).
        link: the link or frame it pushes.
        start, end: when it acts [s].
        detected: ``|sigma| > threshold`` while it acts or within the settling time after.
        first_detection: time [s] of the first such sample, or None.
        detection_delay: ``first_detection - start`` [s], or None.
        time_detected: time [s] above the threshold in that window.
        max_abs_sigma: largest ``|sigma|`` [W] in that window.
        max_abs_external_power: largest ``|dq^T tau_ext|`` [W] in that window, what sigma estimates.
    """

    label: str
    link: str
    start: float
    end: float
    detected: bool
    first_detection: float | None
    detection_delay: float | None
    time_detected: float
    max_abs_sigma: float
    max_abs_external_power: float


@dataclass(frozen=True, eq=True)
class MomentumSummary(_Record):
    """The momentum residual ``r`` over a run (the ``momentum`` entry of summary.json).

    Attributes:
        signal, variant: the logged signal (``"r"``) and its variant (``"link"`` or ``"total"``).
        gain, thresholds: ``K_I`` [1/s] and ``eps_j`` [Nm] per joint.
        settling_time, window: ``5 / K_I`` and ``window_factor / K_I`` [s].
        contacts_detected, contacts_detected_count: the labels detected, and ``"k/m"``.
        isolated_links: per contact, the link isolated most often while it acts (or None).
        false_positive_time: time [s] with some ``|r_j| > eps_j`` outside contacts and windows.
        max_abs_quiet: per joint, largest ``|r_j|`` there.
        contacts: per contact, detection, the signals that fired, isolation counts.
        identification: per contact, the tool-tip force ``F_hat`` against the true force (or None).
        location: per contact, the point located along the isolated link.
        phases: per phase, the largest ``|r_j|``, false positives and detection.
        event_counts, events: per component ``r_j``, the events (at most
            :data:`MAX_EVENTS_LISTED` listed).
        variants: the further momentum residuals logged, summarised the same way.
        combined: the energy and momentum detectors together (any of them).
    """

    signal: str
    variant: str
    gain: list[float]
    thresholds: list[float]
    settling_time: float
    window: float
    contacts_detected: list[str]
    contacts_detected_count: str
    isolated_links: dict[str, int | None]
    false_positive_time: float
    max_abs_quiet: list[float] | None
    contacts: dict[str, dict[str, Any]]
    identification: dict[str, dict[str, Any]] | None
    location: dict[str, dict[str, Any]]
    phases: dict[str, dict[str, Any]]
    event_counts: dict[str, int]
    events: dict[str, list[dict[str, Any]]]
    variants: dict[str, dict[str, Any]]
    combined: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The summary.json entry (``identification`` only where it was computed)."""
        out = super().to_dict()
        if out["identification"] is None:
            del out["identification"]
        return out


@dataclass(frozen=True)
class ScenarioRun:
    """An experiment's run: its scenario, the log, the events and the summaries.

    Attributes:
        scenario: the scenario as run (with the gains the run used).
        result: the log.
        events: per energy residual logged (``sigma`` and its variants), the events
            of ``|signal| > threshold``.
        phases: per phase letter, its :class:`PhaseSummary` (empty without phases).
        contacts: one :class:`ContactSummary` per contact, in schedule order.
        momentum: the :class:`MomentumSummary`, or None without the momentum residual.
        variants: per further energy residual (``sigma_*``), max ``|value|`` and false-positive time.
        body: with compliant bodies, the :class:`~elasticjoint.bodies.outcome.BodyOutcome` (the contact,
            the reaction controller and the classification); None otherwise.
    """

    scenario: Scenario
    result: SimulationResult
    events: Mapping[str, list[Event]]
    phases: Mapping[str, PhaseSummary]
    contacts: tuple[ContactSummary, ...] = ()
    momentum: MomentumSummary | None = None
    variants: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    body: BodyOutcome | None = None

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.scenario.name

    def contact(self, label: str) -> ContactSummary:
        """The summary of the contact labelled ``label``."""
        for c in self.contacts:
            if c.label == label:
                return c
        raise ParameterError("label", label, f"no such contact; known: {[c.label for c in self.contacts]}")

    def summary(self) -> dict[str, Any]:
        """Everything summary.json records about this run.

        ``contacts_detected`` lists the contact phases detected (the report's
        count) or, for a scenario without phases, the contacts detected.
        """
        s = self.scenario
        contact_phases = [p for p in s.phases if p.contact]
        if contact_phases:  # by phase, as the report counts them
            detected = [p.letter for p in contact_phases if self.phases[p.letter].detected]
            count = len(contact_phases)
        else:  # a study without phases: by contact
            detected = [c.label for c in self.contacts if c.detected]
            count = len(self.contacts)
        return {
            "title": s.title,
            "section": s.section,
            "figures": list(s.figures),
            "parameters": s.parameters(),
            "wall_time": self.result.wall_time,
            "real_time_factor": self.result.real_time_factor,
            "contacts_detected": detected,
            "contacts_detected_count": f"{len(detected)}/{count}",
            "false_positive_time": sum(self.phases[p.letter].false_positive_time for p in s.phases),
            "event_counts": {k: len(v) for k, v in self.events.items()},
            "events": {k: [e.to_dict() for e in v[:MAX_EVENTS_LISTED]] for k, v in self.events.items()},
            "variants": {k: dict(v) for k, v in self.variants.items()},
            "phases": {k: v.to_dict() for k, v in self.phases.items()},
            "contacts": [c.to_dict() for c in self.contacts],
            **({"momentum": self.momentum.to_dict()} if self.momentum is not None else {}),
            **({"torque_saturation": self.torque_saturation()} if "saturated" in self.result.columns else {}),
            **({"warnings": list(self.result.metadata["warnings"])} if self.result.metadata.get("warnings") else {}),
        }

    def torque_saturation(self) -> dict[str, Any]:
        """Where the motor torque limits acted: time at the limit [s] and the joints clipped.

        Only for a plant with torque limits (the log's ``saturated`` column).
        """
        res = self.result
        per_joint = np.asarray(res.columns["saturated"]) > 0  # (N, n)
        sat = per_joint.any(axis=1)
        dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else 0.0
        joints = [name for j, name in enumerate(res.joint_names) if per_joint[:, j].any()]
        return {
            "acted": bool(sat.any()),
            "time": float(np.count_nonzero(sat) * dt),
            "first": float(res.t[np.argmax(sat)]) if sat.any() else None,
            "joints": joints,
        }
