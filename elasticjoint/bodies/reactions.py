"""Collision reactions inside the control loop: phases 6 and 7 of the collision event pipeline.

:class:`ReactionController` wraps the task's :class:`~elasticjoint.simulation.control.MotorPDController`
and owns a :class:`~elasticjoint.monitors.momentum_residual.MomentumResidual` that it
updates itself, at every control instant, from the measurement it receives
and the torque it commanded over the period that just ended. The first
sample with some ``|r_j| > eps_j`` is the detection; the command of that
same control instant is already the reaction's (latency: zero control
periods, plus the residual's own detection delay). The reactions (Haddadin,
De Luca, Albu-Schaeffer, "Robot collisions: a survey on detection, isolation,
and identification", IEEE T-RO 33(6), 2017, section on reaction strategies;
De Luca, Albu-Schaeffer, Haddadin, Hirzinger, IROS 2006)::

    none     tau_m = the task's command (the detection is only recorded)
    stop     tau_m = g(q_det) + K_P (theta_det - theta) - K_D theta'   (hold the motors where they were)
    reflex   tau_m = g(q) + K_R r - K_D theta'      (move along r, i.e. away from the contact)
    float    tau_m = g(q)                            (gravity compensation only: the body pushes the arm away)
    retract  tau_m = tau_d + K_P (theta_ret(t) - theta) - K_D theta',
             theta_ret(t) = theta_det + theta_d(k_det - s) - theta_d(k_det)   (back along the path)

``g(q)`` from the link encoders (static balance of the elastic joint:
``tau_m = tau_J = g(q)``); ``K_P, K_D`` are the task's gains.

The post-collision phase: the contact has *cleared* when every ``|r_j|``
stays below ``release * eps_j`` for ``clear_time``; then ``after="resume"``
blends the motor reference from where it is back to the task's reference at
the detection instant over ``resume_time`` and continues the task from there
(its clock was paused since the detection), while ``after="abort"`` holds the
motors where they are for the rest of the run. A new detection during the
task starts a new event (a repetitive contact shows as several).

States (logged as a number by :class:`ReactionLog`): 0 task, 1 reacting,
2 resuming, 3 aborted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..detection.isolation import isolate
from ..errors import ParameterError
from ..measurement import Measurement
from ..model.robot import ElasticRobot
from ..monitors.momentum_residual import MomentumResidual
from ..simulation.control import MotorPDController

__all__ = ["REACTIONS", "ReactionController", "ReactionEvent", "ReactionLog"]

#: The reaction strategies.
REACTIONS = ("none", "stop", "reflex", "float", "retract")
#: The controller's states, by their logged code.
STATES = ("task", "reacting", "resuming", "aborted")
#: What the post-collision phase does once the contact has cleared.
AFTER = ("resume", "abort")


@dataclass
class ReactionEvent:
    """One detection and what followed it.

    Attributes:
        detected: the control instant of the detection [s].
        reacted: the control instant of the first reaction command [s] (None for ``"none"``).
        isolated: the struck link by the residual (1-based).
        cleared: when the contact was declared cleared [s] (None: never).
        outcome: ``"resumed"``, ``"aborted"`` or None (still reacting at the end).
    """

    detected: float
    reacted: float | None
    isolated: int
    cleared: float | None = None
    outcome: str | None = None


class ReactionController:
    """The task controller with a detection, a reaction and a post-collision phase.

    Args:
        task: the task's motor PD controller (eq. 22).
        reaction: one of :data:`REACTIONS`.
        residual: the momentum residual that detects (it must have thresholds);
            default: the ``"link"`` residual of ``task.robot`` with gain 50 1/s
            and ``thresholds``.
        thresholds: ``eps_j`` [Nm] for the default residual (scalar or per joint).
        reflex_gain: ``K_R`` of the reflex (dimensionless, scalar or per joint; default 2).
        clear_time: how long the residual must stay low before the contact counts as cleared [s].
        release: the fraction of ``eps_j`` below which the residual counts as low (hysteresis).
        after: ``"resume"`` or ``"abort"`` once cleared.
        resume_time: the blend back to the task's reference [s].
        retract_speed: the retraction runs back along the path this many times faster than the task ran.
        retract_time: how long the retraction lasts before it holds [s].
    """

    def __init__(
        self,
        task: MotorPDController,
        reaction: str = "stop",
        residual: MomentumResidual | None = None,
        *,
        thresholds: ArrayLike = 0.5,
        reflex_gain: ArrayLike = 2.0,
        clear_time: float = 0.5,
        release: float = 0.5,
        after: str = "resume",
        resume_time: float = 1.0,
        retract_speed: float = 2.0,
        retract_time: float = 0.5,
    ) -> None:
        if reaction not in REACTIONS:
            raise ParameterError("reaction", reaction, f"must be one of {REACTIONS}")
        if after not in AFTER:
            raise ParameterError("after", after, f"must be one of {AFTER}")
        for name, value in (("clear_time", clear_time), ("resume_time", resume_time),
                            ("retract_speed", retract_speed), ("retract_time", retract_time)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "must be a finite number > 0")
        if not (0.0 < release <= 1.0):
            raise ParameterError("release", release, "must lie in (0, 1]")
        self.task = task
        self.robot: ElasticRobot = task.robot
        n = self.robot.n
        self.reaction = reaction
        self.residual = residual if residual is not None else MomentumResidual(self.robot, thresholds=thresholds)
        if self.residual.thresholds is None:
            raise ParameterError("residual", self.residual, "needs thresholds to detect")
        gain = np.atleast_1d(np.asarray(reflex_gain, dtype=float))
        if gain.size == 1:
            gain = np.full(n, gain[0])
        if gain.shape != (n,) or not np.all(np.isfinite(gain)) or np.any(gain <= 0.0):
            raise ParameterError("reflex_gain", reflex_gain, f"must be > 0, a scalar or {n} values")
        self.reflex_gain = gain
        self.clear_time = float(clear_time)
        self.release = float(release)
        self.after = after
        self.resume_time = float(resume_time)
        self.retract_speed = float(retract_speed)
        self.retract_time = float(retract_time)
        self._data = self.robot.model.createData()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the task at t = 0 with a fresh residual and no events."""
        n = self.robot.n
        self.residual.reset()
        self.state = 0
        self.events: list[ReactionEvent] = []
        self.detected = False
        self.r = np.zeros(n)
        self._tau_prev = np.zeros(n)
        self._offset = 0  # task index = control index - offset
        self._k_det = 0
        self._k_state = 0  # control index where the current state began
        self._theta_det = np.zeros(n)
        self._g_det = np.zeros(n)
        self._low_since: float | None = None
        self._blend_from = np.zeros(n)
        self._hold = np.zeros(n)

    def _gravity(self, q: np.ndarray) -> np.ndarray:
        return pin.computeGeneralizedGravity(self.robot.model, self._data, q).copy()

    def _task_index(self, k: int) -> int:
        return min(max(k - self._offset, 0), self.task.theta_d.shape[0] - 1)

    def _pd(self, idx: int, theta_d: np.ndarray | None, m: Measurement, tau_d: np.ndarray | None = None) -> np.ndarray:
        task = self.task
        td = task.theta_d[idx] if theta_d is None else theta_d
        return (task.tau_d[idx] if tau_d is None else tau_d) + task.kp * (td - m.theta) + task.kd * (
            task.dtheta_d[idx] - m.dtheta
        )

    # ----------------------------------------------------------- the control law
    def __call__(self, t: float, m: Measurement) -> np.ndarray:
        """The motor torque [Nm] at control instant ``t``."""
        task = self.task
        k = task.index(t)  # validates t on the grid
        r = self.residual.update(t, m, self._tau_prev)
        self.r = r
        eps = self.residual.thresholds
        above = bool(np.any(np.abs(r) > eps))
        low = bool(np.all(np.abs(r) < self.release * eps))
        self.detected = above
        if self.state == 0 and above and (not self.events or self.events[-1].outcome is not None):
            self._detect(k, t, m, r)
        elif self.state == 1 and self.reaction != "none":
            self._post_collision(k, t, low, m)
        elif self.state == 0 and self.reaction == "none" and self.events and self.events[-1].outcome is None:
            self._post_collision(k, t, low, m)
        cmd = self._command(k, m, r)
        self._tau_prev = cmd
        return cmd

    def _detect(self, k: int, t: float, m: Measurement, r: np.ndarray) -> None:
        isolated = isolate(r, self.residual.thresholds)
        if self.reaction == "none":
            self.events.append(ReactionEvent(t, None, isolated))
            return
        self.events.append(ReactionEvent(t, t, isolated))
        self.state = 1
        self._k_det = self._task_index(k)
        self._k_state = k
        self._theta_det = m.theta.copy()
        self._g_det = self._gravity(m.q)
        self._low_since = None

    def _post_collision(self, k: int, t: float, low: bool, m: Measurement) -> None:
        if not low:
            self._low_since = None
            return
        if self._low_since is None:
            self._low_since = t
        if t - self._low_since + 1e-12 < self.clear_time:
            return
        event = self.events[-1]
        event.cleared = t
        if self.reaction == "none":
            event.outcome = "resumed"
            return
        if self.after == "abort":
            event.outcome = "aborted"
            self.state = 3
            self._hold = m.theta.copy()
            self._g_det = self._gravity(m.q)
            return
        event.outcome = "resumed"
        self.state = 2
        self._k_state = k
        self._blend_from = m.theta.copy()

    def _command(self, k: int, m: Measurement, r: np.ndarray) -> np.ndarray:
        task = self.task
        if self.state == 0:
            return self._pd(self._task_index(k), None, m)
        if self.state == 3:
            return self._g_det + task.kp * (self._hold - m.theta) - task.kd * m.dtheta
        if self.state == 2:
            s = (k - self._k_state) * task.period / self.resume_time
            if s >= 1.0:
                self.state = 0
                self._offset = k - self._k_det
                return self._pd(self._k_det, None, m)
            w = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # quintic blend, zero rate at both ends
            theta_d = (1.0 - w) * self._blend_from + w * task.theta_d[self._k_det]
            return self._pd(self._k_det, theta_d, m)
        reaction = self.reaction
        if reaction == "stop":
            return self._g_det + task.kp * (self._theta_det - m.theta) - task.kd * m.dtheta
        if reaction == "reflex":
            return self._gravity(m.q) + self.reflex_gain * r - task.kd * m.dtheta
        if reaction == "float":
            return self._gravity(m.q)
        # retract: back along the path from where the motors were at the detection
        elapsed = min((k - self._k_state) * task.period, self.retract_time)
        back = int(round(elapsed * self.retract_speed / task.period))
        idx = max(self._k_det - back, 0)
        theta_d = self._theta_det + task.theta_d[idx] - task.theta_d[self._k_det]
        return self._g_det + task.tau_d[idx] - task.tau_d[self._k_det] + task.kp * (theta_d - m.theta) - task.kd * m.dtheta

    @property
    def state_name(self) -> str:
        """The current state's name (:data:`STATES`)."""
        return STATES[self.state]


class ReactionLog:
    """A monitor that logs a :class:`ReactionController`: ``[state, detected, r_1 .. r_n]``.

    ``simulate`` logs it under ``name``; the values are those the controller
    computed at the same control instant (the controller is called before the monitors).
    """

    def __init__(self, controller: ReactionController, name: str = "reaction") -> None:
        self.controller = controller
        self.name = name

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        """``[state code, 1.0 if detected else 0.0, r]``."""
        c = self.controller
        return np.concatenate([[float(c.state), 1.0 if c.detected else 0.0], c.r])
