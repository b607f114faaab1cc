"""Classification rules on series built to fall on each side of each rule."""

from __future__ import annotations

import numpy as np
import pytest

from elasticjoint import ParameterError
from elasticjoint.bodies.classification import ClassificationRules, classify, event_features
from elasticjoint.detection.events import episodes

T = 1e-3
RULES = ClassificationRules()


def _series(duration: float, force, speed: float = 0.0, link: int = 3, total: float = 3.0, starts=(0.5,)):
    """A residual above threshold on joints 1..link during each episode; force(t_in_episode) [N]."""
    t = np.arange(int(total / T) + 1) * T
    r = np.zeros((t.size, 3))
    f = np.zeros(t.size)
    for s in starts:
        on = (t >= s) & (t < s + duration)
        f[on] = force(t[on] - s)
        r[on, :link] = 1.0
    return t, r, f, np.full(t.size, speed)


def _classify(duration, force, speed=0.0, link=3, starts=(0.5,), region="hand"):
    t, r, f, v = _series(duration, force, speed, link, starts=starts)
    feats = event_features(t, r, 0.5, f, v, RULES)
    assert feats is not None
    return classify(feats, region, tool_link=3, rules=RULES)


def test_transient_against_long() -> None:
    short = _classify(0.2, lambda s: 50.0 + 0 * s)
    long = _classify(0.8, lambda s: 50.0 + 0 * s)
    assert short.time_course == "transient"
    assert long.time_course == "quasi-static"
    assert short.features.duration == pytest.approx(0.2 - T, abs=1e-9)


def test_clamping_needs_a_rising_force_while_still() -> None:
    rising = _classify(1.0, lambda s: 20.0 + 30.0 * s)  # +30 N/s with the robot still
    steady = _classify(1.0, lambda s: 20.0 + 2.0 * s)  # +2 N/s: below rise_rate
    moving = _classify(1.0, lambda s: 20.0 + 30.0 * s, speed=0.5)  # rising, but the robot moves
    assert rising.time_course == "clamping"
    assert rising.features.still_slope == pytest.approx(30.0, rel=1e-6)
    assert steady.time_course == "quasi-static"
    assert moving.time_course == "quasi-static" and moving.features.still_fraction == 0.0


def test_severity_against_the_region_limit() -> None:
    # hand: 280 N transient, 140 N quasi-static
    assert _classify(0.2, lambda s: 250.0 + 0 * s).severity == "light"
    assert _classify(0.2, lambda s: 300.0 + 0 * s).severity == "severe"
    slow = _classify(0.8, lambda s: 150.0 + 0 * s)
    assert slow.severity == "severe" and slow.permissible_force == 140.0
    assert _classify(0.8, lambda s: 130.0 + 0 * s).severity == "light"


def test_repetitive_from_the_episode_count() -> None:
    twice = _classify(0.1, lambda s: 40.0 + 0 * s, starts=(0.5, 1.0))
    thrice = _classify(0.1, lambda s: 40.0 + 0 * s, starts=(0.5, 1.0, 1.5))  # a 400 N/s step
    assert not twice.repetitive and twice.features.episodes == 2
    assert thrice.repetitive and thrice.label == "light/transient/repetitive/accidental"


def test_intended_is_slow_at_the_tool() -> None:
    slow_tool = _classify(0.8, lambda s: 10.0 * s)  # 10 N/s at the last link, from zero
    fast_tool = _classify(0.8, lambda s: np.minimum(2000.0 * s, 60.0))  # 600 N/s over the window
    slow_elsewhere = _classify(0.8, lambda s: 10.0 * s, link=2)
    assert slow_tool.intent == "intended"
    assert fast_tool.intent == "accidental" and fast_tool.features.onset_rate == pytest.approx(600.0, rel=0.02)
    assert slow_elsewhere.intent == "accidental" and slow_elsewhere.features.isolated_link == 2


def test_episodes_merge_short_gaps_and_none_without_detection() -> None:
    t = np.arange(100) * 0.01
    above = np.zeros(100, bool)
    above[10:20] = above[22:30] = above[60:70] = True
    assert episodes(t, above, 0.05) == [(10, 29), (60, 69)]
    assert event_features(t, np.zeros((100, 3)), 0.5, np.zeros(100), np.zeros(100)) is None
    with pytest.raises(ParameterError, match="rise_rate"):
        ClassificationRules(rise_rate=0.0)
