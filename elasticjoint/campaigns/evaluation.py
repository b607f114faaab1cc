"""Reading a campaign's runs: detection, delay, false alarms, isolation, identification, ROC.

Per run (on the worker, from the residual signals and the contact intervals
only, :func:`contact_run_rows`), per detector and contact:

* ``detected``: the detector's statistic ``z`` (:mod:`~elasticjoint.campaigns.detectors`)
  exceeds 1 at a sample in ``(start, end + detect_after]``; ``delay``: the first such
  sample minus ``start`` [s] (NaN if missed); ``peak``: the largest ``z`` there
  (the contact is detected at threshold scale ``s`` when ``peak > s``).
* ``isolated_joint``: for a detector with a momentum leaf, :func:`~elasticjoint.detection.isolation.isolate`
  on that leaf at the sample where its ``z`` peaks; ``isolation_correct``:
  whether it names the joint that moves the struck link.
* ``identification_error``: the mean relative error ``|F_hat - F| / |F|`` of the
  force identified at the (known) contact point from the leaf's residual,
  :func:`~elasticjoint.detection.identification.contact_force`, once the residual has
  settled (from ``start + 5 / K_I`` to ``end``, every 10 ms; NaN for a
  contact shorter than that).
* ``false_alarms``: windows of ``w`` seconds outside the contacts and their
  settling (``settle`` after each: alarms there are the contact's aftermath,
  neither detections nor false alarms) in which the detector fires (``window_peaks > 1``), and
  ``quiet_time`` their total length [s]; carried by the run's first row only,
  so that sums over rows are totals.

Over a campaign (:func:`summarize`, :func:`roc`): detection probability,
median and 95th-percentile delay, false alarms per hour, isolation accuracy,
identification error, by detector and by contact size, link and profile; the
ROC curve of each detector, detection probability against false alarms per
hour as every threshold is scaled together.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from ..detection.events import quiet_mask
from ..detection.isolation import isolate
from ..detection.thresholds import window_maxima
from ..model.robot import ElasticRobot
from .detectors import RESIDUAL_OF, Detector, component_matrix, parse_detector
from .generator import CampaignConfig, ContactDraw, RunDraw

__all__ = ["summarize", "roc", "breakdown"]

#: The columns of ``runs.parquet``, in order.
COLUMNS = (
    "run", "twin", "seed", "detector", "threshold", "contact", "link", "joint", "magnitude", "profile",
    "start", "end", "detected", "delay", "peak", "isolated_joint", "isolation_correct",
    "identification_error", "false_alarms", "quiet_time", "window_peaks",
)


def _force_at(c: ContactDraw, t: np.ndarray) -> np.ndarray:
    f = np.asarray(c.force)
    scale = (t - c.start) / (c.end - c.start) if c.profile == "ramp" else np.ones_like(t)
    return scale[:, None] * f


def _identification_error(robot: ElasticRobot, c: ContactDraw, t: np.ndarray, q: np.ndarray, r: np.ndarray,
                          settling: float, every: int = 10) -> float:
    idx = np.flatnonzero((t >= c.start + settling) & (t <= c.end))[::every]
    if idx.size == 0:
        return float("nan")
    truth = _force_at(c, t[idx])
    errs = []
    for k, f in zip(idx, truth, strict=True):
        J = robot.point_jacobian(q[k], c.link, c.offset)
        f_hat = np.linalg.lstsq(J.T, r[k], rcond=None)[0]
        errs.append(np.linalg.norm(f_hat - f) / np.linalg.norm(f))
    return float(np.mean(errs))


def _row(draw: RunDraw, twin: bool, det: Detector, eps: np.ndarray) -> dict:
    return {
        "run": draw.index, "twin": twin, "seed": draw.noise_seed, "detector": det.name,
        "threshold": [float(x) for x in eps], "contact": "", "link": "", "joint": 0, "magnitude": np.nan,
        "profile": "", "start": np.nan, "end": np.nan, "detected": None, "delay": np.nan, "peak": np.nan,
        "isolated_joint": 0, "isolation_correct": None, "identification_error": np.nan,
        "false_alarms": 0, "quiet_time": 0.0, "window_peaks": [],
    }


def contact_run_rows(
    config: CampaignConfig,
    draw: RunDraw,
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    q: np.ndarray,
    robot: ElasticRobot,
    thresholds: Mapping[str, np.ndarray],
    momentum_settling: float,
) -> list[dict]:
    """The rows of one run with contacts, one per detector and contact (see the module docstring)."""
    n = robot.n
    X = component_matrix(signals, n)
    quiet = quiet_mask(t, draw.contacts, config.settle)
    windows = [(t > c.start) & (t <= c.end + config.detect_after) for c in draw.contacts]
    ident: dict[str, list[float]] = {}
    rows = []
    for name in config.detectors:
        det = parse_detector(name)
        eps = np.asarray(thresholds[det.name], dtype=float)
        comps = det.components(n)
        Z = (X[:, comps] / eps).max(axis=1)
        peaks = window_maxima(t, Z, config.window, quiet)
        leaf = det.momentum_leaf
        if leaf is not None and leaf not in ident:
            r = np.asarray(signals[RESIDUAL_OF[leaf]])
            ident[leaf] = [_identification_error(robot, c, t, q, r, momentum_settling) for c in draw.contacts]
        for j, (c, m) in enumerate(zip(draw.contacts, windows, strict=True)):
            row = _row(draw, False, det, eps)
            zc, tc = Z[m], t[m]
            above = zc > 1.0
            detected = bool(above.any())
            row.update(
                contact=c.label, link=c.link, joint=c.joint, magnitude=c.magnitude, profile=c.profile,
                start=c.start, end=c.end, detected=detected, peak=float(zc.max()) if zc.size else 0.0,
                delay=float(tc[int(np.argmax(above))] - c.start) if detected else np.nan,
            )
            if leaf is not None:
                row["identification_error"] = ident[leaf][j]
                if detected:
                    sel = np.array([x == leaf for x in _leaf_of(det, n)])
                    lc, leps = comps[sel], eps[sel]
                    k = int(np.argmax((X[m][:, lc] / leps).max(axis=1)))
                    joint = isolate(X[m][k, lc], leps)
                    row.update(isolated_joint=joint, isolation_correct=joint == c.joint)
            if j == 0:
                row.update(false_alarms=int(np.count_nonzero(peaks > 1.0)), quiet_time=peaks.size * config.window,
                           window_peaks=[float(x) for x in peaks])
            rows.append(row)
    return rows


def _leaf_of(det: Detector, n: int) -> list[str]:
    """The leaf of each of the detector's components."""
    out: list[str] = []
    for leaf in det.leaves:
        out.extend([leaf] * (1 if leaf == "sigma" else n))
    return out


