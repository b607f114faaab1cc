"""Scenario runs shared by several test files, each computed at most once per session.

A 30 s run of the report's scenario costs a few seconds, so the full ideal case
is run once (:func:`ideal_run`) and every test that needs it reads the same
:class:`~elasticjoint.experiments.ScenarioRun` (its arrays are read-only; tests
must not change its dicts). The noisy and friction cases are run over 7 s only
(phases A, B and the start of C), which is enough for what they are used for.

Helpers: :func:`replay` feeds a monitor, sample by sample, the measurements
rebuilt from a log (what a monitor sees with ideal sensors), and
:func:`first_order_filter` is the discrete filter ``y_k = a y_(k-1) + (1 - a) u_k``
with ``a = exp(-k T)``.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from elasticjoint import ElasticRobot, Measurement, load_robot
from elasticjoint.experiments import SCENARIOS, ScenarioRun, run_scenario
from elasticjoint.simulation.result import SimulationResult

#: Duration of the shortened noisy / friction runs [s] (phases A, B, part of C).
SHORT = 7.0
#: The report's values (PARAMETERS.md).
K_SIGMA = 900.0  # [1/s]
EPS = 2.0  # [W]
D_V = 0.8  # [Nms/rad]
Q_START = np.array([math.pi / 2, -0.8230, 1.9823])  # inverse kinematics of (0, 0.5, 0.5)


@cache
def ideal_run() -> ScenarioRun:
    """The full 30 s ideal case of section 5.1 (plant 10 kHz, monitor 1 kHz)."""
    return run_scenario("ideal")


@cache
def encoder_noise_run() -> ScenarioRun:
    """Section 5.2.1 (encoder noise, gamma = 0.001, D_v = 0.8) over the first 7 s."""
    return run_scenario(SCENARIOS["encoder-noise"].with_(duration=SHORT))


@cache
def torque_noise_run() -> ScenarioRun:
    """Section 5.2.2 (torque-sensor noise, gamma = 0.01, D_v = 0.8) over the first 7 s."""
    return run_scenario(SCENARIOS["torque-noise"].with_(duration=SHORT))


@cache
def friction_run() -> ScenarioRun:
    """Section 5.2.4 with D_v = 0.8 (noise-free; logs ``sigma`` and ``sigma_report``) over 7 s."""
    return run_scenario(SCENARIOS["friction-sweep-0.8"].with_(duration=SHORT))


@cache
def ideal_robot() -> ElasticRobot:
    """The 3R elbow as the ideal plant (no friction): the monitors' model."""
    return load_robot("elbow3r", motor_friction=None)


def measurement(result: SimulationResult, k: int) -> Measurement:
    """The ideal measurement of row ``k`` of a log."""
    return Measurement(
        float(result.t[k]),
        np.array(result.q[k]),
        np.array(result.dq[k]),
        np.array(result.theta[k]),
        np.array(result.dtheta[k]),
        np.array(result.tau_J[k]),
    )


def replay(monitor, result: SimulationResult, stop: int | None = None) -> np.ndarray:
    """Feed ``monitor`` the log's rows 0..stop-1; the torque is the previous row's ``tau_m``."""
    n = result.t.size if stop is None else stop
    out = np.empty(n)
    previous = np.zeros(result.n)
    for k in range(n):
        out[k] = monitor.update(float(result.t[k]), measurement(result, k), previous)
        previous = np.array(result.tau_m[k])
    return out


def first_order_filter(u: np.ndarray, gain: float, period: float) -> np.ndarray:
    """``y_0 = 0``, ``y_k = a y_(k-1) + (1 - a) u_k`` with ``a = exp(-gain period)``."""
    a = math.exp(-gain * period)
    y = np.zeros(len(u))
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + (1.0 - a) * u[k]
    return y


def trapezoid(p: np.ndarray) -> np.ndarray:
    """``u_k = (p_(k-1) + p_k) / 2`` (u_0 = p_0): the mean of ``p`` over each interval."""
    u = np.array(p, dtype=float)
    u[1:] = 0.5 * (p[:-1] + p[1:])
    return u


#: The Panda's and the UR5's ready poses [rad].
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
UR5_HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def integration_defects(tr) -> tuple[float, float]:
    """How far ``q, dq, ddq`` on the grid are from being each other's integrals.

    ``q[k+1] - q[k] = h/2 (dq[k] + dq[k+1]) + h^2/12 (ddq[k] - ddq[k+1]) + O(h^5)`` (Hermite)
    and ``dq[k+1] - dq[k] = h/2 (ddq[k] + ddq[k+1]) + O(h^3)`` (trapezoid; O(h^2) times
    the jump where the jerk jumps). Returns the largest defect of each.
    """
    h = tr.period
    q, dq, ddq = tr.q, tr.dq, tr.ddq
    dpos = np.diff(q, axis=0) - h / 2 * (dq[1:] + dq[:-1]) - h**2 / 12 * (ddq[:-1] - ddq[1:])
    dvel = np.diff(dq, axis=0) - h / 2 * (ddq[1:] + ddq[:-1])
    return float(np.abs(dpos).max()), float(np.abs(dvel).max())
