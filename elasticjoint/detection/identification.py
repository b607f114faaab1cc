"""Collision identification from the momentum residual: the contact force and, where the geometry allows, the point.

Once ``r`` has settled it equals the external joint torque,
``r = tau_ext = J_c(q)^T F`` for a pure force ``F`` (world axes) at a contact
point with positional Jacobian ``J_c`` (eq. 19). Two problems:

*Force at a known point* (:func:`contact_force`, :func:`contact_forces`): the
least-squares (minimum-norm) solution ``F = (J_c^T)^+ r``. For the 3R at the
tool tip ``J_c`` is square, so ``F`` is unique away from singularities; for
fewer joints than force components (a point on link 2 of the 3R) the
component of ``F`` that does no torque is unobservable and the minimum-norm
force leaves it out.

*Point along a link* (:func:`locate_contact`): a force on link ``k`` at the
point ``d`` metres along the link's axis from its joint has
``J_c(d) = J_0 + d J_1`` (affine in ``d``). For each ``d`` the best force in
an allowed set (``F = E c`` with ``E`` a basis: a known direction, the plane
normal to the link, or all of R^3) leaves the residual
``rho(d) = min_c |J_c(d)^T E c - r|``; the estimate is the ``d`` on a grid
over the link's length that minimises ``rho``, refined by a parabola through
the three best grid points. The point is *identifiable* when the stacked
unknowns ``(c, d)`` are locally unique, i.e. the matrix
``[J_c(d)^T E, J_1^T E c]`` has full column rank ``m + 1``.

For the report's 3R this makes the limits concrete: with a 3-D force the
three joint torques cannot separate ``F`` from ``d`` on any link (3
equations, 4 unknowns: every ``d`` explains ``r`` exactly). With a known
direction (1 unknown magnitude + ``d``) the point on link 3 follows from
joints 2 and 3. On link 2 it never does: joint 2 lies on joint 1's axis, so
every torque of a point force on link 2 is proportional to ``d`` and ``r``
fixes the moment ``|F| d``, not the point (contact G).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import ModelError, ParameterError
from ..model.robot import ElasticRobot

__all__ = ["contact_force", "contact_forces", "ContactEstimate", "locate_contact"]



def _r(robot: ElasticRobot, r: ArrayLike) -> np.ndarray:
    arr = np.asarray(r, dtype=float)
    if arr.shape != (robot.n,) or not np.all(np.isfinite(arr)):
        raise ParameterError("r", r, f"must be {robot.n} finite torques [Nm]")
    return arr


def contact_force(
    robot: ElasticRobot,
    q: ArrayLike,
    r: ArrayLike,
    frame: str | None = None,
    offset: ArrayLike = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """``F = (J_c^T)^+ r`` [N] for a pure force at a known point (default: the tool tip).

    Args:
        robot: the model.
        q: link positions [rad].
        r: the settled momentum residual (the external joint torque) [Nm].
        frame: the link or frame carrying the point (default: the tool-tip frame).
        offset: the point in the frame's axes [m].
    """
    J = robot.point_jacobian(q, frame, offset)
    return np.linalg.lstsq(J.T, _r(robot, r), rcond=None)[0]


def contact_forces(
    robot: ElasticRobot,
    q: ArrayLike,
    r: ArrayLike,
    mask: ArrayLike | None = None,
    frame: str | None = None,
) -> np.ndarray:
    """:func:`contact_force` at the origin of ``frame`` for every row of ``q`` and ``r`` (N, n).

    Rows where ``mask`` is False (no collision detected) are NaN. The frame
    Jacobian comes from Pinocchio at each sample; the solve is a batched
    least-squares (pseudo-inverse) over all selected samples.
    """
    q = np.asarray(q, dtype=float)
    r = np.asarray(r, dtype=float)
    if q.ndim != 2 or q.shape != r.shape or q.shape[1] != robot.n:
        raise ParameterError("r", r.shape, f"q and r must both have shape (N, {robot.n})")
    sel = np.ones(q.shape[0], bool) if mask is None else np.asarray(mask, dtype=bool)
    out = np.full((q.shape[0], 3), np.nan)
    idx = np.flatnonzero(sel)
    if idx.size == 0:
        return out
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(frame or robot.tip_frame)
    JT = np.empty((idx.size, robot.n, 3))
    for i, k in enumerate(idx):
        JT[i] = pin.computeFrameJacobian(model, data, q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:3].T
    out[idx] = np.einsum("kij,kj->ki", np.linalg.pinv(JT), r[idx])
    return out


def force_errors(estimate: ArrayLike, truth: ArrayLike) -> dict[str, float]:
    """Mean and max relative error ``|F_hat - F| / |F|`` and mean absolute error [N] over rows.

    Rows where the estimate is NaN or the true force is zero are left out.
    """
    est = np.atleast_2d(np.asarray(estimate, dtype=float))
    tru = np.atleast_2d(np.asarray(truth, dtype=float))
    norm = np.linalg.norm(tru, axis=1)
    ok = np.all(np.isfinite(est), axis=1) & (norm > 0.0)
    if not ok.any():
        return {"samples": 0, "mean_rel": float("nan"), "max_rel": float("nan"), "mean_abs": float("nan")}
    err = np.linalg.norm(est[ok] - tru[ok], axis=1)
    rel = err / norm[ok]
    return {
        "samples": int(ok.sum()),
        "mean_rel": float(rel.mean()),
        "max_rel": float(rel.max()),
        "mean_abs": float(err.mean()),
    }


def link_length(robot: ElasticRobot, link: str) -> float:
    """Distance [m] from a link's joint to the next joint on it (or to the farthest frame on it).

    For the elbow3r: link2 0.5 m, link3 0.4 m (to the tool tip).
    """
    model = robot.model
    fid = robot.frame_id(link)
    jid = model.frames[fid].parentJoint
    children = [j for j in range(1, model.njoints) if model.parents[j] == jid]
    if children:
        return float(max(np.linalg.norm(model.jointPlacements[j].translation) for j in children))
    dists = [np.linalg.norm(f.placement.translation) for f in model.frames if f.parentJoint == jid]
    length = float(max(dists)) if dists else 0.0
    if length <= 0.0:
        raise ModelError(f"cannot tell the length of link {link!r}: give length=", link)
    return length


@dataclass(frozen=True)
class ContactEstimate:
    """A contact located along a link.

    Attributes:
        link: the link searched.
        distance: the estimated distance along the link's axis from its joint [m].
        force: the force that best explains ``r`` at that point [N] (world axes).
        residual: ``rho`` at the estimate [Nm] (``|J_c^T F - r|``).
        residual_spread: ``max rho - min rho`` over the grid [Nm]: near zero when
            every point explains ``r`` equally well.
        identifiable: the point is locally unique (see the module docstring).
        constraint: ``"direction"``, ``"normal"`` or ``"none"``.
    """

    link: str
    distance: float
    force: tuple[float, float, float]
    residual: float
    residual_spread: float
    identifiable: bool
    constraint: str

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["force"] = list(self.force)
        return d


def _basis(direction: Any, axis_world: np.ndarray) -> tuple[np.ndarray, str]:
    if direction is None:
        return np.eye(3), "none"
    if isinstance(direction, str):
        if direction != "normal":
            raise ParameterError("direction", direction, "must be None, 'normal' or a 3-vector")
        u = axis_world / np.linalg.norm(axis_world)
        # two unit vectors orthogonal to the link axis
        _, _, vt = np.linalg.svd(u[None, :])
        return vt[1:].T.copy(), "normal"
    e = np.asarray(direction, dtype=float)
    if e.shape != (3,) or not np.all(np.isfinite(e)) or np.linalg.norm(e) == 0.0:
        raise ParameterError("direction", direction, "must be a non-zero 3-vector")
    return (e / np.linalg.norm(e))[:, None], "direction"


def stacked_pinv(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.pinv`` of a stack of (n, m) matrices; for m = 1 (one column) its closed form
    ``a^T / (a^T a)`` (0 for a zero column), the same numbers without an SVD per matrix."""
    if A.shape[-1] != 1:
        return np.linalg.pinv(A)
    a = A[..., 0]
    norm2 = np.einsum("pi,pi->p", a, a)
    # pinv's cutoff: singular values below 1e-15 times the largest count as zero
    scale = np.where(norm2 > 0.0, 1.0 / np.where(norm2 > 0.0, norm2, 1.0), 0.0)
    return (a * scale[:, None])[:, None, :]


