"""The energies of eq. 8, in one place, for one state or a batch of states.

``E_J = T_link(q, dq) + U_gravity(q) + 1/2 dtheta^T B dtheta + U_elastic``,
with ``T_link`` and ``U_gravity`` from Pinocchio and the elastic energy either
``1/2 (theta - q)^T K_J (theta - q)`` (encoders) or ``1/2 tau_J^T K_J^-1 tau_J``
(torque sensors). The plant's log, the energy residual and the robot's own
``total_energy`` all use these functions.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["total_energy"]


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-by-row dot products of (V, n) arrays: the same sums as ``np.dot`` on each row."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def link_energies(model: pin.Model, data: pin.Data, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(link kinetic energy, gravity potential) [J] of every row of ``q``, ``dq`` (V, n): (V,) each."""
    kinetic = np.array([pin.computeKineticEnergy(model, data, a, b) for a, b in zip(q, dq, strict=True)])
    potential = np.array([pin.computePotentialEnergy(model, data, a) for a in q])
    return kinetic, potential


def total_energy(
    model: pin.Model,
    data: pin.Data,
    motor_inertia: np.ndarray,
    stiffness: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    theta: np.ndarray,
    dtheta: np.ndarray,
) -> np.ndarray:
    """``E_J`` (eq. 8) [J] of every row of the states (V, n), elastic energy from the deflection: (V,)."""
    kinetic, potential = link_energies(model, data, q, dq)
    d = theta - q
    return kinetic + 0.5 * rowdot(motor_inertia * dtheta, dtheta) + potential + 0.5 * rowdot(stiffness * d, d)


def measured_energy(
    kinetic: np.ndarray,
    potential: np.ndarray,
    half_b: np.ndarray,
    dtheta: np.ndarray,
    elastic: np.ndarray,
) -> np.ndarray:
    """``E_J`` from its parts as a monitor estimates it: ``T + U_g + 1/2 dtheta^T B dtheta + U_elastic``.

    ``half_b`` is ``B / 2``; ``elastic`` the elastic energy from the encoders or
    the torque sensors; rows of (V, n) arrays, or one (n,) sample (a float).
    """
    if np.ndim(dtheta) == 1:
        return kinetic + potential + float((half_b * dtheta).dot(dtheta)) + elastic
    return kinetic + potential + rowdot(half_b * dtheta, dtheta) + elastic
