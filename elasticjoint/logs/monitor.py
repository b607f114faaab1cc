"""Running the monitors over a robot's log: calibrate on a window, set thresholds, monitor, report.

:func:`monitor_log` is what ``elasticjoint monitor`` does:

1. which monitors the log allows (:func:`available_monitors`): link-side logs
   (``q``, ``dq``, ``tau_J``) give the link momentum residual; logs with
   motor signals and the motor torque (``theta``, ``dtheta``, ``tau_m``) also
   give the energy residual and the total momentum residual;
2. optionally, calibrate the model on the window ``T0-T1`` of the log
   (:mod:`elasticjoint.logs.calibration`);
3. thresholds per joint from the link residual inside the window (the whole
   log without a window), for a target false-alarm rate (:mod:`elasticjoint.detection.thresholds`);
4. the whole log, chunk by chunk: residuals to ``residuals.parquet`` (one
   row group per chunk), detections, floors (99th percentile and maximum of
   ``|r_j|`` outside the window) and the figure (a min/max envelope). Nothing
   of a chunk is kept once it is written: the floors come from fixed
   histograms and the figure from a fixed number of time bins
   (:mod:`elasticjoint.logs.stats`), so memory does not grow with the log's
   length (only the lists of gaps and detections do, one entry each).

Injected contacts (:class:`InjectedContact`) measure detection on real noise
and real model error: a force ``F`` at a point on a link would, with the same
motion, take ``tau_ext = J(q)^T F`` out of the joint torque sensors, so
``J^T F`` is subtracted from ``tau_J`` over the contact's interval.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._json import json_default
from ..detection.events import episodes
from ..detection.isolation import isolate_series
from ..detection.thresholds import ThresholdFit, block_maxima, fit_threshold
from ..errors import LogError
from ..measurement import Measurement
from ..model.robot import ElasticRobot
from ..monitors.momentum_residual import DEFAULT_MOMENTUM_GAIN, MomentumResidual
from ..monitors.stream import LinkMomentumStream
from .calibration import ModelCalibration, ModelCalibrationSettings, calibrate_model
from .deflection import LinkFromMotor
from .reader import LogChunk, LogReader
from .stats import AbsHistogram, MinMaxEnvelope

__all__ = ["InjectedContact", "calibrate_log", "monitor_log"]

#: What each monitor needs from a log.
MONITOR_REQUIREMENTS: dict[str, tuple[str, ...]] = {
    "momentum_link": ("q", "dq", "tau_J"),
    "energy": ("q", "dq", "theta", "dtheta", "tau_m"),
    "momentum_total": ("q", "dq", "theta", "dtheta", "tau_m"),
}

def available_monitors(signals: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per monitor: ``{"runs": bool, "reason": str}`` for a log with these signals."""
    out = {}
    for name, needs in MONITOR_REQUIREMENTS.items():
        missing = [s for s in needs if s not in signals]
        out[name] = {
            "runs": not missing,
            "reason": f"the log has {', '.join(needs)}" if not missing else f"the log has no {', '.join(missing)}",
        }
    return out


@dataclass(frozen=True)
class InjectedContact:
    """A contact added to a real log: ``tau_J -= J(q)^T F`` for ``onset <= t < onset + duration``.

    The force is constant in world axes, along the direction that gives the
    point the largest joint torques at the onset, scaled so that the largest
    ``|tau_ext,j|`` at the onset is ``torque`` [Nm] ("10 Nm-equivalent").

    Attributes:
        onset: [s]; duration: [s]; frame: link or frame carrying the point;
        offset: the point in the frame's axes [m]; torque: [Nm].
    """

    onset: float
    duration: float = 0.2
    frame: str = "iiwa_link_5"
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: float = 10.0


class _Injector:
    def __init__(self, robot: ElasticRobot, contacts: Sequence[InjectedContact]) -> None:
        self.robot = robot
        self.contacts = sorted(contacts, key=lambda c: c.onset)
        self.force: dict[int, np.ndarray] = {}

    def apply(self, t: np.ndarray, q: np.ndarray, tau_J: np.ndarray) -> np.ndarray:
        out = tau_J
        for i, c in enumerate(self.contacts):
            sel = np.flatnonzero((t >= c.onset) & (t < c.onset + c.duration))
            if sel.size == 0:
                continue
            if out is tau_J:
                out = tau_J.copy()
            if i not in self.force:
                J = self.robot.point_jacobian(q[sel[0]], c.frame, c.offset)
                u = np.linalg.svd(J)[0][:, 0]
                self.force[i] = u * (c.torque / np.max(np.abs(J.T @ u)))
            F = self.force[i]
            for k in sel:
                out[k] -= self.robot.point_jacobian(q[k], c.frame, c.offset).T @ F
        return out


