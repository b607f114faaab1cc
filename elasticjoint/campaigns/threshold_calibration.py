"""Thresholds for a target false-alarm rate, per detector, from the peaks of many collision-free runs.

The collision-free runs of a campaign are cut into windows of ``w`` seconds
(:func:`~elasticjoint.detection.thresholds.window_maxima`, the same grid in every run),
and the peak of each component (``|sigma|``, ``|r_j|``, ``|r_total,j|``, ``|r_j| / L_j``) in
each window is kept with the run it came from. The runs, not the windows,
are the independent samples: the windows of one run share its motion, and
the residuals' noise scales with the motion (the torque sensors' noise is a
fraction of the torque), so windows pooled over motions are a mixture whose
tail one fit of the pooled peaks puts far too low. The blocks of the
extreme-value fit are therefore the runs (block length ``T``, a run's quiet
time): for a detector reading the components ``c`` with the rule "any
component above its threshold":

1. each component gets the level ``u_c`` its own fitted tail of run peaks
   (:func:`~elasticjoint.detection.thresholds.fit_threshold`, Gumbel by default) puts at
   the target rate ``X`` (exceeded in a fraction ``X T / 3600`` of the runs):
   this balances the components, so that none takes all the false alarms;
2. the detector's statistic per window is ``z = max_c peak_c / u_c`` (the
   window peak of ``max_c |x_c| / u_c``, as the max of maxima), and its run
   peak ``Z``; a run that alarms does so in ``k`` windows on average (the
   cluster size, at least 1: counted on the runs whose peaks are among the
   highest :data:`CLUSTER_TOP` of the runs, then again at the level found if
   that is lower), so ``Z``'s tail is fitted and its level ``lambda`` taken
   where ``X T / (3600 k)`` of the runs exceed it: ``X`` alarm windows per
   hour. Counted below ``lambda`` (clusters shrink as the level rises), ``k``
   errs large, and the rate low;
3. the thresholds are ``eps_c = lambda u_c``: the detector as a whole fires
   ``X`` times per hour, not ``X`` per component (the balance of step 1 is
   one of alarming runs: components whose alarms cluster differently share
   the alarm windows less evenly);
4. the fit is checked against its own data: about ``E = R X T / (3600 k)``
   of the ``R`` runs should exceed ``lambda``; when far more do (Poisson tail
   probability below :data:`TAIL_CHECK_LEVEL`), the GEV is fitted instead,
   and if the runs refute it too, ``lambda`` is the runs' own order statistic
   (exceeded by ``max(1, round(E))`` runs), its rate the windows above it.

Runs whose peaks of a statistic agree to :data:`REPEAT_RTOL` (a residual the
noise does not reach, on a path every run repeats) give nothing to fit
across runs: they repeat one run, whose windows are the blocks instead (and
must be enough: :func:`check_runs`). :data:`METHODS` names each detector's way.

The confidence interval is that of ``lambda`` (seeded parametric bootstrap of
the run peaks, or of the runs for the order statistic) applied to every
``u_c``; it leaves out the uncertainty of the balance between the components
and of ``k``. A 1/h threshold from runs of 10 s is the run peaks' quantile at
``1 / (360 k)``: a few hundred runs put it within its interval, a few dozen
do not hold the motions whose torques are largest (``CAMPAIGNS.md`` gives
the held-out counts).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..detection.thresholds import ThresholdFit, check_calibration_data, fit_threshold
from ..errors import CalibrationError, ParameterError
from .detectors import Detector, component_names, parse_detector

__all__ = ["DetectorCalibration", "ThresholdCalibration", "calibrate_thresholds", "load_threshold_calibration"]


@dataclass(frozen=True)
class DetectorCalibration:
    """One detector's thresholds.

    Attributes:
        detector: its name.
        thresholds: ``eps_c`` of its components (order of :meth:`Detector.components`).
        ci_low, ci_high: their confidence bounds.
        false_alarms_per_hour: the rate the fitted tail gives at the thresholds.
        observed_false_alarms: windows of the calibration data above the thresholds.
        cluster_size: windows above the level per run above it (``k``).
        method: how the level was found, a key of :data:`METHODS`.
        scale: the fit of ``lambda`` to the run peaks (None when loaded from a file).
        fit: the fit's record as a file holds it (tail parameters and intervals), when loaded
            from one: written back as it was.
    """

    detector: str
    thresholds: tuple[float, ...]
    ci_low: tuple[float, ...]
    ci_high: tuple[float, ...]
    false_alarms_per_hour: float
    observed_false_alarms: int
    cluster_size: float = 1.0
    method: str = "gumbel"
    scale: ThresholdFit | None = None
    fit: dict[str, Any] | None = None

    def array(self) -> np.ndarray:
        return np.asarray(self.thresholds, dtype=float)


@dataclass(frozen=True)
class ThresholdCalibration:
    """The thresholds of a campaign's detectors for one robot and case.

    Attributes:
        robot, case: what they were calibrated for.
        n: joints.
        target_false_alarms_per_hour: the rate ``X``.
        window: the windows' length [s] (false alarms are counted per window).
        windows: collision-free windows used; quiet_hours: their time [h].
        runs: the collision-free runs they came from; block: a run's quiet time [s], the fit's block.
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
    runs: int
    block: float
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
            "runs": self.runs,
            "block": self.block,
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
                "cluster_size": d.cluster_size,
                "method": d.method,
            }
            if d.scale is not None:
                entry["fit"] = {k: v for k, v in d.scale.to_dict().items() if k != "rate_per_hour"}
            elif d.fit is not None:
                entry["fit"] = d.fit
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


