"""Summaries of a residual over a log of any length in a fixed amount of memory.

:func:`~elasticjoint.logs.monitor.monitor_log` reads a log chunk by chunk and
keeps nothing of a chunk once it is written out: what the summary and the
figure need is accumulated here, in arrays whose size does not depend on the
log's length.

* :class:`AbsHistogram`: per column, counts of ``|x|`` in fixed bins (zero,
  then 6000 geometric bins from 1e-6 to 1e6, each 0.46 % wide) and the
  maximum. :meth:`AbsHistogram.percentile` returns the upper edge of the bin
  holding the quantile: never below the exact sample quantile (as
  :func:`numpy.percentile` with ``method="inverted_cdf"`` gives it), and above
  it by at most one bin, 0.46 % of the value (for values between 1e-6 and 1e6;
  outside, the first or last edge). 336 kB for 7 columns.
* :class:`MinMaxEnvelope`: per column, the minimum and maximum of ``x`` in
  time bins, at most ``2 * bins`` of them: when the log outgrows them, pairs of
  bins merge and the bin width doubles. Plotting the envelope draws every
  peak of a signal of millions of samples with a few thousand points.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__ = ["AbsHistogram", "MinMaxEnvelope"]

#: The bin edges of :class:`AbsHistogram` [the values' unit]: 0, then 1e-6 .. 1e6 geometric, 0.46 % wide.
HISTOGRAM_EDGES = np.r_[0.0, np.geomspace(1e-6, 1e6, 6001)]
HISTOGRAM_EDGES.setflags(write=False)


class AbsHistogram:
    """Counts of ``|x_j|`` in :data:`HISTOGRAM_EDGES` bins, and ``max |x_j|``, for ``n`` columns.

    Args:
        n: the number of columns.
    """

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.counts = np.zeros((self.n, HISTOGRAM_EDGES.size - 1), np.int64)
        self.maxima = np.zeros(self.n)

    @property
    def samples(self) -> int:
        """Rows added so far."""
        return int(self.counts[0].sum()) if self.n else 0

    def add(self, values: np.ndarray) -> None:
        """Count the rows of ``values`` (N, n)."""
        a = np.abs(np.asarray(values, dtype=float))
        if a.shape[1:] != (self.n,):
            raise ParameterError("values", a.shape, f"must have shape (N, {self.n})")
        if a.shape[0] == 0:
            return
        self.maxima = np.maximum(self.maxima, a.max(axis=0))
        top = HISTOGRAM_EDGES.size - 2
        for j in range(self.n):
            # bin i holds edges[i] <= |x| < edges[i + 1]; beyond the last edge: the last bin
            idx = np.clip(np.searchsorted(HISTOGRAM_EDGES, a[:, j], side="right") - 1, 0, top)
            self.counts[j] += np.bincount(idx, minlength=top + 1)

    def percentile(self, q: float) -> np.ndarray:
        """The ``q``-th percentile of ``|x_j|`` per column, to one bin above (NaN with no data)."""
        if not 0.0 <= float(q) <= 100.0:
            raise ParameterError("q", q, "must be a percentile in [0, 100]")
        out = np.full(self.n, np.nan)
        for j in range(self.n):
            c = np.cumsum(self.counts[j])
            if c[-1] == 0:
                continue
            rank = max(1, int(np.ceil(float(q) / 100.0 * c[-1])))  # the rank-th smallest |x|
            i = int(np.searchsorted(c, rank))
            out[j] = min(HISTOGRAM_EDGES[i + 1], self.maxima[j])
        return out


class MinMaxEnvelope:
    """Per time bin and column, the minimum and maximum of a signal, in at most ``2 * bins`` bins.

    Args:
        n: the number of columns.
        bins: the envelope keeps between ``bins`` and ``2 * bins`` bins once the
            signal is long enough to fill them.

    Times must increase from one :meth:`add` to the next.
    """

    def __init__(self, n: int, bins: int = 2000) -> None:
        if int(bins) < 1:
            raise ParameterError("bins", bins, "must be >= 1")
        self.n = int(n)
        self.bins = int(bins)
        self.origin: float | None = None
        self.width = 0.0
        self.lo = np.full((2 * self.bins, self.n), np.inf)
        self.hi = np.full((2 * self.bins, self.n), -np.inf)

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        """Add samples at increasing times ``t`` (N,) [s] with ``values`` (N, n)."""
        t = np.asarray(t, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.size == 0:
            return
        if self.origin is None:
            self.origin = float(t[0])
            d = np.diff(t)
            self.width = float(np.median(d)) if d.size and np.median(d) > 0.0 else 1e-3
        k = np.floor((t - self.origin) / self.width).astype(np.int64)
        while k[-1] >= self.lo.shape[0]:
            self._coarsen()
            k //= 2
        starts = np.flatnonzero(np.r_[True, np.diff(k) != 0])
        at = k[starts]
        self.lo[at] = np.minimum(self.lo[at], np.minimum.reduceat(v, starts, axis=0))
        self.hi[at] = np.maximum(self.hi[at], np.maximum.reduceat(v, starts, axis=0))

    def _coarsen(self) -> None:
        half = self.lo.shape[0] // 2
        lo = np.minimum(self.lo[0::2], self.lo[1::2])
        hi = np.maximum(self.hi[0::2], self.hi[1::2])
        self.lo[:half], self.lo[half:] = lo, np.inf
        self.hi[:half], self.hi[half:] = hi, -np.inf
        self.width *= 2.0

    def series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, lo, hi)``: bin centres [s] and the bins' minima and maxima, NaN where a bin is empty."""
        if self.origin is None:
            return np.zeros(0), np.zeros((0, self.n)), np.zeros((0, self.n))
        filled = np.isfinite(self.lo).any(axis=1)
        last = int(np.flatnonzero(filled)[-1]) + 1
        t = self.origin + (np.arange(last) + 0.5) * self.width
        lo = np.where(np.isfinite(self.lo[:last]), self.lo[:last], np.nan)
        hi = np.where(np.isfinite(self.hi[:last]), self.hi[:last], np.nan)
        return t, lo, hi