def free_run_rows(
    config: CampaignConfig, draw: RunDraw, peaks: np.ndarray, n: int, thresholds: Mapping[str, np.ndarray]
) -> list[dict]:
    """The rows of one collision-free run from its component window peaks (W, 1 + 3n), one per detector."""
    rows = []
    for name in config.detectors:
        det = parse_detector(name)
        eps = np.asarray(thresholds[det.name], dtype=float)
        z = (peaks[:, det.components(n)] / eps).max(axis=1) if peaks.size else np.zeros(0)
        row = _row(draw, True, det, eps)
        row.update(false_alarms=int(np.count_nonzero(z > 1.0)), quiet_time=z.size * config.window,
                   window_peaks=[float(x) for x in z])
        rows.append(row)
    return rows


def _q(x: pd.Series, p: float) -> float:
    x = x.dropna()
    return float(np.quantile(x, p)) if len(x) else float("nan")


def summarize(rows: pd.DataFrame, by: Sequence[str] = ()) -> pd.DataFrame:
    """Per detector (and ``by`` columns of the contact rows): the campaign's statistics.

    Columns: ``contacts``, ``detection_probability``, ``delay_median``, ``delay_p95`` [s],
    ``false_alarms``, ``quiet_hours``, ``false_alarms_per_hour`` (all quiet time,
    twins and runs with contacts; not split by ``by``), ``isolation_accuracy``
    (of the detected contacts), ``identification_error`` (median).
    """
    contacts = rows[rows["contact"] != ""]
    fa = rows.groupby("detector").agg(false_alarms=("false_alarms", "sum"), quiet_time=("quiet_time", "sum"))
    keys = ["detector", *by]
    out = []
    for key, g in contacts.groupby(keys, sort=False) if len(contacts) else []:
        key = key if isinstance(key, tuple) else (key,)
        det = key[0]
        det_rows = g[g["detected"].astype(bool)]
        iso = det_rows["isolation_correct"].dropna()
        out.append({
            **dict(zip(keys, key, strict=True)),
            "contacts": len(g),
            "detection_probability": float(g["detected"].astype(bool).mean()),
            "delay_median": _q(g["delay"], 0.5),
            "delay_p95": _q(g["delay"], 0.95),
            "isolation_accuracy": float(iso.astype(bool).mean()) if len(iso) else float("nan"),
            "identification_error": _q(g["identification_error"], 0.5),
            "false_alarms": int(fa.loc[det, "false_alarms"]),
            "quiet_hours": float(fa.loc[det, "quiet_time"]) / 3600.0,
        })
    if not out:  # collision-free campaign: false alarms only
        for det, f in fa.iterrows():
            out.append({"detector": det, "contacts": 0, "false_alarms": int(f["false_alarms"]),
                        "quiet_hours": float(f["quiet_time"]) / 3600.0})
    df = pd.DataFrame(out)
    df["false_alarms_per_hour"] = df["false_alarms"] / df["quiet_hours"].where(df["quiet_hours"] > 0)
    return df