def _entry_values(det: Detector, entry: Any, n: int, what: str) -> list[float]:
    """A detector's values (thresholds or interval bounds) in the order of its components.

    An any-of detector's entry is read by leaf name (not in the file's order); ValueError names
    the detector and what is wrong."""
    if entry is None:
        raise ValueError(f"detector {det.name!r} has no {what}")
    if len(det.leaves) > 1 and isinstance(entry, dict):
        missing = [leaf for leaf in det.leaves if leaf not in entry]
        if missing:
            raise ValueError(f"detector {det.name!r} has no {what} for {', '.join(missing)}")
        entry = {leaf: entry[leaf] for leaf in det.leaves}
    try:
        vals = _flat(entry)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"detector {det.name!r} has a {what} that is not numbers: {entry!r}") from exc
    if len(vals) != det.components(n).size:
        raise ValueError(f"detector {det.name!r} has {len(vals)} {what}s, expected {det.components(n).size}")
    return vals


def _check_thresholds(name: str, eps: list[float], n: int, path: Path) -> None:
    """ParameterError unless every threshold is a finite number > 0 (a NaN never fires, -1 always does)."""
    comps = parse_detector(name).components(n)
    for c, x in zip(comps, eps, strict=True):
        if not (np.isfinite(x) and x > 0.0):
            raise ParameterError(
                "calibration", str(path),
                f"detector {name!r} has threshold {x!r} for {component_names(n)[c]}: every threshold must be a finite "
                "number > 0 (a NaN or an infinite threshold never fires, a negative one always does)",
            )


def load_threshold_calibration(path: str | Path) -> ThresholdCalibration:
    """Read a ``calibration.json`` written by a campaign.

    Raises:
        ParameterError: the file is missing or is not a campaign's calibration, or a threshold is
            missing or is not a finite number > 0 (the message names the detector and the value).
    """
    p = Path(path)
    try:
        d = json.loads(p.read_text())
        n = int(d["joints"])
        dets = {}
        for name, e in d["detectors"].items():
            det = parse_detector(name)
            eps = _entry_values(det, e.get("threshold"), n, "threshold")
            _check_thresholds(det.name, eps, n, p)
            lo, hi = (_entry_values(det, x, n, "interval bound") for x in e["ci"])
            fit = e.get("fit")
            dets[det.name] = DetectorCalibration(det.name, tuple(eps), tuple(lo), tuple(hi),
                                                 float(e["false_alarms_per_hour"]), int(e.get("observed_false_alarms", 0)),
                                                 float(e["cluster_size"]), str(e["method"]),
                                                 fit=dict(fit) if isinstance(fit, dict) else None)
        return ThresholdCalibration(str(d["robot"]), str(d["case"]), n, float(d["target_false_alarms_per_hour"]),
                           float(d["window"]), int(d["windows"]), float(d["quiet_hours"]), int(d["runs"]),
                           float(d["block"]), dets, str(p))
    except FileNotFoundError as exc:
        raise ParameterError("calibration", str(p), "no such file") from exc
    except KeyError as exc:
        raise ParameterError("calibration", str(p), f"is not a campaign's calibration.json (no key {exc}; one "
                             "written by an earlier version: calibrate again, in a new directory)") from exc
    except (OSError, ValueError, TypeError, AttributeError) as exc:
        if isinstance(exc, ParameterError) and exc.name == "calibration":  # a threshold, named
            raise
        raise ParameterError("calibration", str(p), f"is not a campaign's calibration.json ({exc})") from exc


