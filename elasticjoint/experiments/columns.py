"""Log enrichment: what a run's log gains besides the simulated state and the monitors' signals.

* :func:`add_log_columns`: the tool tip (actual and desired), each contact's
  point and force, and the energy detector's state, as the replay reads them.
* :func:`add_momentum_columns`: the momentum detector's state, the isolated
  link and the force identified at the tool tip.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..detection.isolation import isolate_series
from ..model.robot import ElasticRobot
from ..simulation.point_forces import BoundSchedule, contact_force_series, contact_labels
from ..simulation.result import SimulationResult
from .scenario import MomentumSettings

__all__ = ["add_log_columns", "add_momentum_columns"]


def add_log_columns(
    result: SimulationResult, robot: ElasticRobot, traj: Any, bound: BoundSchedule, threshold: float
) -> None:
    """Add to a run's log the tool tip (desired and actual), each contact's point and force,
    and the detector's state.

    Columns ``tip_x..``, ``tip_d_x..`` (desired), ``tip_v_x..``, ``tip_vd_x..`` [m, m/s],
    ``contact_<label>_px..`` [m] and ``contact_<label>_fx..`` [N] (zero while the
    force does not act), and ``collision`` (``|sigma| > threshold``), as the replay reads them.

    Args:
        result: the run (its ``columns`` are extended).
        robot: the robot (the tip frame is ``robot.tip_frame``).
        traj: the desired joint trajectory (``q``, ``dq`` on the log's grid).
        bound: the contact schedule bound to ``robot``.
        threshold: the energy residual's threshold [W].
    """
    # one kinematics pass per sample (positions and velocities) gives the tool tip and every
    # contact point: the contact points are frames of the same model copy as the tip's
    points = bound.points
    model, data = points.model, points.data
    fid = model.getFrameId(robot.tip_frame)
    contact_frames = [p.frame_id for p in points.points]
    N = result.t.size
    qd, dqd = np.asarray(traj.q), np.asarray(traj.dq)
    arrays = {name: np.empty((N, 3)) for name in ("tip", "tip_d", "tip_v", "tip_vd")}
    contact_points = np.empty((N, len(contact_frames), 3))
    kinematics, frames = pin.forwardKinematics, pin.updateFramePlacements
    velocity, aligned = pin.getFrameVelocity, pin.LOCAL_WORLD_ALIGNED
    oMf = data.oMf
    for k in range(N):
        kinematics(model, data, result.q[k], result.dq[k])
        frames(model, data)
        arrays["tip"][k] = oMf[fid].translation
        arrays["tip_v"][k] = velocity(model, data, fid, aligned).linear
        for j, f in enumerate(contact_frames):
            contact_points[k, j] = oMf[f].translation
        kinematics(model, data, qd[k], dqd[k])
        frames(model, data)
        arrays["tip_d"][k] = oMf[fid].translation
        arrays["tip_vd"][k] = velocity(model, data, fid, aligned).linear
    cols = result.columns
    for name, arr in arrays.items():
        for i, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = arr[:, i]
    t = result.t
    for j, (lab, c) in enumerate(zip(contact_labels(bound.schedule), bound.schedule, strict=True)):
        for i, ax in enumerate("xyz"):
            cols[f"contact_{lab}_p{ax}"] = np.ascontiguousarray(contact_points[:, j, i])
        force = contact_force_series(c, t)
        for i, ax in enumerate("xyz"):
            cols[f"contact_{lab}_f{ax}"] = np.ascontiguousarray(force[:, i])
    cols["collision"] = (np.abs(result.signals["sigma"]) > threshold).astype(np.int8)


def add_momentum_columns(result: SimulationResult, robot: ElasticRobot, settings: MomentumSettings) -> np.ndarray:
    """Add the momentum detector's columns to a log that has the momentum residual ``r``.

    Columns ``collision_momentum`` (some ``|r_j| > eps_j``), ``isolated_link``
    (:func:`~elasticjoint.detection.isolation.isolate`, 0 where none) and
    ``F_hat_x, F_hat_y, F_hat_z``, the force identified at the tool tip,
    ``(J_tip^T)^+ r`` [N], wherever a collision is detected (the tool-tip
    hypothesis, wrong for a contact elsewhere), NaN elsewhere (an empty field in the CSV).

    Args:
        result: the run (its ``columns`` are extended).
        robot: the plant.
        settings: the momentum residual's settings (thresholds, tip frame).

    Returns:
        ``F_hat`` (N, 3) [N].
    """
    from ..detection.identification import contact_forces

    r = result.signals["r"]
    eps = settings.threshold_array(robot.n)
    detected = (np.abs(r) > eps).any(axis=1)
    f_hat = contact_forces(robot, result.q, r, detected, settings.tip_frame or robot.tip_frame)
    cols = result.columns
    cols["collision_momentum"] = detected.astype(np.int8)
    cols["isolated_link"] = isolate_series(r, eps)
    for i, ax in enumerate("xyz"):
        cols[f"F_hat_{ax}"] = f_hat[:, i]
    return f_hat