def locate_contact(
    robot: ElasticRobot,
    q: ArrayLike,
    r: ArrayLike,
    link: str,
    *,
    direction: ArrayLike | str | None = None,
    axis: Sequence[float] = (1.0, 0.0, 0.0),
    length: float | None = None,
    points: int = 801,
) -> ContactEstimate:
    """Locate a pure force on ``link`` along the link's axis, from the settled residual ``r``.

    Args:
        robot: the model.
        q: link positions [rad].
        r: the external joint torque (the settled momentum residual) [Nm].
        link: the isolated link (a frame name, e.g. ``"link3"``).
        direction: what is known of the force: None (any 3-D force), a 3-vector
            (the direction is known, the magnitude and sign are not), or
            ``"normal"`` (orthogonal to the link's axis).
        axis: the link's axis in its frame (elbow3r: x).
        length: the link's length [m] (default :func:`link_length`).
        points: grid points over ``[0, length]``.
    """
    q = np.asarray(q, dtype=float)
    r = _r(robot, r)
    ax = np.asarray(axis, dtype=float)
    if ax.shape != (3,) or np.linalg.norm(ax) == 0.0:
        raise ParameterError("axis", axis, "must be a non-zero 3-vector")
    ax = ax / np.linalg.norm(ax)
    L = link_length(robot, link) if length is None else float(length)
    if not np.isfinite(L) or L <= 0.0:
        raise ParameterError("length", length, "must be > 0 [m]")
    if int(points) < 3:
        raise ParameterError("points", points, "must be >= 3")
    J0 = robot.point_jacobian(q, link, (0.0, 0.0, 0.0))
    J1 = robot.point_jacobian(q, link, tuple(ax)) - J0  # J(d) = J0 + d J1
    axis_world = robot.point_position(q, link, tuple(ax)) - robot.point_position(q, link)
    E, kind = _basis(direction, axis_world)
    A0, A1 = J0.T @ E, J1.T @ E  # (n, m)
    d = np.linspace(0.0, L, int(points))
    A = A0[None] + d[:, None, None] * A1[None]  # (P, n, m)
    coeff = np.einsum("pij,pj->pi", stacked_pinv(A), np.broadcast_to(r, (d.size, r.size)))
    rho = np.linalg.norm(np.einsum("pij,pj->pi", A, coeff) - r, axis=1)
    i = int(np.argmin(rho))
    d_hat = float(d[i])
    if 0 < i < d.size - 1:  # parabola through the three best points
        y0, y1, y2 = rho[i - 1] ** 2, rho[i] ** 2, rho[i + 1] ** 2
        den = y0 - 2.0 * y1 + y2
        if den > 0.0:
            d_hat = float(d[i] + 0.5 * (d[1] - d[0]) * (y0 - y2) / den)
    A_hat = A0 + d_hat * A1
    c = np.linalg.lstsq(A_hat, r, rcond=None)[0]
    force = E @ c
    res = float(np.linalg.norm(A_hat @ c - r))
    aug = np.column_stack([A_hat, A1 @ c])
    s = np.linalg.svd(aug, compute_uv=False)
    identifiable = bool(s.size == aug.shape[1] and s[-1] > 1e-6 * max(s[0], 1e-12)) and aug.shape[0] >= aug.shape[1]
    return ContactEstimate(
        link=link,
        distance=d_hat,
        force=tuple(float(x) for x in force),
        residual=res,
        residual_spread=float(rho.max() - rho.min()),
        identifiable=identifiable,
        constraint=kind,
    )
