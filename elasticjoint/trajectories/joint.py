"""Joint-space trajectories for any serial arm: rest-to-rest waypoint splines and limit checks.

* :func:`joint_trajectory`: rest-to-rest polynomial segments through joint
  waypoints (zero velocity and acceleration at every waypoint; ``"quintic"``,
  the minimum-jerk profile, or ``"septic"``, which also has zero jerk there).
* :func:`joint_limit_violations`: where a trajectory leaves the URDF position limits.

Every trajectory is a :class:`PlannedTrajectory`: arrays ``t, q, dq, ddq,
d3q, d4q`` on a uniform grid and ``sample(times)``, like
:class:`elasticjoint.trajectories.report_path.JointTrajectory`, so that
:class:`~elasticjoint.simulation.control.MotorPDController` takes it for any ``n``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_rates
from ..errors import ParameterError
from ..model.robot import ElasticRobot
from .protocols import Sampler, Trajectory

__all__ = [
    "PlannedTrajectory",
    "SampledTrajectory",
    "WaypointSpline",
    "joint_trajectory",
    "joint_limit_violations",
]


# Rest-to-rest timing laws s(tau), tau in [0, 1]: power-series coefficients.
_LAW_COEFFS: dict[str, tuple[float, ...]] = {
    # 10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and acceleration at both ends
    "quintic": (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
    # 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: zero velocity, acceleration and jerk
    "septic": (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0),
}
#: The timing laws of :class:`WaypointSpline`.
TIMING_LAWS = tuple(_LAW_COEFFS)
_MAX_ORDER = 4


def _law_derivatives(tau: np.ndarray, law: str, order: int) -> list[np.ndarray]:
    """``[s(tau), s'(tau), ..., s^(order)(tau)]`` (derivatives with respect to tau)."""
    poly = np.polynomial.Polynomial(_LAW_COEFFS[law])
    out = []
    for _ in range(order + 1):
        out.append(poly(tau))
        poly = poly.deriv()
    return out


def _check_order(order: int) -> int:
    if isinstance(order, bool) or order not in range(0, _MAX_ORDER + 1):
        raise ParameterError("order", order, f"must be an integer in 0..{_MAX_ORDER}")
    return int(order)


def _times_1d(times: ArrayLike, name: str = "times") -> np.ndarray:
    arr = np.atleast_1d(np.asarray(times, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, times, "must be a non-empty 1-D array of finite times [s]")
    return arr


def control_grid(period: float, duration: float) -> np.ndarray:
    _, periods = check_rates(period, period, duration)
    return np.arange(periods + 1) * float(period)


@dataclass(frozen=True, eq=False)
class PlannedTrajectory:
    """A joint trajectory on a uniform time grid; arrays read-only, shape (N, n).

    The same fields as :class:`elasticjoint.trajectories.report_path.JointTrajectory`, for any
    number of joints, so that :class:`~elasticjoint.simulation.control.MotorPDController`
    takes it.

    Attributes:
        t: times [s] (N,): a uniform grid starting at 0 for the controller and
            :func:`~elasticjoint.experiments.run_scenario` (any times for a :meth:`sample`).
        q, dq, ddq: joint positions [rad or m] and their first two derivatives.
        d3q, d4q: third and fourth derivatives, or None.
        sampler: ``sampler(times, order) -> (q, dq, ..., up to order)`` giving
            the trajectory at arbitrary times (used by :meth:`sample`).
        info: how it was made (kind, waypoints, IK errors...).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    d3q: np.ndarray | None = None
    d4q: np.ndarray | None = None
    sampler: Callable[[np.ndarray, int], tuple[np.ndarray, ...]] | None = field(default=None, repr=False)
    info: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        if t.size < 1 or not np.all(np.isfinite(t)):
            raise ParameterError("t", self.t, "must be a non-empty array of finite times [s]")
        t.setflags(write=False)
        object.__setattr__(self, "t", t)
        q = np.array(self.q, dtype=float)
        if q.ndim != 2 or q.shape[0] != t.size:
            raise ParameterError("q", q.shape, f"expected shape ({t.size}, n)")
        for name in ("q", "dq", "ddq", "d3q", "d4q"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.array(value, dtype=float)
            if arr.shape != q.shape:
                raise ParameterError(name, arr.shape, f"expected shape {q.shape}")
            if not np.all(np.isfinite(arr)):
                raise ParameterError(name, "non-finite values", "must be finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.d4q is not None and self.d3q is None:
            raise ParameterError("d4q", "given", "needs d3q")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def order(self) -> int:
        """Highest derivative stored: 2, 3 or 4."""
        return 2 if self.d3q is None else 3 if self.d4q is None else 4

    @property
    def period(self) -> float:
        """Grid step [s]."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def at(self, t: float) -> tuple[np.ndarray, ...]:
        """Rows (q, dq, ddq[, d3q[, d4q]]) at grid time ``t`` (within 1e-9 s)."""
        t0, n = float(self.t[0]), self.t.size
        dt = self.period or 1.0
        k = round((t - t0) / dt) if math.isfinite(t) else -1
        if not 0 <= k < n or abs(self.t[k] - t) > 1e-9:
            raise ParameterError("t", t, f"not on the grid {t0:g} s + k * {dt:g} s, 0 <= k < {n}")
        fields = (self.q, self.dq, self.ddq, self.d3q, self.d4q)[: self.order + 1]
        return tuple(f[k] for f in fields)

    def sample(self, times: ArrayLike) -> PlannedTrajectory:
        """The trajectory at arbitrary ``times`` [s] (same order), from its sampler."""
        if self.sampler is None:
            raise ParameterError("sampler", None, "this trajectory cannot be resampled")
        return _resampled(self.sampler, self.order, self.info, times)


@dataclass(frozen=True, eq=False)
class SampledTrajectory:
    """A joint trajectory evaluated only where it is needed: no table of the whole run.

    For long runs (an hour at 1 kHz is 3.6 million samples):
    :class:`~elasticjoint.simulation.control.MotorPDController` samples it a chunk at a
    time (``lazy = True``) and :meth:`sample` gives a :class:`PlannedTrajectory`
    at any times.

    Attributes:
        sampler: ``sampler(times, order) -> (q, dq, ..., up to order)``.
        period: the control grid's step [s].
        duration: the grid's span from t = 0 [s].
        order: the highest derivative :meth:`sample` gives (2 to 4).
        info: how it was made.
    """

    sampler: Callable[[np.ndarray, int], tuple[np.ndarray, ...]] = field(repr=False)
    period: float
    duration: float
    order: int = 4
    info: Mapping[str, Any] = field(default_factory=dict, repr=False)
    lazy = True

    def __post_init__(self) -> None:
        check_rates(self.period, self.period, self.duration)
        if self.order not in (2, 3, 4):
            raise ParameterError("order", self.order, "must be 2, 3 or 4")

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(np.shape(self.sampler(np.zeros(1), 0)[0])[1])

    @property
    def start(self) -> np.ndarray:
        """The joint positions at t = 0."""
        return np.asarray(self.sampler(np.zeros(1), 0)[0][0], dtype=float)

    def sample(self, times: ArrayLike) -> PlannedTrajectory:
        """The trajectory at ``times`` [s], as a :class:`PlannedTrajectory` of :attr:`order`."""
        return _resampled(self.sampler, self.order, self.info, times)


def _resampled(sampler: Sampler, order: int, info: dict[str, Any] | None, times: ArrayLike) -> PlannedTrajectory:
    """``sampler`` at ``times`` as a :class:`PlannedTrajectory` of ``order`` (the higher derivatives None)."""
    tt = _times_1d(times)
    parts = sampler(tt, order)
    extra = [None] * (_MAX_ORDER - order)
    return PlannedTrajectory(tt, *parts, *extra, sampler=sampler, info=info)


@dataclass(frozen=True, eq=False)
class WaypointSpline:
    """Rest-to-rest polynomial segments through waypoints, in any dimension.

    Segment ``i`` goes from ``points[i]`` at ``times[i]`` to ``points[i+1]`` at
    ``times[i+1]`` as ``points[i] + (points[i+1] - points[i]) s(tau)``,
    ``tau = (t - times[i]) / (times[i+1] - times[i])``, with ``s`` the timing
    law: velocity and acceleration (and for ``"septic"`` the jerk) are zero at
    every waypoint, so the motion is continuous in them. Before ``times[0]``
    and after ``times[-1]`` it rests at the first and last point. A repeated
    point is a pause.

    Args:
        points: (m, d) waypoints.
        times: (m,) strictly increasing arrival times [s].
        law: ``"quintic"`` (minimum jerk; the jerk jumps at waypoints) or
            ``"septic"`` (continuous jerk: use it with ``feedforward="full"``,
            whose ``theta_d''`` differentiates the jerk).
    """

    points: np.ndarray
    times: np.ndarray
    law: str = "quintic"

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=float)
        if pts.ndim == 1:
            pts = pts[:, None]
        tt = np.array(self.times, dtype=float).reshape(-1)
        if pts.ndim != 2 or pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
            raise ParameterError("waypoints", self.points, "must be a finite (m, d) array")
        if tt.shape != (pts.shape[0],) or not np.all(np.isfinite(tt)):
            raise ParameterError("times", self.times, f"must be {pts.shape[0]} finite times, one per waypoint")
        if np.any(np.diff(tt) <= 0.0):
            raise ParameterError("times", self.times, "must be strictly increasing")
        if self.law not in _LAW_COEFFS:
            raise ParameterError("law", self.law, f"must be one of {TIMING_LAWS}")
        for a in (pts, tt):
            a.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "times", tt)

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    def evaluate(self, t: ArrayLike, order: int = 2) -> tuple[np.ndarray, ...]:
        """Position and derivatives up to ``order`` (0..4), each (N, d) (or (d,) for a scalar t)."""
        order = _check_order(order)
        scalar = np.ndim(t) == 0
        tt = _times_1d(t, "t")
        pts, times = self.points, self.times
        out = np.zeros((order + 1, tt.size, self.dim))
        out[0] = pts[0]
        if pts.shape[0] > 1:
            seg = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, times.size - 2)
            T = times[seg + 1] - times[seg]
            tau = np.clip((tt - times[seg]) / T, 0.0, 1.0)
            inside = (tt > times[0]) & (tt < times[-1])
            delta = pts[seg + 1] - pts[seg]
            s = _law_derivatives(tau, self.law, order)
            out[0] = pts[seg] + delta * s[0][:, None]
            for k in range(1, order + 1):
                out[k] = np.where(inside[:, None], delta * (s[k] / T**k)[:, None], 0.0)
        return tuple(o[0] if scalar else o for o in out)


