"""Detection rules over several monitoring signals: thresholds combined with any-of / all-of.

A leaf :class:`Threshold` fires while ``|x| > eps`` for one named signal
(``"sigma"``, ``"r_2"``, ...); :class:`AnyOf` and :class:`AllOf` combine
rules. :func:`energy_rule` and :func:`momentum_rule` build the usual leaves
(the energy residual's ``eps_sigma``; one threshold per momentum component
``r_1 .. r_n``, any of them).

A :class:`RuleDetector` runs a rule sample by sample (``update(t, values)``)
or over logged arrays (:meth:`RuleDetector.run`, or :func:`detect`); both give
the same :class:`RuleEvent` list. A rule event records when the rule became
true and when it became false again, which leaves were above their
thresholds at its first sample (the signals that fired it) and each leaf's
peak during the event; the leaves' own events
(:class:`~elasticjoint.detection.events.Event`, with ``signal`` naming the
leaf) are kept beside.

Values may be given per leaf name (``{"r_1": ..., "r_2": ...}``) or as a
vector under the base name (``{"r": array}``), which is expanded to
``r_1 .. r_n`` the way :meth:`~elasticjoint.simulation.SimulationResult.column_arrays`
names the log columns.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import MeasurementError, ParameterError
from .events import Event, ThresholdDetector, find_events, mask_runs

__all__ = [
    "Rule",
    "Threshold",
    "AnyOf",
    "AllOf",
    "any_of",
    "all_of",
    "energy_rule",
    "momentum_rule",
    "RuleEvent",
    "RuleResult",
    "RuleDetector",
    "detect",
]


class Rule(ABC):
    """A boolean function of the leaves' states ``|x| > eps``."""

    @property
    @abstractmethod
    def name(self) -> str:
        """A readable form, e.g. ``any(sigma, r_1, r_2, r_3)``."""

    @abstractmethod
    def leaves(self) -> tuple[Threshold, ...]:
        """The thresholds this rule reads, in order, without repeats."""

    @abstractmethod
    def combine(self, above: Mapping[str, Any]) -> Any:
        """The rule's value from each leaf's state (bools, or boolean arrays of one shape)."""


def _eps(value: Any) -> float:
    eps = float(value)
    if not math.isfinite(eps) or eps < 0.0:
        raise ParameterError("threshold", value, "must be finite and >= 0")
    return eps


@dataclass(frozen=True)
class Threshold(Rule):
    """``|signal| > threshold``.

    Args:
        signal: the signal's name (a log column, e.g. ``"sigma"`` or ``"r_3"``).
        threshold: ``eps`` in the signal's unit, >= 0.
    """

    signal: str
    threshold: float

    def __post_init__(self) -> None:
        if not isinstance(self.signal, str) or not self.signal:
            raise ParameterError("signal", self.signal, "must be a non-empty name")
        object.__setattr__(self, "threshold", _eps(self.threshold))

    @property
    def name(self) -> str:
        return self.signal

    def leaves(self) -> tuple[Threshold, ...]:
        return (self,)

    def combine(self, above: Mapping[str, Any]) -> Any:
        return above[self.signal]


def _merge_leaves(rules: Sequence[Rule]) -> tuple[Threshold, ...]:
    out: dict[str, Threshold] = {}
    for rule in rules:
        for leaf in rule.leaves():
            known = out.get(leaf.signal)
            if known is not None and known.threshold != leaf.threshold:
                raise ParameterError(
                    "rule", leaf, f"signal {leaf.signal!r} appears with thresholds {known.threshold} and {leaf.threshold}"
                )
            out.setdefault(leaf.signal, leaf)
    return tuple(out.values())


@dataclass(frozen=True)
class _Combination(Rule):
    """A rule over several rules, combining their masks with ``_op`` (named ``_word``)."""

    rules: tuple[Rule, ...] = field(default_factory=tuple)
    _word = ""

    def __post_init__(self) -> None:
        _check_rules(self.rules)
        _merge_leaves(self.rules)

    @property
    def name(self) -> str:
        return f"{self._word}(" + ", ".join(r.name for r in self.rules) + ")"

    def leaves(self) -> tuple[Threshold, ...]:
        return _merge_leaves(self.rules)

    @staticmethod
    def _op(a: Any, b: Any) -> Any:
        raise NotImplementedError

    def combine(self, above: Mapping[str, Any]) -> Any:
        values = [r.combine(above) for r in self.rules]
        out = values[0]
        for v in values[1:]:
            out = self._op(out, v)
        return out


@dataclass(frozen=True)
class AnyOf(_Combination):
    """True while at least one of the rules is true."""

    _word = "any"

    @staticmethod
    def _op(a: Any, b: Any) -> Any:
        return a | b


@dataclass(frozen=True)
class AllOf(_Combination):
    """True while every one of the rules is true."""

    _word = "all"

    @staticmethod
    def _op(a: Any, b: Any) -> Any:
        return a & b


