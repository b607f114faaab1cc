"""Collision monitors: residual signals computed sample by sample from measurements.

* :mod:`~elasticjoint.monitors.base`: the :class:`Monitor` protocol and the sample checks.
* :mod:`~elasticjoint.monitors.energy_residual`: the energy residual ``sigma`` (eq. 13).
* :mod:`~elasticjoint.monitors.momentum_residual`: the link and total momentum residuals ``r``.
* :mod:`~elasticjoint.monitors.torque_level`: the measured torque's level, for thresholds that follow it.
* :mod:`~elasticjoint.monitors.stream`: the link momentum residual over a log, chunk by chunk.
* :mod:`~elasticjoint.monitors.stage`: the simulation loop's monitor stage.
"""

from __future__ import annotations

from .base import Monitor
from .energy_residual import EnergyResidual
from .momentum_residual import MOMENTUM_VARIANTS, MomentumResidual
from .stream import LinkMomentumStream
from .torque_level import TorqueLevel

__all__ = ["Monitor", "EnergyResidual", "MomentumResidual", "MOMENTUM_VARIANTS", "TorqueLevel", "LinkMomentumStream"]
