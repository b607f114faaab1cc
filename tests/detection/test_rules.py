"""Tests of elasticjoint.detection.rules: detection rules over several signals (any of, all of).

Synthetic signals check the semantics and the online / offline agreement; the
ideal run (shared, tests/_runs.py) checks the report's claim and its remedy:
sigma alone detects B and F, the momentum residual all four contacts, and
all(sigma, r) only where both fire.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from elasticjoint import ParameterError
from elasticjoint.detection.rules import (
    AllOf,
    AnyOf,
    RuleDetector,
    Threshold,
    all_of,
    any_of,
    detect,
    energy_rule,
    expand_signals,
    momentum_rule,
)
from elasticjoint.errors import MeasurementError

try:
    from _runs import ideal_run
except ImportError:  # pragma: no cover
    from elasticjoint.experiments import run_scenario

    @lru_cache(maxsize=1)
    def ideal_run():
        return run_scenario("ideal")


def synthetic():
    t = np.arange(20) * 0.1
    sigma = np.zeros(20)
    sigma[3:6] = [3.0, -5.0, 2.5]
    sigma[12:14] = 4.0
    r = np.zeros((20, 2))
    r[4:9, 1] = [0.6, 0.8, -1.2, 0.7, 0.3]  # r_2 above 0.5 from 0.4 to 0.7 s
    r[15, 0] = 2.0
    return t, {"sigma": sigma, "r": r}


def online(rule, t, signals):
    det = RuleDetector(rule)
    mask = []
    for k in range(t.size):
        mask.append(det.update(float(t[k]), {"sigma": signals["sigma"][k], "r": signals["r"][k]}))
    return np.array(mask), det.close(), det


def test_leaves_names_and_flattening():
    rule = any_of(energy_rule(2.0), momentum_rule([1.0, 0.5]))
    assert isinstance(rule, AnyOf)
    assert rule.name == "any(sigma, r_1, r_2)"
    assert [(leaf.signal, leaf.threshold) for leaf in rule.leaves()] == [("sigma", 2.0), ("r_1", 1.0), ("r_2", 0.5)]
    both = all_of(energy_rule(2.0), Threshold("r_2", 0.5))
    assert isinstance(both, AllOf) and both.name == "all(sigma, r_2)"
    assert any_of(energy_rule()) == energy_rule()
    with pytest.raises(ParameterError):
        AnyOf((Threshold("sigma", 1.0), Threshold("sigma", 2.0)))  # one signal, two thresholds
    with pytest.raises(ParameterError):
        Threshold("sigma", -1.0)
    with pytest.raises(ParameterError):
        AnyOf(())


def test_any_of_events_record_which_signal_fired_and_the_peaks():
    t, sig = synthetic()
    rule = any_of(energy_rule(2.0), momentum_rule([1.0, 0.5]))
    res = detect(rule, t, sig)
    spans = [(e.start, e.end) for e in res.events]
    np.testing.assert_allclose(spans, [(0.3, 0.8), (1.2, 1.4), (1.5, 1.6)])
    first = res.events[0]
    assert first.fired_by == ("sigma",) and first.signal == "sigma"
    assert first.peak_of("sigma") == -5.0 and first.peak_of("r_2") == pytest.approx(-1.2)
    assert res.events[2].fired_by == ("r_1",) and res.events[2].peak_of("r_1") == 2.0
    assert [e.signal for e in res.leaf_events["r_2"]] == ["r_2"]
    assert res.leaf_events["sigma"][0].peak == -5.0
    d = first.to_dict()
    assert d["fired_by"] == ["sigma"] and d["peaks"][0]["signal"] == "sigma"


def test_all_of_needs_every_signal():
    t, sig = synthetic()
    res = detect(all_of(energy_rule(2.0), momentum_rule([1.0, 0.5])), t, sig)
    # all(sigma, any(r_1, r_2)): sigma and r_2 are both above only at 0.4 and 0.5 s
    assert res.rule.name == "all(sigma, any(r_1, r_2))"
    np.testing.assert_allclose([(e.start, e.end) for e in res.events], [(0.4, 0.6)])
    assert res.events[0].fired_by == ("sigma", "r_2")
    assert np.flatnonzero(res.mask).tolist() == [4, 5]


@pytest.mark.parametrize("kind", ["any", "all"])
def test_online_equals_offline(kind):
    t, sig = synthetic()
    combine = any_of if kind == "any" else all_of
    rule = combine(energy_rule(2.0), momentum_rule([1.0, 0.5]))
    mask, events, det = online(rule, t, sig)
    off = detect(rule, t, sig)
    np.testing.assert_array_equal(mask, off.mask)
    assert events == off.events
    assert det.leaf_events()["sigma"] == off.leaf_events["sigma"]
    assert det.collision == bool(off.mask[-1])
    assert RuleDetector(rule).run(t, sig).events == off.events


def test_online_rejects_bad_samples_and_keeps_its_state():
    rule = any_of(energy_rule(2.0), momentum_rule([1.0, 0.5]))
    det = RuleDetector(rule)
    det.update(0.0, {"sigma": 3.0, "r": np.zeros(2)})
    for t, values, field in [
        (0.1, {"sigma": np.nan, "r": np.zeros(2)}, "sigma"),
        (0.1, {"sigma": 0.0}, "r_1"),
        (0.1, {"sigma": 0.0, "r": np.array([0.0, np.inf])}, "r_2"),
        (0.0, {"sigma": 0.0, "r": np.zeros(2)}, "t"),
    ]:
        with pytest.raises(MeasurementError) as info:
            det.update(t, values)
        assert info.value.field == field
    assert det.update(0.1, {"sigma": 0.0, "r_1": 0.0, "r_2": 0.0}) is False  # components by name too
    events = det.close()
    assert [(e.start, e.end, e.fired_by) for e in events] == [(0.0, 0.1, ("sigma",))]


def test_expand_signals():
    out = expand_signals({"sigma": np.zeros(3), "r": np.arange(6.0).reshape(3, 2)})
    assert sorted(out) == ["r_1", "r_2", "sigma"]
    np.testing.assert_array_equal(out["r_2"], [1.0, 3.0, 5.0])


def contacts_hit(res, scenario, window=0.2):
    hit = []
    for c in scenario.contacts:
        if any(c.start < e.start <= c.end + window or e.start <= c.start < e.end for e in res.events):
            hit.append(c.label)
    return hit


def test_on_the_ideal_run_energy_misses_d_and_g_momentum_sees_all():
    run = ideal_run()
    res, s = run.result, run.scenario
    eps = list(s.monitor.momentum.thresholds)
    signals = {"sigma": res.signals["sigma"], "r": res.signals["r"]}
    energy = detect(energy_rule(s.monitor.threshold), res.t, signals)
    momentum = detect(momentum_rule(eps), res.t, signals)
    either = detect(any_of(energy_rule(s.monitor.threshold), momentum_rule(eps)), res.t, signals)
    both = detect(all_of(energy_rule(s.monitor.threshold), momentum_rule(eps)), res.t, signals)
    assert contacts_hit(energy, s) == ["B", "F"]
    assert contacts_hit(momentum, s) == ["B", "D", "F", "G"]
    assert contacts_hit(either, s) == ["B", "D", "F", "G"] and len(either.events) == 4
    assert contacts_hit(both, s) == ["B", "F"]
    d_event = next(e for e in momentum.events if 12.0 < e.start < 16.0)
    assert set(d_event.fired_by) == {"r_2", "r_3"}
    g_event = next(e for e in momentum.events if 26.0 < e.start < 29.0)
    assert g_event.fired_by == ("r_2",) and g_event.peak_of("r_3") is None
    # sample by sample over contact D gives the same events
    k0, k1 = 11500, 16500
    det = RuleDetector(momentum_rule(eps))
    for k in range(k0, k1):
        det.update(float(res.t[k]), {"r": res.signals["r"][k]})
    sub = detect(momentum_rule(eps), res.t[k0:k1], {"r": res.signals["r"][k0:k1]})
    assert det.close() == sub.events and len(sub.events) == 1
