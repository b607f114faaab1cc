"""Detection thresholds from collision-free data, for a target false-alarm rate, by extreme-value statistics.

The largest ``|r_j|`` seen in a collision-free run says little about the rate
of false alarms: a threshold for one alarm per hour must come out of data much
shorter than an hour. Following the block-maxima method, the run is cut into
windows of length ``w`` (inside log segments, whole windows only), the peak
``|r_j|`` of each window is taken, and a Gumbel (or a GEV,
:data:`scipy.stats.gumbel_r` / :data:`scipy.stats.genextreme`) distribution is
fitted to the peaks by maximum likelihood. A threshold exceeded with
probability ``p = X w / 3600`` per window gives ``X`` false alarms per hour
(windows are about independent when ``w`` is several times the residual's time
constant ``1 / K_I``): it is the fitted distribution's upper ``p`` quantile.
The confidence interval is a seeded parametric bootstrap: peaks drawn from
the fit, refitted, the quantile taken again.

When the data cannot support the rate, :class:`~elasticjoint.errors.CalibrationError`
says so instead of returning a number:

* fewer than ``min_windows`` windows (default 20): the tail cannot be fitted;
* a return period ``3600 / X`` seconds more than ``max_extrapolation`` times
  (default 1000) the data's duration: the fit would be extrapolated beyond
  what the rule accepts (17 s of data support down to one alarm per 4.7 h).

The Gumbel default is the conservative choice with a few dozen peaks (a GEV
shape fitted to few peaks is uncertain, and a bounded fitted tail gives
thresholds below what the next hour may bring).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats

from ..errors import CalibrationError, ParameterError

__all__ = ["ThresholdFit", "block_maxima", "window_maxima", "fit_threshold"]

#: The tail models: ``"gumbel"`` (default) or ``"gev"``.
THRESHOLD_DISTRIBUTIONS = ("gumbel", "gev")


@dataclass(frozen=True)
class ThresholdFit:
    """A threshold for one signal and how it was obtained.

    Attributes:
        threshold: the level exceeded ``rate_per_hour`` times per hour [signal units].
        ci_low, ci_high: its bootstrap confidence interval at ``confidence``.
        confidence: e.g. 0.9.
        rate_per_hour: the target false-alarm rate ``X``.
        window: block length ``w`` [s] (a window; in a campaign, a whole run).
        windows: number of blocks fitted.
        duration: collision-free time covered by the blocks [s].
        exceedance_per_window: ``p = X w / 3600``, per block.
        distribution: ``"gumbel"`` or ``"gev"``; params: its scipy parameters.
        largest_peak: the largest block peak seen.
    """

    threshold: float
    ci_low: float
    ci_high: float
    confidence: float
    rate_per_hour: float
    window: float
    windows: int
    duration: float
    exceedance_per_window: float
    distribution: str
    params: tuple[float, ...]
    largest_peak: float

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["params"] = list(self.params)
        return d


def block_maxima(t: np.ndarray, values: np.ndarray, window: float, segment: np.ndarray | None = None) -> np.ndarray:
    """Peak ``|values|`` of each whole window of length ``window`` [s] inside each segment.

    Args:
        t: sample times (N,) [s].
        values: (N,) or (N, k) signal.
        window: block length [s].
        segment: segment of each sample (N,); windows never straddle two.

    Returns:
        (W,) or (W, k) peaks.
    """
    t = np.asarray(t, dtype=float)
    v = np.abs(np.asarray(values, dtype=float))
    seg = np.zeros(t.size, np.int64) if segment is None else np.asarray(segment)
    peaks = []
    for s in np.unique(seg):
        idx = np.flatnonzero(seg == s)
        if idx.size < 2:
            continue
        ts = t[idx]
        k = np.floor((ts - ts[0]) / window).astype(np.int64)
        whole = int(math.floor((ts[-1] - ts[0]) / window))  # windows 0..whole-1 are complete
        sel = k < whole
        if not sel.any():
            continue
        kk = k[sel]
        vv = v[idx][sel]
        bounds = np.flatnonzero(np.r_[True, np.diff(kk) != 0])
        peaks.append(np.maximum.reduceat(vv, bounds, axis=0))
    if not peaks:
        return np.zeros((0,) + v.shape[1:])
    return np.concatenate(peaks)


def window_maxima(t: np.ndarray, values: np.ndarray, window: float, quiet: np.ndarray | None = None) -> np.ndarray:
    """Peak ``|values|`` of each whole window ``[k w, (k + 1) w)`` of one run, quiet windows only.

    The per-run form of :func:`block_maxima` for pooling many short runs: the
    windows sit on a fixed grid from ``t[0]`` (the same in every run), and a
    window holding a sample where ``quiet`` is False (a contact and its
    settling) is dropped whole, so each peak is that of ``w`` seconds of
    collision-free signal.

    Args:
        t: sample times (N,) [s], evenly spaced.
        values: (N,) or (N, k) signal.
        window: block length ``w`` [s].
        quiet: (N,) True where the signal is collision-free (default: everywhere).

    Returns:
        (W,) or (W, k) peaks, in time order.
    """
    t = np.asarray(t, dtype=float)
    v = np.abs(np.asarray(values, dtype=float))
    w = float(window)
    if not (math.isfinite(w) and w > 0.0):
        raise ParameterError("window", window, "must be > 0 [s]")
    if t.size < 2:
        return np.zeros((0,) + v.shape[1:])
    k = np.floor((t - t[0]) / w + 1e-9).astype(np.int64)
    whole = int(math.floor((t[-1] - t[0]) / w + 1e-9))
    sel = k < whole
    if quiet is not None:
        loud = np.zeros(whole + 1, dtype=bool)
        loud[k[~np.asarray(quiet, dtype=bool)]] = True
        sel &= ~loud[k]
    if not sel.any():
        return np.zeros((0,) + v.shape[1:])
    kk = k[sel]
    bounds = np.flatnonzero(np.r_[True, np.diff(kk) != 0])
    return np.maximum.reduceat(v[sel], bounds, axis=0)


def check_calibration_data(
    windows: int,
    window: float,
    rate_per_hour: float,
    *,
    min_windows: int = 20,
    max_extrapolation: float = 1000.0,
    block: str = "window",
) -> float:
    """Check that ``windows`` blocks of ``window`` seconds can support ``rate_per_hour``; return ``p``.

    The rules of :func:`fit_threshold` (see the module docstring), usable before
    any data exist: a campaign checks them from its number of runs.

    Args:
        block: what a block is, for the messages (``"window"``; a campaign's blocks are ``"run"``).

    Returns:
        ``p = X w / 3600``, the exceedance probability per block.

    Raises:
        CalibrationError: too few blocks, a rate of one alarm per block or more,
            or a return period beyond ``max_extrapolation`` times the data's duration.
    """
    W, w, rate = int(windows), float(window), float(rate_per_hour)
    duration = W * w
    if W < min_windows:
        hint = "(more runs)" if block == "run" else "(more data, or a shorter window)"
        raise CalibrationError(
            f"only {W} collision-free {block}s of {w:g} s ({duration:g} s): the tail fit needs >= {min_windows} {hint}",
            W,
        )
    p = rate * w / 3600.0
    if p >= 1.0:
        raise CalibrationError(f"rate {rate:g}/h is one alarm per {block} of {w:g} s or more: not a threshold", rate)
    period = 3600.0 / rate
    if period > max_extrapolation * duration:
        raise CalibrationError(
            f"a rate of {rate:g}/h (one alarm per {period:g} s) extrapolates {period / duration:.0f}x beyond the "
            f"{duration:g} s of collision-free data; the limit is {max_extrapolation:g}x: give at least "
            f"{period / max_extrapolation:g} s or a higher rate",
            rate,
        )
    return p


def _fit(distribution: str, peaks: np.ndarray) -> tuple[float, ...]:
    if distribution == "gumbel":
        return tuple(float(x) for x in stats.gumbel_r.fit(peaks))
    return tuple(float(x) for x in stats.genextreme.fit(peaks))


def _quantile(distribution: str, params: Sequence[float], p: float) -> float:
    dist = stats.gumbel_r if distribution == "gumbel" else stats.genextreme
    return float(dist.isf(p, *params))


def fit_threshold(
    peaks: np.ndarray,
    window: float,
    rate_per_hour: float,
    *,
    distribution: str = "gumbel",
    confidence: float = 0.9,
    bootstrap: int = 200,
    seed: int = 0,
    min_windows: int = 20,
    max_extrapolation: float = 1000.0,
    block: str = "window",
) -> ThresholdFit:
    """The threshold for ``rate_per_hour`` false alarms from block peaks (see the module docstring).

    Raises:
        CalibrationError: too few blocks, or a rate beyond the extrapolation rule.
        ParameterError: a non-positive rate or window, an unknown distribution.
    """
    if distribution not in THRESHOLD_DISTRIBUTIONS:
        raise ParameterError("distribution", distribution, f"must be one of {THRESHOLD_DISTRIBUTIONS}")
    rate = float(rate_per_hour)
    w = float(window)
    if not (math.isfinite(rate) and rate > 0.0):
        raise ParameterError("rate_per_hour", rate_per_hour, "must be > 0 false alarms per hour")
    if not (math.isfinite(w) and w > 0.0):
        raise ParameterError("window", window, "must be > 0 [s]")
    peaks = np.asarray(peaks, dtype=float).ravel()
    W = peaks.size
    duration = W * w
    p = check_calibration_data(W, w, rate, min_windows=min_windows, max_extrapolation=max_extrapolation, block=block)
    if np.ptp(peaks) <= 0.0:
        level = float(peaks[0])
        return ThresholdFit(level, level, level, confidence, rate, w, W, duration, p, distribution, (), level)
    params = _fit(distribution, peaks)
    level = _quantile(distribution, params, p)
    rng = np.random.default_rng(seed)
    dist = stats.gumbel_r if distribution == "gumbel" else stats.genextreme
    levels = []
    for _ in range(int(bootstrap)):
        sample = dist.rvs(*params, size=W, random_state=rng)
        levels.append(_quantile(distribution, _fit(distribution, sample), p))
    lo, hi = np.quantile(levels, [(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0]) if levels else (level, level)
    return ThresholdFit(
        threshold=level,
        ci_low=float(lo),
        ci_high=float(hi),
        confidence=float(confidence),
        rate_per_hour=rate,
        window=w,
        windows=W,
        duration=duration,
        exceedance_per_window=p,
        distribution=distribution,
        params=params,
        largest_peak=float(peaks.max()),
    )


def fit_thresholds(
    t: np.ndarray,
    r: np.ndarray,
    rate_per_hour: float,
    *,
    window: float = 0.25,
    segment: np.ndarray | None = None,
    **kwargs: Any,
) -> list[ThresholdFit]:
    """:func:`fit_threshold` per column of ``r`` (N, n) from the samples' block maxima."""
    peaks = block_maxima(t, r, window, segment)
    if peaks.ndim == 1:
        peaks = peaks[:, None]
    return [fit_threshold(peaks[:, j], window, rate_per_hour, **kwargs) for j in range(peaks.shape[1])]