def _chunks_in(reader: LogReader, t0: float, t1: float, progress: bool = False) -> Iterator[LogChunk]:
    for chunk in reader.chunks(progress=progress):
        if chunk.t[0] > t1:
            return
        sel = (chunk.t >= t0) & (chunk.t <= t1)
        if sel.any():
            yield LogChunk(chunk.t[sel], {k: v[sel] for k, v in chunk.signals.items()}, chunk.segment[sel], chunk.row[sel])


def _gather(reader: LogReader, t0: float, t1: float) -> dict[str, np.ndarray]:
    parts = list(_chunks_in(reader, t0, t1))
    if not parts:
        raise LogError(f"no samples in the window {t0:g}-{t1:g} s", reader.path)
    out = {"t": np.concatenate([c.t for c in parts]), "segment": np.concatenate([c.segment for c in parts])}
    for k in parts[0].signals:
        out[k] = np.vstack([c.signals[k] for c in parts])
    return out


def calibrate_log(
    reader: LogReader, robot: ElasticRobot, window: tuple[float, float] | None = None,
    settings: ModelCalibrationSettings | None = None,
) -> ModelCalibration:
    """Calibrate ``robot`` on the log's samples in ``window`` (default: the whole log).

    Raises:
        LogError: the log lacks q, dq or tau_J, or the window is empty.
        CalibrationError: see :func:`~elasticjoint.logs.calibration.calibrate_model`.
    """
    missing = [s for s in ("q", "dq", "tau_J") if s not in reader.signals]
    if missing:
        raise LogError(f"calibration needs q, dq and tau_J; the log has no {', '.join(missing)}", reader.path)
    t0, t1 = window if window is not None else (-math.inf, math.inf)
    d = _gather(reader, t0, t1)
    return calibrate_model(robot, d["t"], d["q"], d["dq"], d["tau_J"], d["segment"], settings)


class _Residuals:
    """The monitors the log allows, fed chunk by chunk, restarted at each segment."""

    def __init__(self, robot: ElasticRobot, allowed: dict[str, dict[str, Any]], gain: float, injector: _Injector | None,
                 deflection: LinkFromMotor | None = None):
        self.robot = robot
        self.deflection = deflection  # the log's q, dq are the motor's: the link's from tau_J
        self.n = robot.n
        self.link = LinkMomentumStream(robot, gain=gain) if allowed["momentum_link"]["runs"] else None
        self.total = MomentumResidual(robot, gain=gain, variant="total", friction=robot.motor_friction,
                                      name="r_total") if allowed["momentum_total"]["runs"] else None
        from ..monitors.energy_residual import EnergyResidual

        self.energy = EnergyResidual(robot, friction=robot.motor_friction) if allowed["energy"]["runs"] else None
        self.injector = injector
        self.segment = -1
        self.last_tau_m: np.ndarray | None = None

    def update(self, chunk: LogChunk) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        s = chunk.signals
        N = len(chunk)
        tau_J = s.get("tau_J")
        if tau_J is not None and self.injector is not None:
            tau_J = self.injector.apply(chunk.t, s["q"], tau_J)
        bounds = np.flatnonzero(np.r_[True, np.diff(chunk.segment) != 0, True])
        r = np.empty((N, self.n)) if self.link is not None else None
        rt = np.empty((N, self.n)) if self.total is not None else None
        sig = np.empty(N) if self.energy is not None else None
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            if chunk.segment[a] != self.segment:
                self.segment = int(chunk.segment[a])
                for m in (self.link, self.total, self.energy, self.deflection):
                    if m is not None:
                        m.reset()
                self.last_tau_m = None
            if r is not None:
                q, dq = s["q"][a:b], s["dq"][a:b]
                if self.deflection is not None:
                    # from the logged torque: an injected contact keeps the link's motion (the motor's shifts)
                    q, dq = self.deflection.update(chunk.t[a:b], q, dq, s["tau_J"][a:b])
                r[a:b] = self.link.update(chunk.t[a:b], q, dq, tau_J[a:b],
                                          s.get("dtheta", s["dq"])[a:b])
            if rt is not None or sig is not None:
                zeros = np.zeros(self.n)
                tj = tau_J if tau_J is not None else np.zeros((N, self.n))
                for k in range(a, b):
                    meas = Measurement(float(chunk.t[k]), s["q"][k], s["dq"][k], s["theta"][k], s["dtheta"][k], tj[k])
                    held = self.last_tau_m if self.last_tau_m is not None else zeros  # the command of the interval
                    if rt is not None:
                        rt[k] = self.total.update(float(chunk.t[k]), meas, held)
                    if sig is not None:
                        sig[k] = self.energy.update(float(chunk.t[k]), meas, held)
                    self.last_tau_m = s["tau_m"][k]
        if r is not None:
            out["r"] = r
        if rt is not None:
            out["r_total"] = rt
        if sig is not None:
            out["sigma"] = sig
        return out


