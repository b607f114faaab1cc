"""Reference trajectory of the report (section 5, eqs. 15-17) and its joint-space image.

The tool tip follows a circular arc in the xz plane (eq. 15), rests (eq. 16) and
moves along a straight line at constant z (eq. 17). :func:`elbow3r_joint_trajectory`
maps such a path through the closed-form 3R inverse kinematics; the joint
derivatives are exact to round-off (truncated Taylor series pushed through
``atan2``/``sqrt``), not finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError
from .protocols import CartesianPath

__all__ = [
    "ReportPath",
    "JointTrajectory",
    "REPORT_LENGTHS",
    "elbow3r_forward_kinematics",
    "elbow3r_inverse_kinematics",
    "report_joint_trajectory",
]

REPORT_LENGTHS: tuple[float, float, float] = (0.5, 0.5, 0.4)
"""Link lengths L1, L2, L3 [m] of Table 1 of the report."""

_MAX_ORDER = 4
_SINGULAR_TOL = 1e-6  # |sin q3| below which joint derivatives are refused (~ sqrt(eps))


def _check_order(order: int, lowest: int) -> int:
    if isinstance(order, bool) or order not in range(lowest, _MAX_ORDER + 1):
        raise ParameterError("order", order, f"must be an integer in {lowest}..{_MAX_ORDER}")
    return int(order)


def _check_times(t: ArrayLike, name: str = "t") -> tuple[NDArray[np.float64], bool]:
    arr = np.asarray(t, dtype=float)
    if arr.ndim > 1 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, t, "must be a finite scalar or 1-D array of times")
    return np.atleast_1d(arr), arr.ndim == 0


@dataclass(frozen=True)
class ReportPath:
    """Tool-tip path of eqs. 15-17 of the report (world frame, metres, seconds).

    * t < 0: at rest at the start point (x0 + r, y0, z0).
    * 0 <= t < T1 (eq. 15): x = x0 + r cos(w t), y = y0, z = z0 + r sin(w t).
    * T1 <= t < T2 (eq. 16): at rest at the stop point, theta = w T1.
    * T2 <= t < T3 (eq. 17): x = x_stop + dx s, y = y0 + dy s, z = z_stop with
      s = (t - T2) / (T3 - T2).
    * t >= T3: at rest at the end point.

    The position is continuous but the velocity jumps at 0, T1, T2 and T3 (the
    report's path has no blending). At such a time the returned derivatives are
    those of the piece that starts there (right-continuous); e.g. at t = 0 the
    velocity is (0, 0, r w), at t = T1 it is zero.

    Attributes:
        x0, y0, z0: arc centre [m]; y0 is also the y of the arc and the rest point.
        r: arc radius [m].
        w: angular rate on the arc [rad/s].
        t1, t2, t3: end of the arc, start and end of the line, T1..T3 [s].
        dx, dy: displacement along the line [m] (-0.1 and -0.4 in eq. 17).
    """

    x0: float = -0.3
    y0: float = 0.5
    z0: float = 0.5
    r: float = 0.3
    w: float = math.pi / 9
    t1: float = 10.0
    t2: float = 20.0
    t3: float = 30.0
    dx: float = -0.1
    dy: float = -0.4

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "z0", "r", "w", "t1", "t2", "t3", "dx", "dy"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(name, getattr(self, name), "must be finite")
        if not 0 < self.t1 <= self.t2 < self.t3:
            raise ParameterError("t1, t2, t3", (self.t1, self.t2, self.t3),
                                 "need 0 < t1 <= t2 < t3")

    @property
    def start_point(self) -> NDArray[np.float64]:
        """Tool tip for t <= 0 [m]."""
        return np.array([self.x0 + self.r, self.y0, self.z0])

    @property
    def stop_point(self) -> NDArray[np.float64]:
        """Tool tip at rest for T1 <= t <= T2 (eq. 16) [m]."""
        th = self.w * self.t1
        return np.array([self.x0 + self.r * math.cos(th), self.y0,
                         self.z0 + self.r * math.sin(th)])

    @property
    def end_point(self) -> NDArray[np.float64]:
        """Tool tip at t >= T3 [m]."""
        return self.stop_point + np.array([self.dx, self.dy, 0.0])

    def evaluate(self, t: ArrayLike, order: int = 2) -> tuple[NDArray[np.float64], ...]:
        """Tool-tip position and its time derivatives, analytic per piece.

        Args:
            t: time [s], a scalar or a 1-D array.
            order: highest derivative returned, 0..4.

        Returns:
            ``order + 1`` arrays (position [m], velocity [m/s], acceleration
            [m/s^2], ...), each (3,) for a scalar ``t`` else (N, 3);
            right-continuous at the piece boundaries (see the class docstring).

        Raises:
            ParameterError: non-finite or multi-dimensional ``t``, bad ``order``.
        """
        order = _check_order(order, 0)
        tt, scalar = _check_times(t)
        out = np.zeros((order + 1, tt.size, 3))
        out[0, tt < 0.0] = self.start_point
        arc = (tt >= 0.0) & (tt < self.t1)
        th = self.w * tt[arc]
        c, s = np.cos(th), np.sin(th)
        # k-th derivatives of (cos, sin): (c, s), (-s, c), (-c, -s), (s, -c), ...
        cycle = ((c, s), (-s, c), (-c, -s), (s, -c))
        for k in range(order + 1):
            dc, ds = cycle[k % 4]
            amp = self.r * self.w**k
            out[k, arc, 0] = amp * dc
            out[k, arc, 2] = amp * ds
        out[0, arc] += (self.x0, self.y0, self.z0)
        out[0, (tt >= self.t1) & (tt < self.t2)] = self.stop_point
        line = (tt >= self.t2) & (tt < self.t3)
        delta = np.array([self.dx, self.dy, 0.0])
        frac = (tt[line] - self.t2) / (self.t3 - self.t2)
        out[0, line] = self.stop_point + frac[:, None] * delta
        if order >= 1:
            out[1, line] = delta / (self.t3 - self.t2)
        out[0, tt >= self.t3] = self.end_point
        return tuple(o[0] if scalar else o for o in out)


# --- truncated Taylor series ("jets"): arrays (K+1, ...) of f^(k)/k! ----------

def _mul(a: NDArray, b: NDArray) -> NDArray:
    out = np.zeros_like(a)
    for k in range(a.shape[0]):
        out[k] = sum(a[j] * b[k - j] for j in range(k + 1))
    return out


def _div(a: NDArray, b: NDArray) -> NDArray:
    out = np.zeros_like(a)
    for k in range(a.shape[0]):
        out[k] = (a[k] - sum(b[j] * out[k - j] for j in range(1, k + 1))) / b[0]
    return out


def _sqrt(a: NDArray) -> NDArray:
    out = np.zeros_like(a)
    out[0] = np.sqrt(a[0])
    for k in range(1, a.shape[0]):
        out[k] = (a[k] - sum(out[j] * out[k - j] for j in range(1, k))) / (2 * out[0])
    return out


def _atan2(y: NDArray, x: NDArray) -> NDArray:
    """Jet of atan2(y, x) from d/dt atan2 = (x y' - y x') / (x^2 + y^2)."""
    out = np.zeros_like(y)
    out[0] = np.arctan2(y[0], x[0])
    n = y.shape[0] - 1
    if n:
        ks = np.arange(1, n + 1).reshape((-1,) + (1,) * (y.ndim - 1))
        dy, dx = ks * y[1:], ks * x[1:]
        rate = _div(_mul(x[:n], dy) - _mul(y[:n], dx), _mul(x[:n], x[:n]) + _mul(y[:n], y[:n]))
        out[1:] = rate / ks
    return out


def _ik_jet(p: NDArray, lengths: tuple[float, float, float], elbow: int) -> NDArray:
    """Jet (K+1, N, 3) of the joint angles from the jet (K+1, N, 3) of the tool tip."""
    l1, l2, l3 = lengths
    x, y, s = p[..., 0], p[..., 1], p[..., 2].copy()
    s[0] -= l1
    rho2 = _mul(x, x) + _mul(y, y)
    rho = _sqrt(rho2)
    c3 = (rho2 + _mul(s, s)) / (2 * l2 * l3)
    c3[0] = np.clip(c3[0] - (l2**2 + l3**2) / (2 * l2 * l3), -1.0, 1.0)  # clip: round-off
    one = np.zeros_like(c3)
    one[0] = 1.0
    s3 = elbow * _sqrt(one - _mul(c3, c3))
    q2 = _atan2(s, rho) - _atan2(l3 * s3, l2 * one + l3 * c3)
    return np.stack([_atan2(y, x), q2, _atan2(s3, c3)], axis=-1)


def _check_ik_args(position: ArrayLike, lengths: ArrayLike,
                   elbow: int) -> tuple[NDArray[np.float64], tuple[float, float, float]]:
    lens = np.asarray(lengths, dtype=float)
    if lens.shape != (3,) or not np.all(np.isfinite(lens)) or np.any(lens[1:] <= 0):
        raise ParameterError("lengths", lengths, "need three finite lengths, L2 and L3 > 0")
    if elbow not in (1, -1) or isinstance(elbow, bool):
        raise ParameterError("elbow", elbow, "must be +1 (sin q3 > 0) or -1")
    p = np.asarray(position, dtype=float)
    if p.shape[-1:] != (3,) or p.ndim > 2:
        raise ParameterError("position", position, "must have shape (3,) or (N, 3)")
    if not np.all(np.isfinite(p)):
        raise ParameterError("position", position, "must be finite")
    l1, l2, l3 = (float(v) for v in lens)
    pts = p.reshape(-1, 3)
    rho = np.hypot(pts[:, 0], pts[:, 1])
    on_axis = rho <= 1e-12
    if np.any(on_axis):
        bad = tuple(float(v) for v in pts[np.argmax(on_axis)])
        raise ParameterError("position", bad, "on the base axis (x = y = 0): q1 undefined")
    dist = np.hypot(rho, pts[:, 2] - l1)
    far = (dist > l2 + l3 + 1e-12) | (dist < abs(l2 - l3) - 1e-12)
    if np.any(far):
        bad = tuple(float(v) for v in pts[np.argmax(far)])
        raise ParameterError("position", bad, f"unreachable: distance from joint 2 not in "
                             f"[{abs(l2 - l3):g}, {l2 + l3:g}] m")
    return p, (l1, l2, l3)


def elbow3r_forward_kinematics(q: ArrayLike,
                               lengths: ArrayLike = REPORT_LENGTHS) -> NDArray[np.float64]:
    """Tool-tip position [m] of the 3R elbow for joint angles ``q`` [rad], (3,) or (N, 3)."""
    q = np.asarray(q, dtype=float)
    l1, l2, l3 = lengths
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    reach = l2 * np.cos(q2) + l3 * np.cos(q2 + q3)
    return np.stack([np.cos(q1) * reach, np.sin(q1) * reach,
                     l1 + l2 * np.sin(q2) + l3 * np.sin(q2 + q3)], axis=-1)


def elbow3r_inverse_kinematics(position: ArrayLike, lengths: ArrayLike = REPORT_LENGTHS,
                               elbow: int = 1) -> NDArray[np.float64]:
    """Closed-form inverse kinematics of the 3R spatial elbow (report, section 5).

    Inverts x = cos q1 (L2 cos q2 + L3 cos(q2+q3)), y = sin q1 (...),
    z = L1 + L2 sin q2 + L3 sin(q2+q3): q1 = atan2(y, x) in (-pi, pi] (not
    unwrapped) and the planar 2R solution in (sqrt(x^2 + y^2), z - L1).

    Args:
        position: tool-tip position(s) [m], shape (3,) or (N, 3).
        lengths: L1, L2, L3 [m].
        elbow: +1 for the branch with sin q3 >= 0 (the report's: the start point
            (0, 0.5, 0.5) gives q = (pi/2, -0.8230, 1.9823)), -1 for the other.

    Returns:
        Joint angles [rad], same shape as ``position``.

    Raises:
        ParameterError: non-finite input, a point on the base axis, an
            unreachable point (both name the point), or ``elbow`` not +-1.
    """
    p, lens = _check_ik_args(position, lengths, elbow)
    return _ik_jet(p.reshape(1, -1, 3), lens, elbow)[0].reshape(p.shape)


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Joint positions and derivatives on a time grid; arrays are read-only.

    Attributes:
        t: times [s], (N,).
        q, dq, ddq: joint angles [rad] and their first two derivatives, (N, 3).
        d3q, d4q: third and fourth derivatives (N, 3), or None if not computed.
        path, lengths, elbow: what the trajectory was computed from (for
            :meth:`sample`); ``path`` may be None.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    d3q: NDArray[np.float64] | None = None
    d4q: NDArray[np.float64] | None = None
    path: CartesianPath | None = None
    lengths: tuple[float, float, float] = REPORT_LENGTHS
    elbow: int = 1

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        t.setflags(write=False)
        object.__setattr__(self, "t", t)
        for name in ("q", "dq", "ddq", "d3q", "d4q"):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != (t.size, 3):
                raise ParameterError(name, arr.shape, f"expected shape ({t.size}, 3)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def order(self) -> int:
        """Highest derivative stored: 2, 3 or 4."""
        return 2 if self.d3q is None else 3 if self.d4q is None else 4

    def at(self, t: float) -> tuple[NDArray[np.float64], ...]:
        """Rows (q, dq, ddq[, d3q[, d4q]]) at grid time ``t`` (within 1e-9 s), O(1).

        The index is found as if the grid were uniform (t0 + k dt) and then
        checked, so a time is never matched to the wrong row.

        Raises:
            ParameterError: ``t`` outside the grid or not on a grid point.
        """
        t0, n = float(self.t[0]), self.t.size
        dt = (float(self.t[-1]) - t0) / (n - 1) if n > 1 else 1.0
        k = round((t - t0) / dt) if math.isfinite(t) and dt > 0 else -1
        if not 0 <= k < n or abs(self.t[k] - t) > 1e-9:
            raise ParameterError("t", t, f"not on the uniform grid {t0:g} s + k * {dt:g} s, "
                                 f"0 <= k < {n}")
        fields = (self.q, self.dq, self.ddq, self.d3q, self.d4q)[: self.order + 1]
        return tuple(f[k] for f in fields)

    def sample(self, times: ArrayLike) -> JointTrajectory:
        """Recompute exactly at arbitrary ``times`` [s] from the path (same order)."""
        if self.path is None:
            raise ParameterError("path", None, "trajectory has no path to resample")
        return elbow3r_joint_trajectory(self.path, times, self.lengths, self.elbow, self.order)


def elbow3r_joint_trajectory(path: CartesianPath, times: ArrayLike,
                             lengths: ArrayLike = REPORT_LENGTHS, elbow: int = 1,
                             order: int = 2) -> JointTrajectory:
    """Joint trajectory of the 3R elbow whose tool tip follows ``path``.

    Equivalent to dq = J^-1 v, ddq = J^-1 (a - dJ dq) and their derivatives,
    computed by propagating the Cartesian Taylor coefficients through the
    closed-form inverse kinematics: exact to round-off. Where the path's
    velocity jumps (0, T1, T2, T3 for :class:`ReportPath`) the values are those
    of the piece that starts there; the acceleration impulses are not represented.

    Args:
        path: the Cartesian path (e.g. :class:`ReportPath`, eqs. 15-17).
        times: 1-D array of times [s].
        lengths: L1, L2, L3 [m].
        elbow: IK branch, see :func:`elbow3r_inverse_kinematics`.
        order: highest joint derivative, 2..4.

    Raises:
        ParameterError: bad arguments, a path point the IK refuses, or a path
            through a singularity (sin q3 = 0) where derivatives do not exist.
    """
    order = _check_order(order, 2)
    tt, _ = _check_times(times, "times")
    derivs = path.evaluate(tt, order=order)
    _, lens = _check_ik_args(derivs[0], lengths, elbow)
    jet = np.stack([d / math.factorial(k) for k, d in enumerate(derivs)])
    singular = np.abs(np.sin(_ik_jet(jet[:1], lens, elbow)[0, :, 2])) < _SINGULAR_TOL
    if np.any(singular):
        bad = float(tt[np.argmax(singular)])
        raise ParameterError("times", bad, "path meets the singularity sin q3 = 0 there")
    qj = _ik_jet(jet, lens, elbow)
    d = [math.factorial(k) * qj[k] for k in range(order + 1)]
    return JointTrajectory(tt, *d, *([None] * (_MAX_ORDER - order)), path=path,
                           lengths=lens, elbow=elbow)


def report_joint_trajectory(times: ArrayLike, order: int = 2) -> JointTrajectory:
    """Joint trajectory of eqs. 15-17 (:class:`ReportPath`) for Table 1's lengths, elbow +1."""
    return elbow3r_joint_trajectory(ReportPath(), times, REPORT_LENGTHS, 1, order)