def _check_rules(rules: Any) -> None:
    if not isinstance(rules, tuple) or not rules:
        raise ParameterError("rules", rules, "must be a non-empty tuple of rules")
    for r in rules:
        if not isinstance(r, Rule):
            raise ParameterError("rules", r, "is not a Rule")


def _flat(kind: type, rules: Sequence[Rule]) -> tuple[Rule, ...]:
    out: list[Rule] = []
    for r in rules:
        out.extend(r.rules if isinstance(r, kind) else (r,))
    return tuple(out)


def any_of(*rules: Rule) -> Rule:
    """:class:`AnyOf` of the rules, nested any-ofs flattened (a single rule is returned as it is)."""
    flat = _flat(AnyOf, rules)
    return flat[0] if len(flat) == 1 else AnyOf(flat)


def all_of(*rules: Rule) -> Rule:
    """:class:`AllOf` of the rules, nested all-ofs flattened (a single rule is returned as it is)."""
    flat = _flat(AllOf, rules)
    return flat[0] if len(flat) == 1 else AllOf(flat)


def energy_rule(threshold: float = 2.0, signal: str = "sigma") -> Threshold:
    """The energy residual's detector ``|sigma| > eps_sigma`` (report: 2 W)."""
    return Threshold(signal, threshold)


def momentum_rule(thresholds: Sequence[float] | np.ndarray, name: str = "r") -> Rule:
    """Any momentum component above its own threshold: ``any(|r_j| > eps_j)``."""
    eps = np.atleast_1d(np.asarray(thresholds, dtype=float))
    if eps.ndim != 1 or eps.size == 0:
        raise ParameterError("thresholds", thresholds, "must be one threshold per joint")
    return any_of(*(Threshold(f"{name}_{j + 1}", float(e)) for j, e in enumerate(eps)))


@dataclass(frozen=True)
class RuleEvent:
    """One interval in which a rule was true.

    Attributes:
        rule: the rule's name.
        start: first sample at which the rule was true [s].
        end: first sample at which it was false again (or the last sample) [s].
        fired_by: the leaves above their thresholds at ``start``: the signals that fired it.
        peaks: per leaf above its threshold at some sample of the event, ``(signal,
            peak, peak_time, threshold)`` with the signed peak of largest magnitude.
    """

    rule: str
    start: float
    end: float
    fired_by: tuple[str, ...]
    peaks: tuple[tuple[str, float, float, float], ...]

    @property
    def signal(self) -> str:
        """The first signal that fired the event."""
        return self.fired_by[0] if self.fired_by else ""

    def peak_of(self, signal: str) -> float | None:
        for name, peak, _, _ in self.peaks:
            if name == signal:
                return peak
        return None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["fired_by"] = list(self.fired_by)
        d["peaks"] = [
            {"signal": s, "peak": p, "peak_time": pt, "threshold": e} for s, p, pt, e in self.peaks
        ]
        return d


@dataclass
class RuleResult:
    """A rule over logged arrays: its value per sample, its events and each leaf's events."""

    rule: Rule
    t: np.ndarray
    mask: np.ndarray
    events: list[RuleEvent]
    leaf_events: dict[str, list[Event]]

    @property
    def detected(self) -> bool:
        return bool(self.mask.any())


def expand_signals(values: Mapping[str, Any]) -> dict[str, Any]:
    """Split logged vector signals into components: ``{"r": (N, k)}`` -> ``r_1 .. r_k``, each (N,).

    1-D arrays (scalar signals such as ``sigma``) are kept as they are. The
    detectors do not need this (they find ``r_j`` in a vector ``r`` themselves);
    it gives the columns by name, as in the CSV log.
    """
    out: dict[str, Any] = {}
    for name, arr in values.items():
        a = np.asarray(arr)
        if a.ndim == 2:
            for i in range(a.shape[1]):
                out[f"{name}_{i + 1}"] = a[:, i]
        else:
            out[name] = arr
    return out


def _lookup(values: Mapping[str, Any], signal: str) -> Any:
    if signal in values:
        return values[signal]
    base, _, idx = signal.rpartition("_")
    if base and idx.isdigit() and base in values:
        vec = np.asarray(values[base])
        j = int(idx) - 1
        if vec.ndim >= 1 and 0 <= j < vec.shape[-1]:
            return vec[..., j]
    raise MeasurementError(signal, None, f"is missing (have {sorted(values)})")