def joint_trajectory(
    waypoints: ArrayLike,
    times: ArrayLike,
    *,
    period: float = 1e-3,
    duration: float | None = None,
    law: str = "quintic",
    robot: ElasticRobot | None = None,
    tabulate: bool = True,
) -> PlannedTrajectory | SampledTrajectory:
    """A joint trajectory through ``waypoints``, at rest at each, on the grid ``0, period, ...``.

    Args:
        waypoints: (m, n) joint positions [rad or m]; repeat one for a pause.
        times: (m,) arrival times [s], strictly increasing, ``times[0] >= 0``
            (before it the arm rests at the first waypoint).
        period: grid step [s] (the control period).
        duration: grid length [s] (default ``times[-1]``; after the last
            waypoint the arm rests there).
        law: ``"quintic"`` or ``"septic"`` (see :class:`WaypointSpline`).
        robot: if given, the waypoints must have its ``n`` and stay inside its
            URDF position limits (ParameterError naming the joint otherwise).
        tabulate: False: a :class:`SampledTrajectory`, evaluated where needed (for
            long runs), instead of the arrays on the whole grid.

    Returns:
        A :class:`PlannedTrajectory` with ``d3q`` and ``d4q``; ``sample`` is exact.
    """
    spline = WaypointSpline(waypoints, times, law)
    if spline.times[0] < 0.0:
        raise ParameterError("times", times, "must start at or after t = 0")
    if robot is not None:
        if spline.dim != robot.n:
            raise ParameterError("waypoints", spline.points.shape, f"robot {robot.name!r} has {robot.n} joints")
        refuse_limit_violations(robot, spline.points, spline.times, "waypoint at", "or give no robot")
    T = float(spline.times[-1]) if duration is None else float(duration)

    def sampler(tt: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
        return spline.evaluate(tt, order)

    info = {"kind": "joint waypoints", "law": law, "waypoints": spline.points.tolist(), "times": spline.times.tolist()}
    if not tabulate:
        return SampledTrajectory(sampler, float(period), T, 4, info)
    t = control_grid(period, T)
    parts = sampler(t, 4)
    return PlannedTrajectory(t, *parts, sampler=sampler, info=info)


def joint_limit_violations(robot: ElasticRobot, trajectory: Trajectory) -> list[dict[str, Any]]:
    """Where a trajectory leaves the URDF position limits: one dict per joint that does.

    Keys ``joint``, ``lower``, ``upper``, ``min``, ``max``, ``first_time``.
    Joints without limits in the URDF (or read as unbounded) are skipped.
    """
    return _limit_violations(robot, np.asarray(trajectory.q, dtype=float), np.asarray(trajectory.t, dtype=float))


def _limit_violations(robot: ElasticRobot, q: np.ndarray, t: np.ndarray) -> list[dict[str, Any]]:
    lo, hi = np.asarray(robot.model.lowerPositionLimit), np.asarray(robot.model.upperPositionLimit)
    out = []
    for i, name in enumerate(robot.joint_names):
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or lo[i] >= hi[i]:
            continue  # no limits in the URDF
        bad = (q[:, i] < lo[i] - 1e-9) | (q[:, i] > hi[i] + 1e-9)
        if bad.any():
            out.append({"joint": name, "lower": float(lo[i]), "upper": float(hi[i]),
                        "min": float(q[:, i].min()), "max": float(q[:, i].max()),
                        "first_time": float(t[np.argmax(bad)])})
    return out


def refuse_limit_violations(robot: ElasticRobot, q: np.ndarray, t: np.ndarray, where: str, hint: str) -> None:
    bad = _limit_violations(robot, q, t)
    if bad:
        b = bad[0]
        raise ParameterError(
            b["joint"], (b["min"], b["max"]),
            f"leaves its position limits [{b['lower']:.4g}, {b['upper']:.4g}] rad ({where} "
            f"{b['first_time']:g} s); choose other waypoints ({hint})",
        )