#: A fitted tail is refused when its own data exceed its threshold this improbably often (Poisson tail).
TAIL_CHECK_LEVEL = 0.01
#: The cluster size is first measured on the runs whose peaks are this fraction of the highest (at least 5 runs).
CLUSTER_TOP = 0.05
#: Runs whose peaks agree to this relative spread repeat one run (a residual the noise does not reach, on a
#: path every run follows; batches of different sizes leave differences of 1e-14).
REPEAT_RTOL = 1e-6
#: How a detector's level was found (``DetectorCalibration.method``).
METHODS = {
    "gumbel": "Gumbel tail of the runs' peaks",
    "gev": "GEV tail of the runs' peaks (the Gumbel's refuted by the runs)",
    "empirical": "the runs' own order statistic (both tails refuted by the runs)",
    "repeated": "Gumbel tail of one run's windows (every run repeats it)",
}


def consistent_with_rate(z: np.ndarray, level: float, expected: float) -> bool:
    """True unless more of ``z`` exceed ``level`` than a Poisson count of mean ``expected`` gives
    with probability at least :data:`TAIL_CHECK_LEVEL`."""
    from scipy import stats

    observed = int(np.count_nonzero(z > level))
    return observed == 0 or float(stats.poisson.sf(observed - 1, expected)) >= TAIL_CHECK_LEVEL


def _rate(fit: ThresholdFit, level: float, cluster: float) -> float:
    """Alarm windows per hour the fitted tail of block peaks gives at ``level``, ``cluster`` windows per alarming block."""
    from scipy import stats

    if not fit.params:
        return 0.0 if level >= fit.threshold else 3600.0 * cluster / fit.window
    dist = stats.gumbel_r if fit.distribution == "gumbel" else stats.genextreme
    return float(dist.sf(level, *fit.params)) * 3600.0 * cluster / fit.window


def checked_tail(fit: ThresholdFit, Z: np.ndarray, block: float, rate: float, seed: int,
                  max_extrapolation: float) -> tuple[ThresholdFit, str]:
    """``fit``, or another level when the runs themselves refute it; with its method (:data:`METHODS`).

    At ``rate`` per hour about ``E = R rate T / 3600`` of the ``R`` runs of ``T``
    seconds should exceed the threshold. When far more do, the GEV is fitted
    instead; if the runs refute it too, the level is the runs' own: the one
    exceeded by ``j = max(1, round(E))`` of them (an order statistic, its
    interval from a seeded bootstrap of the runs).
    """
    expected = Z.size * rate * block / 3600.0
    if consistent_with_rate(Z, fit.threshold, expected):
        return fit, fit.distribution
    if fit.distribution == "gumbel":
        gev = fit_threshold(Z, block, rate, distribution="gev", seed=seed, block="run",
                            max_extrapolation=max_extrapolation)
        if consistent_with_rate(Z, gev.threshold, expected):
            return gev, "gev"
    j = min(max(1, int(round(expected))), Z.size - 1)
    level = float(np.sort(Z)[::-1][j])  # exceeded by j runs (ties aside)
    rng = np.random.default_rng(seed)
    boot = np.sort(rng.choice(Z, size=(200, Z.size), replace=True), axis=1)[:, ::-1][:, j]
    lo, hi = np.quantile(boot, [(1.0 - fit.confidence) / 2.0, (1.0 + fit.confidence) / 2.0])
    return dataclasses.replace(fit, threshold=level, ci_low=float(lo), ci_high=float(hi), distribution="empirical",
                               params=()), "empirical"


