"""Tests of elasticjoint.logs.stats: the histogram's percentile against numpy's, the envelope against the samples."""

from __future__ import annotations

import numpy as np
import pytest

from elasticjoint.errors import ParameterError
from elasticjoint.logs.stats import HISTOGRAM_EDGES, AbsHistogram, MinMaxEnvelope


def test_the_histogram_percentile_is_within_one_bin_above_the_exact_one():
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.normal(0.0, 5.0, 200_000), rng.standard_t(3, 200_000) * 1e-3, np.zeros(200_000)])
    h = AbsHistogram(3)
    for part in np.array_split(x, 17):  # chunk by chunk
        h.add(part)
    assert h.samples == x.shape[0]
    for q in (50.0, 99.0, 99.9):
        exact = np.percentile(np.abs(x), q, axis=0, method="inverted_cdf")
        got = h.percentile(q)
        assert np.all(got[:2] >= exact[:2]) and np.all(got[:2] <= exact[:2] * 1.0047)
        assert got[2] == 0.0  # all zeros: the maximum caps the bin's edge
    np.testing.assert_array_equal(h.maxima, np.abs(x).max(axis=0))
    assert HISTOGRAM_EDGES[2] / HISTOGRAM_EDGES[1] == pytest.approx(1.0046158, rel=1e-6)
    with pytest.raises(ParameterError, match="shape"):
        h.add(np.zeros((4, 2)))
    assert np.isnan(AbsHistogram(2).percentile(99.0)).all()


def test_the_envelope_keeps_every_peak_in_a_fixed_number_of_bins():
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 100.0, 1e-3)
    x = rng.normal(size=(t.size, 2))
    x[61_234, 0] = 40.0  # a spike
    x[(t > 30.0) & (t < 31.0)] = np.nan  # stands for a gap: dropped below
    keep = np.isfinite(x[:, 0])
    env = MinMaxEnvelope(2, bins=500)
    for a in range(0, t.size, 7_000):
        sel = slice(a, a + 7_000)
        env.add(t[sel][keep[sel]], x[sel][keep[sel]])
    tb, lo, hi = env.series()
    assert 500 <= tb.size <= 1000 and env.lo.shape == (1000, 2)
    assert np.nanmax(hi[:, 0]) == 40.0
    np.testing.assert_array_equal(np.nanmin(lo, axis=0), np.nanmin(x[keep], axis=0))
    # each bin holds exactly the extremes of its samples
    k = np.floor((t[keep] - t[0]) / env.width).astype(int)
    for b in (0, 123, tb.size - 1):
        np.testing.assert_array_equal(hi[b], x[keep][k == b].max(axis=0))
    # bins inside the gap are empty
    inside = (tb > 30.0 + env.width) & (tb < 31.0 - env.width)
    assert inside.any() and np.isnan(lo[inside]).all()
