"""Tests of elasticjoint.detection.thresholds: block maxima, the Gumbel return level against its closed form, the rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elasticjoint.detection.thresholds import block_maxima, fit_threshold
from elasticjoint.errors import CalibrationError


def test_block_maxima_keep_whole_windows_inside_segments():
    t = np.r_[np.arange(0, 1.0, 0.01), np.arange(5.0, 5.55, 0.01)]
    v = np.arange(t.size, dtype=float)
    seg = (t > 2.0).astype(int)
    peaks = block_maxima(t, v, 0.25, seg)
    # 0-0.99 s: 3 whole windows (the fourth ends after the last sample); 5.0-5.54 s: 2
    assert peaks.size == 3 + 2
    assert peaks[:3].tolist() == [24.0, 49.0, 74.0] and peaks[3] >= 124.0


def test_gumbel_threshold_matches_the_closed_form_and_covers_the_truth():
    rng = np.random.default_rng(0)
    loc, scale, w, rate = 2.0, 0.5, 0.25, 1.0
    peaks = loc + scale * rng.gumbel(size=400)
    fit = fit_threshold(peaks, w, rate, seed=1, bootstrap=100)
    p = rate * w / 3600.0
    mu, beta = fit.params
    assert fit.threshold == pytest.approx(mu - beta * math.log(-math.log1p(-p)), rel=1e-9)
    truth = loc - scale * math.log(-math.log1p(-p))
    assert fit.ci_low < truth < fit.ci_high
    assert fit.threshold > peaks.max()  # one alarm per hour is beyond the 100 s seen


def test_too_few_windows_and_too_far_an_extrapolation_are_refused():
    rng = np.random.default_rng(0)
    with pytest.raises(CalibrationError, match="only 10 collision-free windows"):
        fit_threshold(rng.gumbel(size=10), 0.25, 1.0)
    with pytest.raises(CalibrationError, match="extrapolates"):
        fit_threshold(rng.gumbel(size=40), 0.05, 1.0)  # 2 s of data for 1/h: 1800x


def test_the_bootstrap_is_seeded():
    peaks = np.random.default_rng(5).gumbel(size=60)
    a = fit_threshold(peaks, 0.25, 1.0, seed=3, bootstrap=50)
    b = fit_threshold(peaks, 0.25, 1.0, seed=3, bootstrap=50)
    assert (a.ci_low, a.ci_high) == (b.ci_low, b.ci_high)