def cluster_size(z: Sequence[np.ndarray], level: float | None = None, top: float = CLUSTER_TOP) -> float:
    """Windows above ``level`` per run above it: how many windows an alarming run holds, ``k >= 1``.

    Args:
        z: one array of window statistics per run.
        level: where to count; default: the level the highest ``top`` of the runs reach (at least 5 runs,
            at most all).
        top: see ``level``.

    Raises:
        ParameterError: no runs, or no run above ``level``.
    """
    peaks = np.array([float(np.max(x)) for x in z])
    if peaks.size == 0:
        raise ParameterError("z", "no runs", "the cluster size needs the window statistics of at least one run")
    if level is None:
        m = min(peaks.size, max(5, int(np.ceil(top * peaks.size))))
        level = float(np.sort(peaks)[-m])
    counts = [int(np.count_nonzero(x >= level)) for x, pk in zip(z, peaks, strict=True) if pk >= level]
    if not counts:
        raise ParameterError("level", level, f"no run reaches it (the highest peaks at {peaks.max():g})")
    return max(1.0, float(np.mean(counts)))


def _runs(peaks: np.ndarray, counts: Any) -> np.ndarray:
    """The windows' peaks as (runs, windows per run, components); ParameterError for counts that do not fit."""
    c = np.asarray(counts)
    if c.ndim != 1 or not np.issubdtype(c.dtype, np.integer):
        raise ParameterError("counts", counts, "must be the windows of each run: whole numbers, one per run")
    if c.size == 0:
        raise ParameterError("counts", "no runs", "the thresholds need the windows of at least one run")
    bad = np.flatnonzero(c <= 0)
    if bad.size:
        raise ParameterError(f"counts[{int(bad[0])}]", int(c[bad[0]]), "must be a number of windows >= 1")
    if int(c.sum()) != peaks.shape[0]:
        raise ParameterError("counts", f"sum {int(c.sum())}", f"must add up to the {peaks.shape[0]} windows of peaks")
    other = np.flatnonzero(c != c[0])
    if other.size:
        raise ParameterError(f"counts[{int(other[0])}]", int(c[other[0]]),
                             f"must be equal to counts[0] = {int(c[0])}: the runs' peaks are the blocks of one fit, "
                             "each of one run's quiet time")
    return peaks.reshape(c.size, int(c[0]), peaks.shape[1])


def _repeats(run_peaks: np.ndarray) -> bool:
    """The runs' peaks are one number (to :data:`REPEAT_RTOL`): the runs repeat one run."""
    return float(np.ptp(run_peaks)) <= REPEAT_RTOL * float(np.max(np.abs(run_peaks)))


def _repeated(windows: np.ndarray, window: float, rate: float, kw: dict[str, Any], name: str) -> ThresholdFit:
    """The fit of the windows of runs that repeat one run (their largest value per window: one run)."""
    try:
        return fit_threshold(windows.max(axis=0), window, rate, **{**kw, "block": "window"})
    except CalibrationError as exc:
        raise CalibrationError(
            f"every run gives the same peaks of {name} (a residual the noise does not reach, on a path every run "
            f"repeats), so one run's windows are all the data: {exc}; longer runs give more", exc.value,
        ) from exc


def _level(windows: np.ndarray, window: float, rate: float, kw: dict[str, Any], name: str) -> ThresholdFit:
    """One statistic's level for ``rate`` from its (runs, windows) peaks: the fit of the runs' peaks, or
    of one run's windows when the runs repeat one run (the only variation there is)."""
    run_peaks = windows.max(axis=1)
    if _repeats(run_peaks):
        return _repeated(windows, window, rate, kw, name)
    return fit_threshold(run_peaks, windows.shape[1] * window, rate, **kw)


def _runs_fit(Z: np.ndarray, block: float, rate: float, cluster: float, kw: dict[str, Any]) -> ThresholdFit:
    """The fit of the runs' peaks ``Z`` at ``rate / cluster`` alarming runs per hour; the extrapolation
    rule stays the target's (``rate`` per hour), not the runs'."""
    return fit_threshold(Z, block, rate / cluster, **{**kw, "max_extrapolation": kw["max_extrapolation"] * cluster})


def check_runs(runs: int, windows_per_run: int, window: float, rate_per_hour: float, *, repeatable: bool) -> None:
    """Before any run: CalibrationError unless ``runs`` runs of ``windows_per_run`` windows can give
    thresholds for ``rate_per_hour`` (the rules of :func:`~elasticjoint.detection.thresholds.check_calibration_data`,
    the runs as blocks; with ``repeatable``, runs that may repeat one path, one run's windows too)."""
    check_calibration_data(runs, windows_per_run * window, rate_per_hour, block="run")
    if repeatable:
        try:
            check_calibration_data(windows_per_run, window, rate_per_hour)
        except CalibrationError as exc:
            raise CalibrationError(
                f"the runs follow one path, so a residual the noise does not reach repeats one run, whose "
                f"windows are then all its data: {exc}; longer runs give more", exc.value,
            ) from exc


