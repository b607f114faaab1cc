"""Collision classification from residual features: phase 5 of the collision event pipeline.

Everything here is computed from what the robot itself measures: the
momentum residual ``r`` with its thresholds ``eps``, the link positions and
velocities. An *episode* is an interval where some ``|r_j| > eps_j``
(episodes at most ``merge_gap`` apart are one). The identified force is
``|F_hat| = |(J_c^T)^+ r|`` with ``J_c`` the positional Jacobian of the far
end of the isolated link (the tool tip for the last link): exact for a
contact there, a lower bound of the force magnitude for a contact nearer the
joint (the same torque needs a larger force on a shorter lever).

The rules (:class:`ClassificationRules` holds their numbers):

1. **Time course.** The main episode (the one with the largest identified
   force) is *transient* if it lasts less than ``transient_duration``.
   Otherwise it is *clamping* if the identified force keeps rising while the
   robot is (nearly) still: the least-squares slope of ``|F_hat|`` over the
   episode's samples with link speed ``|q'| < still_speed`` exceeds
   ``rise_rate`` (the robot pushes into something that does not give way);
   else *quasi-static* (a steady contact, e.g. the robot stopped and holds).
2. **Severity.** *Severe* if the episode's peak identified force exceeds the
   struck region's permissible force for that time course (transient, or
   quasi-static for quasi-static and clamping contacts), *light* otherwise.
3. **Repetition.** *Repetitive* if there are at least ``repetitive_count`` episodes.
4. **Intent.** *Intended* if the isolated link is the tool's (the last link)
   and the onset is slow: the identified force rises (from the sample before
   the episode) by less than ``intended_onset_rate`` times ``onset_window``
   over the first ``onset_window`` of the episode;
   *accidental* otherwise (a fast onset, or anywhere else on the arm).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..detection.events import episodes
from ..detection.isolation import isolate_series
from ..errors import ParameterError
from ..model.robot import ElasticRobot
from .regions import BodyRegion, body_region

__all__ = ["ClassificationRules", "Classification"]

#: The time courses rule 1 tells apart.
TIME_COURSES = ("transient", "quasi-static", "clamping")


@dataclass(frozen=True)
class ClassificationRules:
    """The numbers of the rules (module docstring).

    Attributes:
        transient_duration: episodes shorter than this are transient [s].
        rise_rate: slope of the identified force while still above which a long contact is clamping [N/s].
        still_speed: link speed ``|q'|`` below which the robot counts as still [rad/s].
        repetitive_count: episodes from which the contact is repetitive.
        merge_gap: episodes at most this far apart are one [s].
        onset_window: the window after an episode's start that measures the onset [s].
        intended_onset_rate: the force rise over the onset window below which the onset is slow [N/s].
    """

    transient_duration: float = 0.5
    rise_rate: float = 5.0
    still_speed: float = 0.05
    repetitive_count: int = 3
    merge_gap: float = 0.05
    onset_window: float = 0.1
    intended_onset_rate: float = 200.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (np.isfinite(value) and value > 0):
                raise ParameterError(name, value, "must be a finite number > 0")


@dataclass(frozen=True)
class EventFeatures:
    """Features of the main episode of a run (and the episode count).

    Attributes:
        start, end: the main episode [s].
        duration: ``end - start`` [s].
        peak_force: its largest identified force [N].
        onset_rate: the identified force's rise over the first ``onset_window``, divided by it [N/s].
        still_slope: the slope of the identified force over the samples with the robot still [N/s]
            (0 with fewer than 3 such samples).
        still_fraction: the fraction of the episode's samples with the robot still.
        isolated_link: the struck link by the residual (1-based), at the peak.
        episodes: how many episodes the run has.
    """

    start: float
    end: float
    duration: float
    peak_force: float
    onset_rate: float
    still_slope: float
    still_fraction: float
    isolated_link: int
    episodes: int


@dataclass(frozen=True)
class Classification:
    """The verdict of the rules.

    Attributes:
        severity: ``"light"`` or ``"severe"``.
        time_course: one of :data:`TIME_COURSES`.
        repetitive: at least ``repetitive_count`` episodes.
        intent: ``"intended"`` or ``"accidental"``.
        permissible_force: the limit the severity was judged against [N].
        features: what the rules looked at.
    """

    severity: str
    time_course: str
    repetitive: bool
    intent: str
    permissible_force: float
    features: EventFeatures

    @property
    def label(self) -> str:
        """``severity/time course[/repetitive]/intent``, e.g. ``"severe/clamping/accidental"``."""
        parts = [self.severity, self.time_course] + (["repetitive"] if self.repetitive else []) + [self.intent]
        return "/".join(parts)




def _slope(t: np.ndarray, y: np.ndarray) -> float:
    if t.size < 3 or np.ptp(t) == 0.0:
        return 0.0
    tc = t - t.mean()
    return float(np.dot(tc, y - y.mean()) / np.dot(tc, tc))


def event_features(
    t: ArrayLike,
    r: ArrayLike,
    thresholds: ArrayLike,
    force: ArrayLike,
    speed: ArrayLike,
    rules: ClassificationRules | None = None,
) -> EventFeatures | None:
    """The features of the main episode, or None if the residual never exceeds its thresholds.

    Args:
        t: sample times [s] (N,).
        r: momentum residual [Nm] (N, n).
        thresholds: ``eps_j`` [Nm] (n,) or scalar.
        force: identified force magnitude [N] (N,).
        speed: link speed ``|q'|`` [rad/s] (N,).
        rules: the rules' numbers.
    """
    rules = rules or ClassificationRules()
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    force = np.asarray(force, dtype=float)
    speed = np.asarray(speed, dtype=float)
    eps = np.broadcast_to(np.asarray(thresholds, dtype=float), r.shape[1:])
    above = np.any(np.abs(r) > eps, axis=1)
    eps_list = episodes(t, above, rules.merge_gap)
    if not eps_list:
        return None
    peaks = [float(np.max(force[a : b + 1])) for a, b in eps_list]
    i = int(np.argmax(peaks))
    a, b = eps_list[i]
    tt, ff, ss = t[a : b + 1], force[a : b + 1], speed[a : b + 1]
    k_peak = a + int(np.argmax(ff))
    window = tt <= tt[0] + rules.onset_window
    before = float(force[a - 1]) if a > 0 else 0.0  # the force just before the episode (0: not detected)
    onset = float((np.max(ff[window]) - before) / rules.onset_window)
    still = ss < rules.still_speed
    iso = isolate_series(r[k_peak : k_peak + 1], eps)
    return EventFeatures(
        start=float(tt[0]),
        end=float(tt[-1]),
        duration=float(tt[-1] - tt[0]),
        peak_force=peaks[i],
        onset_rate=onset,
        still_slope=_slope(tt[still], ff[still]),
        still_fraction=float(still.mean()),
        isolated_link=int(iso[0]),
        episodes=len(eps_list),
    )


def classify(
    features: EventFeatures,
    region: BodyRegion | str,
    tool_link: int,
    rules: ClassificationRules | None = None,
) -> Classification:
    """Apply the rules of the module docstring to ``features``.

    Args:
        features: from :func:`event_features`.
        region: the struck body region (its permissible forces).
        tool_link: the link that carries the tool (1-based; the last link).
        rules: the rules' numbers.
    """
    rules = rules or ClassificationRules()
    region = body_region(region)
    if features.duration < rules.transient_duration:
        course = "transient"
    elif features.still_slope > rules.rise_rate:
        course = "clamping"
    else:
        course = "quasi-static"
    limit = region.permissible_force("transient" if course == "transient" else "clamped")
    severity = "severe" if features.peak_force > limit else "light"
    intended = features.isolated_link == tool_link and features.onset_rate < rules.intended_onset_rate
    return Classification(
        severity=severity,
        time_course=course,
        repetitive=features.episodes >= rules.repetitive_count,
        intent="intended" if intended else "accidental",
        permissible_force=limit,
        features=features,
    )


def identified_force(robot: ElasticRobot, q: ArrayLike, r: ArrayLike, thresholds: ArrayLike) -> np.ndarray:
    """``|F_hat|`` [N] per sample: ``(J_c^T)^+ r`` at the far end of the isolated link (0 where none).

    The far end of link ``k`` is the origin of joint ``k + 1``; for the last link, the tool tip.
    """
    q = np.asarray(q, dtype=float)
    r = np.asarray(r, dtype=float)
    iso = isolate_series(r, np.broadcast_to(np.asarray(thresholds, dtype=float), r.shape[1:]))
    model, data = robot.model, robot.model.createData()
    tip = robot.frame_id(robot.tip_frame)
    out = np.zeros(q.shape[0])
    for k in np.flatnonzero(iso):
        link = int(iso[k])
        if link == robot.n:
            J = pin.computeFrameJacobian(model, data, q[k], tip, pin.LOCAL_WORLD_ALIGNED)[:3]
        else:
            pin.computeJointJacobians(model, data, q[k])
            J = pin.getJointJacobian(model, data, link + 1, pin.LOCAL_WORLD_ALIGNED)[:3]
            J[:, link:] = 0.0  # the point belongs to link k: joints beyond it do not move it
        out[k] = float(np.linalg.norm(np.linalg.lstsq(J.T, r[k], rcond=None)[0]))
    return out


def classify_run(
    robot: ElasticRobot,
    t: ArrayLike,
    q: ArrayLike,
    dq: ArrayLike,
    r: ArrayLike,
    thresholds: ArrayLike,
    region: BodyRegion | str,
    rules: ClassificationRules | None = None,
) -> Classification | None:
    """Classify a run's main contact from its log (None if nothing was detected)."""
    force = identified_force(robot, q, r, thresholds)
    speed = np.linalg.norm(np.asarray(dq, dtype=float), axis=1)
    features = event_features(t, r, thresholds, force, speed, rules)
    if features is None:
        return None
    return classify(features, region, robot.n, rules)
