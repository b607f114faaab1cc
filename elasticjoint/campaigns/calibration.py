"""Thresholds for a target false-alarm rate, per detector, from the peaks of many collision-free runs.

The collision-free runs of a campaign are cut into windows of ``w`` seconds
(:func:`~elasticjoint.thresholds.window_maxima`, the same grid in every run)
and the peak of each component (``|sigma|``, ``|r_j|``, ``|r_total,j|``) in
each window is pooled over the runs. For a detector reading the components
``c`` with the rule "any component above its threshold":

1. each component gets the level ``u_c`` its own fitted tail
   (:func:`~elasticjoint.thresholds.fit_threshold`, Gumbel by default) puts at
   the target rate ``X``: this balances the components, so that none takes
   all the false alarms;
2. the detector's statistic per window is ``z = max_c peak_c / u_c`` (the
   window peak of ``max_c |x_c| / u_c``, as the max of maxima); its tail is
   fitted in turn and its level ``lambda`` for ``X`` taken;
3. the thresholds are ``eps_c = lambda u_c``: the detector as a whole fires
   ``X`` times per hour, not ``X`` per component;
4. the fit is checked against its own data: about ``W X w / 3600`` of the
   ``W`` windows should exceed ``lambda``; when far more do (Poisson tail
   probability below :data:`TAIL_CHECK_LEVEL`: peaks pooled over motions
   whose noise differs have a heavier tail than one Gumbel), the GEV is fitted
   instead, and if the windows refute it too, ``lambda`` is raised to the
   smallest level they do not refute.

The confidence interval is that of ``lambda`` (seeded parametric bootstrap)
applied to every ``u_c``; it leaves out the uncertainty of the balance
between the components, which moves where the alarms fall more than how
many there are.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..thresholds import ThresholdFit, fit_threshold
from .detectors import Detector, component_names, parse_detector

__all__ = ["DetectorCalibration", "Calibration", "calibrate", "load_calibration"]


@dataclass(frozen=True)
class DetectorCalibration:
    """One detector's thresholds.

    Attributes:
        detector: its name.
        thresholds: ``eps_c`` of its components (order of :meth:`Detector.components`).
        ci_low, ci_high: their confidence bounds.
        false_alarms_per_hour: the rate the fitted tail gives at the thresholds.
        observed_false_alarms: windows of the calibration data above the thresholds.
        scale: the fit of ``lambda`` (None when loaded from a file).
    """

    detector: str
    thresholds: tuple[float, ...]
    ci_low: tuple[float, ...]
    ci_high: tuple[float, ...]
    false_alarms_per_hour: float
    observed_false_alarms: int
    scale: ThresholdFit | None = None

    def array(self) -> np.ndarray:
        return np.asarray(self.thresholds, dtype=float)


@dataclass(frozen=True)
class Calibration:
    """The thresholds of a campaign's detectors for one robot and case.

    Attributes:
        robot, case: what they were calibrated for.
        n: joints.
        target_false_alarms_per_hour: the rate ``X``.
        window: block length [s].
        windows: collision-free windows used; quiet_hours: their time [h].
        detectors: by name.
        source: the file it was read from, or None.
    """

    robot: str
    case: str
    n: int
    target_false_alarms_per_hour: float
    window: float
    windows: int
    quiet_hours: float
    detectors: dict[str, DetectorCalibration] = field(default_factory=dict)
    source: str | None = None

    def thresholds(self) -> dict[str, np.ndarray]:
        """``eps`` per detector."""
        return {k: v.array() for k, v in self.detectors.items()}

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``calibration.json``)."""
        out: dict[str, Any] = {
            "target_false_alarms_per_hour": self.target_false_alarms_per_hour,
            "robot": self.robot,
            "case": self.case,
            "joints": self.n,
            "window": self.window,
            "windows": self.windows,
            "quiet_hours": self.quiet_hours,
            "detectors": {},
        }
        for name, d in self.detectors.items():
            det = parse_detector(name)
            entry: dict[str, Any] = {
                "threshold": det.thresholds_entry(d.array(), self.n),
                "false_alarms_per_hour": d.false_alarms_per_hour,
                "ci": [det.thresholds_entry(np.asarray(d.ci_low), self.n),
                       det.thresholds_entry(np.asarray(d.ci_high), self.n)],
                "components": [component_names(self.n)[c] for c in det.components(self.n)],
                "observed_false_alarms": d.observed_false_alarms,
            }
            if d.scale is not None:
                entry["fit"] = {k: v for k, v in d.scale.to_dict().items() if k != "rate_per_hour"}
            out["detectors"][name] = entry
        return out

    def write(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    def check_for(self, robot: str, case: str, detectors: Sequence[str]) -> None:
        """ParameterError unless these thresholds are for ``robot`` and ``case`` and hold every detector."""
        where = f" (calibration file {self.source})" if self.source else ""
        if robot != self.robot:
            raise ParameterError("calibration", self.source or self.robot,
                                 f"was calibrated for robot {self.robot!r}, not {robot!r}{where}")
        if case != self.case:
            raise ParameterError("calibration", self.source or self.case,
                                 f"was calibrated for case {self.case!r}, not {case!r}{where}")
        for d in detectors:
            if parse_detector(d).name not in self.detectors:
                raise ParameterError("detector", d, f"has no threshold in the calibration{where}; it has {sorted(self.detectors)}")


def _flat(entry: Any) -> list[float]:
    if isinstance(entry, dict):
        return [x for v in entry.values() for x in _flat(v)]
    if isinstance(entry, list):
        return [float(x) for x in entry]
    return [float(entry)]


def load_calibration(path: str | Path) -> Calibration:
    """Read a ``calibration.json`` written by a campaign.

    Raises:
        ParameterError: the file is missing or is not a campaign's calibration.
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text())
        n = int(d["joints"])
        dets = {}
        for name, e in d["detectors"].items():
            det = parse_detector(name)
            eps = _flat(e["threshold"])
            if len(eps) != det.components(n).size:
                raise ValueError(f"detector {name!r} has {len(eps)} thresholds, expected {det.components(n).size}")
            lo, hi = (_flat(x) for x in e["ci"])
            dets[det.name] = DetectorCalibration(det.name, tuple(eps), tuple(lo), tuple(hi),
                                                 float(e["false_alarms_per_hour"]), int(e.get("observed_false_alarms", 0)))
        return Calibration(str(d["robot"]), str(d["case"]), n, float(d["target_false_alarms_per_hour"]),
                           float(d["window"]), int(d["windows"]), float(d["quiet_hours"]), dets, str(p))
    except FileNotFoundError as exc:
        raise ParameterError("calibration", str(p), "no such file") from exc
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError("calibration", str(p), f"is not a campaign's calibration.json ({exc})") from exc


def _rate(fit: ThresholdFit, level: float) -> float:
    """False alarms per hour the fitted tail gives at ``level``."""
    from scipy import stats

    if not fit.params:
        return 0.0 if level >= fit.threshold else 3600.0 / fit.window
    dist = stats.gumbel_r if fit.distribution == "gumbel" else stats.genextreme
    return float(dist.sf(level, *fit.params)) * 3600.0 / fit.window


#: A fitted tail is refused when its own data exceed its threshold this improbably often (Poisson tail).
TAIL_CHECK_LEVEL = 0.01


def _consistent(z: np.ndarray, level: float, expected: float) -> bool:
    """True unless more windows of ``z`` exceed ``level`` than a Poisson count of mean ``expected`` gives
    with probability at least :data:`TAIL_CHECK_LEVEL`."""
    from scipy import stats

    observed = int(np.count_nonzero(z > level))
    return observed == 0 or float(stats.poisson.sf(observed - 1, expected)) >= TAIL_CHECK_LEVEL


def _checked_tail(fit: ThresholdFit, z: np.ndarray, window: float, rate: float, seed: int) -> ThresholdFit:
    """``fit``, or a heavier tail when the calibration windows themselves refute it.

    At ``rate`` alarms per hour about ``W rate w / 3600`` of the ``W`` windows
    should exceed the threshold. When far more do (a mixture of motions whose
    noise scales with the torque has a heavier tail than one Gumbel), the GEV
    is fitted instead; if its threshold is refuted too, the threshold is raised
    to the smallest level the windows do not refute (the fit's parameters are
    kept for the rate it reports).
    """
    expected = z.size * rate * window / 3600.0
    if _consistent(z, fit.threshold, expected):
        return fit
    if fit.distribution == "gumbel":
        gev = fit_threshold(z, window, rate, distribution="gev", seed=seed)
        if _consistent(z, gev.threshold, expected):
            return gev
        fit = gev
    ordered = np.sort(z)[::-1]
    for level in ordered:
        if _consistent(z, float(level), expected):
            break
    else:  # pragma: no cover - the largest window is always consistent
        level = float(ordered[0])
    scale = float(level) / fit.threshold
    return dataclasses.replace(
        fit, threshold=float(level), ci_low=fit.ci_low * scale, ci_high=fit.ci_high * scale
    )


def calibrate(
    peaks: np.ndarray,
    detectors: Sequence[str | Detector],
    *,
    n: int,
    rate_per_hour: float,
    window: float,
    robot: str,
    case: str,
    distribution: str = "gumbel",
    seed: int = 0,
) -> Calibration:
    """The thresholds of every detector (see the module docstring).

    Args:
        peaks: (W, 1 + 2n) window peaks of the components, pooled over collision-free runs.
        detectors: names or :class:`Detector` objects.
        n: joints.
        rate_per_hour: the target ``X``.
        window: the windows' length [s].
        robot, case: recorded with the thresholds.
        distribution: ``"gumbel"`` or ``"gev"``.
        seed: of the bootstrap.

    Raises:
        CalibrationError: the data cannot support the rate (too few windows, too much extrapolation).
    """
    peaks = np.asarray(peaks, dtype=float)
    if peaks.ndim != 2 or peaks.shape[1] != 1 + 2 * n:
        raise ParameterError("peaks", peaks.shape, f"must be (windows, {1 + 2 * n})")
    kw = {"distribution": distribution, "seed": seed}
    levels = np.array([fit_threshold(peaks[:, c], window, rate_per_hour, **kw).threshold for c in range(peaks.shape[1])])
    levels = np.where(levels > 0.0, levels, np.finfo(float).tiny)
    out: dict[str, DetectorCalibration] = {}
    for item in detectors:
        det = item if isinstance(item, Detector) else parse_detector(item)
        comps = det.components(n)
        u = levels[comps]
        z = (peaks[:, comps] / u).max(axis=1)
        fit = fit_threshold(z, window, rate_per_hour, **kw)
        fit = _checked_tail(fit, z, window, rate_per_hour, seed)
        eps = fit.threshold * u
        observed = int(np.count_nonzero(z > fit.threshold))
        out[det.name] = DetectorCalibration(
            det.name, tuple(float(x) for x in eps), tuple(float(x) for x in fit.ci_low * u),
            tuple(float(x) for x in fit.ci_high * u), _rate(fit, fit.threshold), observed, fit,
        )
    W = peaks.shape[0]
    return Calibration(robot, case, n, float(rate_per_hour), float(window), W, W * window / 3600.0, out)