class RuleDetector:
    """A rule run sample by sample, collecting its events and its leaves' events.

    Args:
        rule: the rule (e.g. ``any_of(energy_rule(2.0), momentum_rule([0.3, 0.3, 0.1]))``).
    """

    def __init__(self, rule: Rule) -> None:
        if not isinstance(rule, Rule):
            raise ParameterError("rule", rule, "must be a Rule")
        self.rule = rule
        self._leaves = rule.leaves()
        self.reset()

    @property
    def signals(self) -> tuple[str, ...]:
        """The signals the rule reads."""
        return tuple(leaf.signal for leaf in self._leaves)

    def reset(self) -> None:
        self._detectors = {leaf.signal: ThresholdDetector(leaf.threshold, leaf.signal) for leaf in self._leaves}
        self.events: list[RuleEvent] = []
        self._open: dict[str, Any] | None = None
        self._last_t: float | None = None
        self.collision = False

    def update(self, t: float, values: Mapping[str, Any]) -> bool:
        """Feed one sample of every signal the rule reads; return the rule's value.

        ``values`` maps leaf names to floats, or a base name to a vector
        (``{"sigma": 0.3, "r": r}``). A missing or non-finite value, or a time
        not after the previous one, raises MeasurementError and changes nothing.
        """
        if not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise MeasurementError("t", t, "must be a finite time [s]")
        if self._last_t is not None and t <= self._last_t:
            raise MeasurementError("t", t, f"must be after the previous sample t = {self._last_t!r}")
        sample = {}
        for leaf in self._leaves:
            v = float(_lookup(values, leaf.signal))
            if not math.isfinite(v):
                raise MeasurementError(leaf.signal, v, "must be finite")
            sample[leaf.signal] = v
        t = float(t)
        above = {name: abs(v) > self._detectors[name].threshold for name, v in sample.items()}
        for name, v in sample.items():
            self._detectors[name].update(t, v)
        state = bool(self.rule.combine(above))
        if state and self._open is None:
            self._open = {"start": t, "fired_by": tuple(n for n in self.signals if above[n]), "peaks": {}}
        if self._open is not None and not state:
            self._close(t)
        if self._open is not None:
            peaks = self._open["peaks"]
            for name, v in sample.items():
                if above[name] and (name not in peaks or abs(v) > abs(peaks[name][0])):
                    peaks[name] = (v, t)
        self._last_t = t
        self.collision = state
        return state

    def _close(self, t_end: float) -> None:
        o = self._open
        assert o is not None
        eps = {leaf.signal: leaf.threshold for leaf in self._leaves}
        peaks = tuple((n, o["peaks"][n][0], o["peaks"][n][1], eps[n]) for n in self.signals if n in o["peaks"])
        self.events.append(RuleEvent(self.rule.name, o["start"], t_end, o["fired_by"], peaks))
        self._open = None

    def close(self) -> list[RuleEvent]:
        """End an event still open at the last sample; return all the rule's events."""
        if self._open is not None and self._last_t is not None:
            self._close(self._last_t)
        for det in self._detectors.values():
            det.close()
        return list(self.events)

    def leaf_events(self) -> dict[str, list[Event]]:
        """Each leaf's own events so far (closed ones; :meth:`close` ends open ones)."""
        return {name: list(det.events) for name, det in self._detectors.items()}

    def run(self, t: Any, signals: Mapping[str, Any]) -> RuleResult:
        """The rule over logged arrays (``t`` (N,), each signal (N,) or a vector (N, k)).

        Equivalent to feeding every sample to :meth:`update` and calling
        :meth:`close`, without changing this detector's state.
        """
        return detect(self.rule, t, signals)


def detect(rule: Rule, t: Any, signals: Mapping[str, Any]) -> RuleResult:
    """The rule over logged arrays: per-sample value, rule events, leaf events."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ParameterError("t", t.shape, "must be 1-D")
    leaves = rule.leaves()
    arrays: dict[str, np.ndarray] = {}
    for leaf in leaves:
        v = np.asarray(_lookup(signals, leaf.signal), dtype=float)
        if v.shape != t.shape:
            raise ParameterError(leaf.signal, v.shape, f"must match t's shape {t.shape}")
        arrays[leaf.signal] = v
    above = {leaf.signal: np.abs(arrays[leaf.signal]) > leaf.threshold for leaf in leaves}
    mask = np.asarray(rule.combine(above), dtype=bool) if leaves else np.zeros(t.shape, bool)
    events: list[RuleEvent] = []
    if mask.any():
        for i0, i1 in mask_runs(mask):
            stop = i1 if (i1 > i0 and not mask[i1]) else i1 + 1  # samples of the event, as online
            fired = tuple(leaf.signal for leaf in leaves if above[leaf.signal][i0])
            peaks = []
            for leaf in leaves:
                seg = above[leaf.signal][i0:stop]
                if seg.any():
                    vals = np.where(seg, np.abs(arrays[leaf.signal][i0:stop]), -1.0)
                    j = i0 + int(np.argmax(vals))
                    peaks.append((leaf.signal, float(arrays[leaf.signal][j]), float(t[j]), leaf.threshold))
            events.append(RuleEvent(rule.name, float(t[i0]), float(t[i1]), fired, tuple(peaks)))
    leaf_events = {leaf.signal: find_events(t, arrays[leaf.signal], leaf.threshold, leaf.signal) for leaf in leaves}
    return RuleResult(rule, t, mask, events, leaf_events)
