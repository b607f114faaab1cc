"""Desired motion: the report's tool-tip path (eqs. 15-17), joint waypoints, Cartesian paths and IK.

* :mod:`~elasticjoint.trajectories.protocols`: what a trajectory is (:class:`Trajectory`,
  :class:`LazyTrajectory`, :class:`TrajectoryPlan`, :class:`CartesianPath`).
* :mod:`~elasticjoint.trajectories.report_path`: the path of eqs. 15-17 and the 3R
  elbow's closed-form inverse kinematics (:func:`report_joint_trajectory`).
* :mod:`~elasticjoint.trajectories.joint`: rest-to-rest waypoint splines for any
  arm (:func:`joint_trajectory`) and URDF limit checks.
* :mod:`~elasticjoint.trajectories.cartesian`: tool-tip waypoint paths and
  Pinocchio-based inverse kinematics (:func:`cartesian_trajectory`).

Every joint trajectory has arrays ``t, q, dq, ddq`` (and ``d3q``, ``d4q``) on a
uniform grid and ``sample(times)``, which is what
:class:`~elasticjoint.simulation.control.MotorPDController` and a
:class:`~elasticjoint.experiments.Scenario` take; a
:class:`SampledTrajectory` (``joint_trajectory(..., tabulate=False)``) has no
table and is sampled where needed, for runs of hours.
"""

from __future__ import annotations

from .cartesian import CartesianWaypointPath, TipWaypoints, cartesian_trajectory, inverse_kinematics
from .joint import PlannedTrajectory, SampledTrajectory, joint_limit_violations, joint_trajectory
from .protocols import CartesianPath, LazyTrajectory, Trajectory, TrajectoryPlan
from .report_path import JointTrajectory, ReportPath, elbow3r_inverse_kinematics, report_joint_trajectory

__all__ = [
    "Trajectory",
    "LazyTrajectory",
    "TrajectoryPlan",
    "CartesianPath",
    "ReportPath",
    "report_joint_trajectory",
    "JointTrajectory",
    "elbow3r_inverse_kinematics",
    "joint_trajectory",
    "PlannedTrajectory",
    "SampledTrajectory",
    "joint_limit_violations",
    "CartesianWaypointPath",
    "TipWaypoints",
    "cartesian_trajectory",
    "inverse_kinematics",
]