def _deflection(reader: LogReader, calibration: ModelCalibration | None) -> LinkFromMotor | None:
    """The link's q, dq from the log's motor-side ones, if the calibration identified joint stiffness."""
    if calibration is None or calibration.stiffness is None:
        return None
    period = reader.scan.median_period
    if not period == period:  # not read yet: the first chunk's
        period = float(np.median(np.diff(next(reader.chunks()).t)))
    return LinkFromMotor(calibration.compliance, period)


def _thresholds_from(reader: LogReader, robot: ElasticRobot, window: tuple[float, float], gain: float,
                     rate: float, block: float, deflection: LinkFromMotor | None = None,
                     **kwargs: Any) -> list[ThresholdFit]:
    allowed = {"momentum_link": {"runs": True}, "momentum_total": {"runs": False}, "energy": {"runs": False}}
    res = _Residuals(robot, allowed, gain, None, deflection)
    peaks = []
    for chunk in _chunks_in(reader, *window):
        r = res.update(chunk)["r"]
        # settle: drop each segment's first 5 time constants (the residual starts from zero)
        keep = np.ones(len(chunk), bool)
        for s in np.unique(chunk.segment):
            start = reader.scan.segments[s][0]
            keep &= ~((chunk.segment == s) & (chunk.t < start + 5.0 / gain))
        peaks.append(block_maxima(chunk.t[keep], r[keep], block, chunk.segment[keep]))
    # a window split across chunks gives two partial peaks: whole windows per chunk only (block_maxima)
    P = np.vstack([p for p in peaks if p.size]) if any(p.size for p in peaks) else np.zeros((0, robot.n))
    return [fit_threshold(P[:, j], block, rate, **kwargs) for j in range(robot.n)]


