"""The one type that monitors, controllers, real robots' logs and the simulation loop share.

A :class:`Measurement` is what a robot's proprioceptive sensors give at one
instant: link and motor encoders, their velocities and the joint torque
sensors. The monitors never see more than this and the commanded motor
torque, so the same monitor object runs on a simulated robot and on a real
robot's log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Measurement"]


@dataclass(frozen=True)
class Measurement:
    """One sample of the proprioceptive sensors: arrays (n,) from one robot, or (V, n) for a batch.

    Attributes:
        t: sample time [s].
        q: link encoders [rad].
        dq: link velocities [rad/s].
        theta: motor encoders (reflected through the gear) [rad].
        dtheta: motor velocities [rad/s].
        tau_J: joint torque sensors [Nm].
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tau_J: np.ndarray

    def row(self, i: int) -> Measurement:
        """Row ``i`` of a batch's measurement, as one run's (copies)."""
        return Measurement(
            t=self.t, q=self.q[i].copy(), dq=self.dq[i].copy(), theta=self.theta[i].copy(),
            dtheta=self.dtheta[i].copy(), tau_J=self.tau_J[i].copy(),
        )
