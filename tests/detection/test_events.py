"""Tests of elasticjoint.detection.events: cd(sigma) = |sigma| > eps (eqs. 10-12).

find_events (offline, over a whole signal) and ThresholdDetector (online,
sample by sample) must give the same events: start at the first sample above
the threshold, end at the first sample back at or below it (or the last
sample), peak the signed value of largest magnitude in between.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elasticjoint import ElasticJointError, ParameterError
from elasticjoint.detection.events import Event, ThresholdDetector, find_events
from elasticjoint.errors import MeasurementError

T = np.arange(12) * 0.1


def online(t, values, threshold=2.0, signal="sigma"):
    det = ThresholdDetector(threshold, signal)
    flags = [det.update(float(a), float(b)) for a, b in zip(t, values, strict=True)]
    return det.close(), flags


def as_tuples(events):
    return [(e.signal, float(e.start), float(e.end), float(e.peak), float(e.peak_time), e.threshold) for e in events]


def test_find_events_on_a_synthetic_signal():
    #          0    1    2    3     4    5    6    7    8    9   10   11
    v = np.array([0.0, 1.0, 3.0, 5.0, 2.5, 0.0, -4.0, -6.0, -1.0, 0.5, 2.1, 0.0])
    events = find_events(T, v, 2.0)
    got = [(e.start, e.end, e.peak, e.peak_time) for e in events]
    want = [(T[2], T[5], 5.0, T[3]), (T[6], T[8], -6.0, T[7]), (T[10], T[11], 2.1, T[10])]
    assert got == want
    assert all(isinstance(e, Event) and e.signal == "sigma" and e.threshold == 2.0 for e in events)
    assert events[1].peak < 0.0  # the peak keeps its sign
    assert events[0].to_dict() == {
        "signal": "sigma", "start": T[2], "end": T[5], "peak": 5.0, "peak_time": T[3], "threshold": 2.0
    }


def test_find_events_signal_above_at_the_start_and_the_end():
    v = np.array([3.0, 2.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 4.0])
    events = find_events(T, v, 2.0, signal="r_2")
    assert [(e.signal, e.start, e.end) for e in events] == [("r_2", T[0], T[2]), ("r_2", T[10], T[11])]
    assert events[0].peak == 3.0 and events[0].peak_time == T[0]


def test_an_event_still_open_at_the_last_sample_has_its_peak_there():
    """The last sample belongs to an event that is still open at the end: values
    [.., 3, 4] above eps = 2 peak at 4, at the last time.

    (find_events cuts the event at index len-1 exclusive and so never looks at the last
    sample; ThresholdDetector.close() does.)"""
    v = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 4.0])
    (event,) = find_events(T, v, 2.0)
    assert event.start == T[10] and event.end == T[11]
    assert event.peak == 4.0
    assert event.peak_time == T[11]


def test_no_event_on_a_quiet_signal():
    assert find_events(T, np.full(T.size, 1.99), 2.0) == []
    assert find_events(T, np.zeros(T.size), 0.0) == []


@pytest.mark.parametrize("level", [2.0, -2.0])
def test_threshold_is_strict(level):
    """|sigma| = eps is not a collision (cd is TRUE only for |sigma| > eps, eq. 12)."""
    v = np.zeros(T.size)
    v[4:7] = level
    assert find_events(T, v, 2.0) == []
    events, flags = online(T, v)
    assert events == [] and not any(flags)
    v[5] = math.copysign(np.nextafter(2.0, 3.0), level)
    (event,) = find_events(T, v, 2.0)
    assert (event.start, event.end, event.peak) == (T[5], T[6], v[5])
    events, flags = online(T, v)
    assert flags == [k == 5 for k in range(T.size)]


SIGNALS = {
    "synthetic": np.array([0.0, 1.0, 3.0, 5.0, 2.5, 0.0, -4.0, -6.0, -1.0, 0.5, 2.1, 0.0]),
    "above at start": np.array([3.0, 2.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0]),
    "single samples": np.array([0.0, 2.5, 0.0, -2.5, 0.0, 2.5, 0.0, 0.0, 9.0, 0.0, 0.0, 0.0]),
    "equal peaks": np.array([0.0, 3.0, -3.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    "open at the end": np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 4.0]),
    "always above": np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0]),
}


@pytest.mark.parametrize("name", list(SIGNALS))
def test_online_detector_equals_offline_find_events(name):
    v = SIGNALS[name]
    events, flags = online(T, v, 2.0, "sigma")
    assert as_tuples(events) == as_tuples(find_events(T, v, 2.0, "sigma"))
    assert flags == list(np.abs(v) > 2.0)


def test_online_detector_state_and_reset():
    det = ThresholdDetector(2.0)
    assert det.update(0.0, 1.0) is False and det.collision is False
    assert det.update(0.1, -3.0) is True and det.collision is True
    assert det.events == []  # still open
    assert det.update(0.2, 0.0) is False
    assert as_tuples(det.events) == [("sigma", 0.1, 0.2, -3.0, 0.1, 2.0)]
    det.reset()
    assert det.events == [] and det.collision is False
    det.update(0.0, 5.0)  # time may start again after reset
    assert as_tuples(det.close()) == [("sigma", 0.0, 0.0, 5.0, 0.0, 2.0)]


@pytest.mark.parametrize("t, value", [(0.2, float("nan")), (0.1, 1.0), (0.05, 1.0), (float("nan"), 1.0)])
def test_online_detector_refuses_bad_samples(t, value):
    det = ThresholdDetector(2.0)
    det.update(0.0, 0.0)
    det.update(0.1, 3.0)
    with pytest.raises(MeasurementError) as info:
        det.update(t, value)
    assert isinstance(info.value, ElasticJointError)
    # nothing changed: the open event goes on
    det.update(0.3, 4.0)
    assert as_tuples(det.close()) == [("sigma", 0.1, 0.3, 4.0, 0.3, 2.0)]


@pytest.mark.parametrize("threshold", [-1.0, float("nan"), float("inf")])
def test_bad_threshold_is_refused(threshold):
    with pytest.raises(ParameterError):
        ThresholdDetector(threshold)
    with pytest.raises(ParameterError):
        find_events(T, np.zeros(T.size), threshold)


def test_find_events_needs_matching_shapes():
    with pytest.raises(ParameterError):
        find_events(T, np.zeros(T.size - 1), 2.0)
    with pytest.raises(ParameterError):
        find_events(T.reshape(3, 4), np.zeros((3, 4)), 2.0)