def breakdown(rows: pd.DataFrame, magnitude_bins: Sequence[float]) -> dict[str, pd.DataFrame]:
    """:func:`summarize` by contact size (bins of ``magnitude`` [N]), link and profile."""
    contacts = rows[rows["contact"] != ""].copy()
    if not len(contacts):
        return {}
    labels = [f"{a:g}-{b:g} N" for a, b in zip(magnitude_bins[:-1], magnitude_bins[1:], strict=True)]
    contacts["size"] = pd.cut(contacts["magnitude"], list(magnitude_bins), labels=labels, include_lowest=True).astype(str)
    full = pd.concat([contacts, rows[rows["contact"] == ""]])
    full["size"] = full["size"].fillna("")
    return {by: summarize(full, (by,)) for by in ("size", "link", "profile")}


def roc(rows: pd.DataFrame, scales: np.ndarray | None = None) -> pd.DataFrame:
    """Detection probability and false alarms per hour with every threshold scaled by ``s``.

    Returns:
        A frame with columns ``detector, scale, detection_probability, false_alarms_per_hour``.
    """
    s = np.geomspace(0.2, 5.0, 57) if scales is None else np.asarray(scales, dtype=float)
    out = []
    for det, g in rows.groupby("detector", sort=False):
        peaks = np.sort(np.concatenate([np.asarray(w, dtype=float) for w in g["window_peaks"]] or [np.zeros(0)]))
        hours = float(g["quiet_time"].sum()) / 3600.0
        contact_peaks = np.asarray(g.loc[g["contact"] != "", "peak"], dtype=float)
        for scale in s:
            fa = peaks.size - np.searchsorted(peaks, scale, side="right")
            out.append({
                "detector": det, "scale": float(scale),
                "detection_probability": float(np.mean(contact_peaks > scale)) if contact_peaks.size else float("nan"),
                "false_alarms_per_hour": fa / hours if hours > 0 else float("nan"),
            })
    return pd.DataFrame(out)