def monitor_log(
    reader: LogReader,
    robot: ElasticRobot,
    out: str | Path,
    *,
    calibrate_window: tuple[float, float] | None = None,
    calibration: ModelCalibration | None = None,
    settings: ModelCalibrationSettings | None = None,
    gain: float = DEFAULT_MOMENTUM_GAIN,
    rate_per_hour: float = 1.0,
    block: float = 0.25,
    inject: Sequence[InjectedContact] = (),
    merge_gap: float = 0.05,
    figure: bool = True,
    progress: bool = False,
    seed: int = 0,
    compare_uncalibrated: bool = True,
) -> dict[str, Any]:
    """Calibrate, set thresholds and monitor a whole log; write ``out/residuals.parquet``,
    ``out/summary.json`` and ``out/residuals.png``; return the summary.

    Args:
        reader: the log.
        robot: the monitor's model before calibration.
        out: output directory.
        calibrate_window: ``(T0, T1)`` [s]: calibrate and fit thresholds there;
            None: no calibration, thresholds from the whole log (taken as collision-free).
        calibration: an existing calibration to use instead of identifying one.
        settings: calibration settings.
        gain: ``K_I`` [1/s].
        rate_per_hour: target false alarms per hour.
        block: extreme-value block length [s].
        inject: contacts to inject (validation).
        merge_gap: detections closer than this are one [s].
        figure: write the figure (needs matplotlib).
        progress: progress bars.
        seed: seed of the thresholds' bootstrap.
        compare_uncalibrated: also run the uncalibrated model for the floors before
            calibration (twice the rigid-body work).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    allowed = available_monitors(reader.signals)
    if not allowed["momentum_link"]["runs"] and not allowed["momentum_total"]["runs"]:
        raise LogError("no monitor can run: " + "; ".join(f"{k}: {v['reason']}" for k, v in allowed.items()), reader.path)
    uncalibrated = robot
    if calibration is None and calibrate_window is not None:
        calibration = calibrate_log(reader, robot, calibrate_window, settings)
    model = calibration.apply(robot) if calibration is not None else robot
    window = calibrate_window if calibrate_window is not None else (-math.inf, math.inf)
    if not allowed["momentum_link"]["runs"]:
        raise LogError("thresholds need the link momentum residual (q, dq, tau_J)", reader.path)
    fits = _thresholds_from(reader, model, window, gain, rate_per_hour, block, _deflection(reader, calibration),
                            seed=seed)
    eps = np.array([f.threshold for f in fits])

    settle = 5.0 / float(np.min(gain))  # [s]
    injector = _Injector(model, inject) if inject else None
    res = _Residuals(model, allowed, gain, injector, _deflection(reader, calibration))
    raw = _Residuals(uncalibrated, {**allowed, "momentum_total": {"runs": False}, "energy": {"runs": False}}, gain,
                     _Injector(uncalibrated, inject) if inject else None) if (
        calibration is not None and compare_uncalibrated) else None
    n = robot.n
    floors, floors_raw = AbsHistogram(n), AbsHistogram(n)
    events: list[dict[str, Any]] = []
    current: dict[str, Any] | None = None
    envelope = MinMaxEnvelope(n)  # the figure's signal: a fixed size whatever the log's length
    writer = None
    try:
        for chunk in reader.chunks(progress=progress):
            sig = res.update(chunk)
            r = sig["r"]
            outside = ~((chunk.t >= window[0]) & (chunk.t <= window[1]))
            if inject:
                for c in inject:
                    outside &= ~((chunk.t >= c.onset) & (chunk.t < c.onset + c.duration + 5.0 / gain))
            floors.add(r[outside])
            if raw is not None:
                floors_raw.add(raw.update(chunk)["r"][outside])
            above = np.abs(r) > eps
            # a segment's first 5 time constants are not monitored: the residual restarts there (as for the thresholds)
            starts = np.asarray([seg[0] for seg in reader.scan.segments])[chunk.segment]
            above[chunk.t < starts + settle] = False
            detected = above.any(axis=1)
            isolated = isolate_series(r, eps)
            cols = {"t": chunk.t, "segment": chunk.segment.astype(np.int32)}
            for j in range(n):
                cols[f"r_{j + 1}"] = r[:, j]
            for j in range(n):
                cols[f"threshold_{j + 1}"] = np.full(len(chunk), eps[j])
            cols["detected"] = detected
            cols["isolated_link"] = isolated.astype(np.int16)
            for name in ("r_total", "sigma"):
                if name in sig:
                    v = sig[name]
                    if v.ndim == 1:
                        cols[name] = v
                    else:
                        for j in range(n):
                            cols[f"{name}_{j + 1}"] = v[:, j]
            table = pa.table(cols)
            if writer is None:
                writer = pq.ParquetWriter(out / "residuals.parquet", table.schema)
            writer.write_table(table)
            # detections: the chunk's episodes of `detected`, the first one joined to the last chunk's open one
            for a, b in episodes(chunk.t, detected, merge_gap, chunk.segment):
                rows = a + np.flatnonzero(detected[a : b + 1])
                seen = above[rows]
                t_a, t_b, seg = float(chunk.t[a]), float(chunk.t[b]), int(chunk.segment[a])
                joints = {int(j) + 1 for j in np.flatnonzero(seen.any(axis=0))}
                peak = float(np.max(np.where(seen, np.abs(r[rows]), 0.0)))
                if current is not None and t_a - current["end"] <= merge_gap and seg == current["segment"]:
                    current["end"] = t_b
                    current["joints"] |= joints
                    current["peak"] = max(current["peak"], peak)
                else:
                    if current is not None:
                        events.append(current)
                    current = {"start": t_a, "end": t_b, "segment": seg, "joints": joints, "peak": peak}
            envelope.add(chunk.t, r)
    finally:
        if writer is not None:
            writer.close()
    if current is not None:
        events.append(current)
    for e in events:
        e["joints"] = sorted(e["joints"])
    scan = reader.scan
    names = robot.joint_names
    moving = None
    summary: dict[str, Any] = {
        "log": scan.to_dict(),
        "robot": robot.name,
        "monitors": allowed,
        "gain": gain,
        "settle": settle,
        "segments": scan.to_dict()["segments"],
        "calibration_window": list(calibrate_window) if calibrate_window is not None else None,
        "floor_p99": dict(zip(names, map(float, floors.percentile(99.0)), strict=True)),
        "floor_max": dict(zip(names, map(float, floors.maxima), strict=True)),
        "thresholds": {j: f.to_dict() for j, f in zip(names, fits, strict=True)},
        "detections": [{k: e[k] for k in ("start", "end", "joints", "peak")} for e in events],
        "calibration": calibration.to_dict() if calibration is not None else None,
    }
    if calibration is not None:
        moving = calibration.moving
        summary["moving_joints"] = [j for j, m in zip(names, moving, strict=True) if m]
    if raw is not None:
        summary["floor_p99_uncalibrated"] = dict(zip(names, map(float, floors_raw.percentile(99.0)), strict=True))
        summary["floor_max_uncalibrated"] = dict(zip(names, map(float, floors_raw.maxima), strict=True))
    if inject:
        summary["injected"] = _injection_report(inject, events, injector)
        inside = [(c.onset, c.onset + c.duration + 5.0 / gain) for c in inject]
        summary["false_alarms"] = [
            {k: e[k] for k in ("start", "end", "joints", "peak")} for e in events
            if not any(a <= e["start"] <= b for a, b in inside) and not (window[0] <= e["start"] <= window[1])
        ]
    else:
        summary["false_alarms"] = [
            {k: e[k] for k in ("start", "end", "joints", "peak")} for e in events
            if not (window[0] <= e["start"] <= window[1])
        ]
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default))
    if figure:
        _figure(out / "residuals.png", envelope, eps, names, window, inject)
    return summary


def _injection_report(inject: Sequence[InjectedContact], events: list[dict[str, Any]], injector: _Injector | None) -> list[dict[str, Any]]:
    out = []
    for i, c in enumerate(sorted(inject, key=lambda c: c.onset)):
        hit = next((e for e in events if c.onset <= e["end"] and e["start"] <= c.onset + c.duration), None)
        already = hit is not None and hit["start"] < c.onset  # an alarm running at the onset detects nothing
        if already:
            hit = None
        force = injector.force.get(i) if injector is not None else None
        out.append({
            "onset": c.onset, "duration": c.duration, "frame": c.frame, "torque": c.torque,
            "force": None if force is None else [float(x) for x in force],
            "detected": hit is not None,
            "alarm_at_onset": already,
            "delay": None if hit is None else max(0.0, hit["start"] - c.onset),
            "joints": None if hit is None else hit["joints"],
        })
    return out


def _figure(path: Path, envelope: MinMaxEnvelope, eps: np.ndarray, names: Sequence[str],
            window: tuple[float, float], inject: Sequence[InjectedContact]) -> None:
    from ..plotting.figure import figure_grid

    t, lo, hi = envelope.series()
    n = envelope.n
    fig, grid = figure_grid(n, 1, figsize=(10, 1.4 * n + 1), layout="tight", sharex=True)
    axes = grid[:, 0]
    for j, ax in enumerate(axes):
        ax.fill_between(t, lo[:, j], hi[:, j], color="C0", lw=0.6, step="mid")  # min/max per bin
        ax.axhline(eps[j], color="C3", lw=0.8)
        ax.axhline(-eps[j], color="C3", lw=0.8)
        if math.isfinite(window[0]):
            ax.axvspan(window[0], window[1], color="0.9", zorder=0)
        for c in inject:
            ax.axvspan(c.onset, c.onset + c.duration, color="C1", alpha=0.3, zorder=0)
        ax.set_ylabel(f"r_{j + 1} [Nm]", fontsize=8)
        ax.set_title(names[j], fontsize=8, loc="left")
    axes[-1].set_xlabel("t [s]")
    fig.savefig(path, dpi=110)