def calibrate_thresholds(
    peaks: np.ndarray,
    detectors: Sequence[str | Detector],
    *,
    counts: Sequence[int] | np.ndarray,
    n: int,
    rate_per_hour: float,
    window: float,
    robot: str,
    case: str,
    distribution: str = "gumbel",
    seed: int = 0,
    max_extrapolation: float = 1000.0,
) -> ThresholdCalibration:
    """The thresholds of every detector (see the module docstring).

    Args:
        peaks: (W, 1 + 3n) window peaks of the components (:func:`~.detectors.component_names`) of
            collision-free runs, run after run.
        detectors: names or :class:`Detector` objects.
        counts: the windows of each run (equal, adding up to W).
        n: joints.
        rate_per_hour: the target ``X``.
        window: the windows' length [s].
        robot, case: recorded with the thresholds.
        distribution: ``"gumbel"`` or ``"gev"``.
        seed: of the bootstraps.
        max_extrapolation: the return period ``3600 / X`` may be at most this many times the data's duration.

    Raises:
        CalibrationError: the runs cannot support the rate (too few runs, too much extrapolation).
        ParameterError: peaks or counts of the wrong shape, peaks that are not finite.
    """
    peaks = np.asarray(peaks, dtype=float)
    names = component_names(n)
    if peaks.ndim != 2 or peaks.shape[1] != len(names):
        raise ParameterError("peaks", peaks.shape, f"must be (windows, {len(names)}): the columns {', '.join(names)}")
    if not np.all(np.isfinite(peaks)):
        row, col = np.argwhere(~np.isfinite(peaks))[0]
        raise ParameterError(f"peaks[{row}, {names[col]}]", float(peaks[row, col]), "must be finite")
    per_run = _runs(peaks, counts)
    R, k = per_run.shape[:2]
    block = k * float(window)
    kw = {"distribution": distribution, "seed": seed, "block": "run", "max_extrapolation": max_extrapolation}
    levels = np.array([_level(per_run[:, :, c], float(window), rate_per_hour, kw, names[c]).threshold
                       for c in range(peaks.shape[1])])
    levels = np.where(levels > 0.0, levels, np.finfo(float).tiny)
    out: dict[str, DetectorCalibration] = {}
    for item in detectors:
        det = item if isinstance(item, Detector) else parse_detector(item)
        comps = det.components(n)
        u = levels[comps]
        z = (per_run[:, :, comps] / u).max(axis=2)  # (R, k) window statistics
        Z = z.max(axis=1)
        if _repeats(Z):
            cluster, method = 1.0, "repeated"
            fit = _repeated(z, float(window), rate_per_hour, kw, det.name)
            rate = _rate(fit, fit.threshold, 1.0)
        else:
            # X alarm windows per hour = X / k alarming runs; k measured at the top runs, then where the
            # level falls if that is lower (more runs above it: k where the alarms are)
            top = sorted(Z)[-min(R, max(5, int(np.ceil(CLUSTER_TOP * R))))]
            cluster = cluster_size(list(z), level=top)
            fit = _runs_fit(Z, block, rate_per_hour, cluster, kw)
            if fit.threshold < top:
                cluster = cluster_size(list(z), level=fit.threshold)
                fit = _runs_fit(Z, block, rate_per_hour, cluster, kw)
            fit, method = checked_tail(fit, Z, block, rate_per_hour / cluster, seed, max_extrapolation * cluster)
            if method == "empirical":
                rate = float(np.count_nonzero(z > fit.threshold)) * 3600.0 / (R * block)
            else:
                rate = _rate(fit, fit.threshold, cluster)
        eps = fit.threshold * u
        observed = int(np.count_nonzero(z > fit.threshold))
        out[det.name] = DetectorCalibration(
            det.name, tuple(float(x) for x in eps), tuple(float(x) for x in fit.ci_low * u),
            tuple(float(x) for x in fit.ci_high * u), rate, observed, cluster, method, fit,
        )
    W = peaks.shape[0]
    return ThresholdCalibration(robot, case, n, float(rate_per_hour), float(window), W, W * window / 3600.0, R, block, out)
