"""What a desired motion is: the protocols the controller, the runner and the retiming take.

A :class:`Trajectory` is a joint trajectory tabulated on a uniform grid
(:class:`~elasticjoint.trajectories.joint.PlannedTrajectory`,
:class:`~elasticjoint.trajectories.report_path.JointTrajectory`); a
:class:`LazyTrajectory` is sampled only where needed
(:class:`~elasticjoint.trajectories.joint.SampledTrajectory`, for runs of
hours); a :class:`TrajectoryPlan` is a task that becomes a trajectory once
the robot is known (:class:`~elasticjoint.trajectories.cartesian.TipWaypoints`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from ..model.robot import ElasticRobot

__all__ = ["Trajectory", "LazyTrajectory", "TrajectoryPlan", "CartesianPath", "Sampler"]

#: ``sampler(times, order) -> (q, dq, ..., the order-th derivative)``, each (len(times), n).
Sampler = Callable[[np.ndarray, int], tuple[np.ndarray, ...]]


@runtime_checkable
class Trajectory(Protocol):
    """A desired joint trajectory on a uniform time grid from its first sample.

    Attributes:
        t: the grid [s] (N,).
        q, dq, ddq: positions [rad or m], velocities, accelerations (N, n); ``d3q`` (the jerk)
            where the trajectory has it (``feedforward="full"`` needs it).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def sample(self, times: ArrayLike) -> Trajectory:
        """The trajectory at other times [s] (the same path)."""
        ...


@runtime_checkable
class LazyTrajectory(Protocol):
    """A joint trajectory sampled where it is needed (``lazy = True``): no table of the whole run."""

    lazy: bool
    period: float
    duration: float
    n: int

    def sample(self, times: ArrayLike) -> Trajectory:
        """The trajectory at ``times`` [s]."""
        ...


@runtime_checkable
class TrajectoryPlan(Protocol):
    """A task that becomes a joint trajectory for a given robot (e.g. a tool-tip path and its inverse kinematics)."""

    def plan(self, robot: ElasticRobot, duration: float, period: float) -> Trajectory:
        """The joint trajectory of ``robot`` on the control grid of ``period`` [s] over ``duration`` [s]."""
        ...


@runtime_checkable
class CartesianPath(Protocol):
    """A tool-tip path in the world: ``evaluate(t, order) -> (p, v, a, ...)`` up to ``order``, each (len(t), 3)."""

    def evaluate(self, t: ArrayLike, order: int = 2) -> tuple[np.ndarray, ...]: ...
