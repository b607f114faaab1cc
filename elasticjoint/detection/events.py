"""The collision detection function ``cd(sigma)`` (eqs. 10-12) and its events.

``cd`` is TRUE while ``|sigma| > eps`` (the robustness margin). A
:class:`ThresholdDetector` runs sample by sample (``update``) or over a whole
signal (``events``); an :class:`Event` records when the signal crossed the
threshold, when it came back, and its peak.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import MeasurementError, ParameterError

__all__ = ["Event", "ThresholdDetector", "find_events", "mask_runs", "episodes", "quiet_mask"]


@dataclass(frozen=True)
class Event:
    """One detection: the signal above its threshold from ``start`` to ``end``.

    Attributes:
        signal: the name of the signal that fired (e.g. ``"sigma"``, ``"r_2"``).
        start: first sample above the threshold [s].
        end: first sample back below (or the last sample if it never came back) [s].
        peak: the signed value of largest magnitude during the event.
        peak_time: when it occurred [s].
        threshold: the threshold used.
    """

    signal: str
    start: float
    end: float
    peak: float
    peak_time: float
    threshold: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _threshold(value: float) -> float:
    eps = float(value)
    if not math.isfinite(eps) or eps < 0.0:
        raise ParameterError("threshold", value, "must be finite and >= 0")
    return eps


def mask_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in a boolean array, as (first index, end index) pairs.

    The end index is the first sample back to False, or the last sample for a
    run still open at the end of the array.
    """
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return []
    edges = np.diff(mask.astype(np.int8))
    starts = list(np.flatnonzero(edges == 1) + 1)
    ends = list(np.flatnonzero(edges == -1) + 1)
    if mask[0]:
        starts.insert(0, 0)
    if mask[-1]:
        ends.append(mask.size - 1)
    return list(zip(starts, ends, strict=True))


def episodes(
    t: np.ndarray, mask: np.ndarray, merge_gap: float = 0.0, segment: np.ndarray | None = None
) -> list[tuple[int, int]]:
    """The episodes of ``mask``: index intervals ``[a, b]`` (both inclusive) where it is True, runs
    separated by at most ``merge_gap`` seconds (``t[a'] - t[b] <= merge_gap``) merged into one.

    Args:
        t: sample times [s] (N,).
        mask: (N,) booleans.
        merge_gap: the longest gap [s] bridged (0: none but adjacent samples).
        segment: (N,) segment numbers of a log with gaps: runs in different segments are never merged.
    """
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    out: list[tuple[int, int]] = []
    for a, b in zip(edges[::2], edges[1::2] - 1, strict=True):
        same = segment is None or (out and segment[a] == segment[out[-1][1]])
        if out and same and t[a] - t[out[-1][1]] <= merge_gap:
            out[-1] = (out[-1][0], int(b))
        else:
            out.append((int(a), int(b)))
    return out


def find_events(t: np.ndarray, values: np.ndarray, threshold: float, signal: str = "sigma") -> list[Event]:
    """All events of ``|values| > threshold`` over a sampled signal.

    Args:
        t: sample times [s] (N,).
        values: the signal (N,).
        threshold: ``eps`` (same unit as the signal).
        signal: name recorded in the events.
    """
    eps = _threshold(threshold)
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.shape != v.shape or t.ndim != 1:
        raise ParameterError("values", v.shape, f"must match t's shape {t.shape}")
    above = np.abs(v) > eps
    runs = mask_runs(above)
    still_open = bool(above[-1]) if above.size else False
    events = []
    for k, (i0, i1) in enumerate(runs):
        # i1 is the first sample back below, or the last sample of an event still open
        last = i1 + 1 if (still_open and k == len(runs) - 1) else i1
        seg = slice(i0, max(last, i0 + 1))
        j = i0 + int(np.argmax(np.abs(v[seg])))
        events.append(Event(signal, float(t[i0]), float(t[i1]), float(v[j]), float(t[j]), eps))
    return events


class ThresholdDetector:
    """``cd(sigma) = |sigma| > eps`` sample by sample, collecting events.

    Args:
        threshold: ``eps`` (report: 2 W for the energy residual).
        signal: name of the signal watched (recorded in events).
    """

    def __init__(self, threshold: float = 2.0, signal: str = "sigma") -> None:
        self.threshold = _threshold(threshold)
        self.signal = signal
        self.reset()

    def reset(self) -> None:
        self.events: list[Event] = []
        self._open: list[float] | None = None  # [start, peak, peak_time]
        self._last_t: float | None = None
        self.collision = False

    def update(self, t: float, value: float) -> bool:
        """Feed one sample; return True while in collision."""
        if not math.isfinite(value):
            raise MeasurementError(self.signal, value, "must be finite")
        if not math.isfinite(t) or (self._last_t is not None and t <= self._last_t):
            raise MeasurementError("t", t, "must be finite and after the previous sample")
        self._last_t = float(t)
        above = abs(value) > self.threshold
        if above and self._open is None:
            self._open = [t, value, t]
        elif above and abs(value) > abs(self._open[1]):
            self._open[1], self._open[2] = value, t
        elif not above and self._open is not None:
            s, p, pt = self._open
            self.events.append(Event(self.signal, s, t, p, pt, self.threshold))
            self._open = None
        self.collision = above
        return above

    def close(self) -> list[Event]:
        """End an event still open at the last sample; return all events."""
        if self._open is not None and self._last_t is not None:
            s, p, pt = self._open
            self.events.append(Event(self.signal, s, self._last_t, p, pt, self.threshold))
            self._open = None
        return list(self.events)


def quiet_mask(t: np.ndarray, contacts: Iterable[Any], settle: float) -> np.ndarray:
    """True where no contact acts and none ended within ``settle`` seconds (``start < t <= end + settle``
    is not quiet): the samples where a detection is a false alarm.

    Args:
        t: sample times [s] (N,).
        contacts: objects with ``start`` and ``end`` [s] (point forces, a campaign's contact draws).
        settle: how long a residual takes to settle after a contact ends [s].
    """
    t = np.asarray(t, dtype=float)
    quiet = np.ones(t.size, dtype=bool)
    for c in contacts:
        quiet &= ~((t > c.start) & (t <= c.end + settle))
    return quiet
