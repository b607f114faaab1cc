"""TorqueLevel: the measured torque's RMS over the momentum residual's memory, and the noise it predicts in r."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from elasticjoint.errors import MeasurementError, ParameterError
from elasticjoint.measurement import Measurement
from elasticjoint.monitors import MomentumResidual, TorqueLevel

T = 1e-3


def _sample(t: float, tau: np.ndarray, q: np.ndarray | None = None) -> Measurement:
    tau = np.asarray(tau, dtype=float)
    q = np.zeros_like(tau) if q is None else q
    return Measurement(t=t, q=q, dq=np.zeros_like(q), theta=q.copy(), dtheta=np.zeros_like(q), tau_J=tau)


def test_a_torque_step_decays_at_twice_the_gain_sample_for_sample():
    """From tau1 to tau2 at t = 0.1 s: S = tau2^2 + (tau1^2 - tau2^2) exp(-2 K (t - 0.1)), exactly, and L
    = sqrt(floor^2 + S); a constant torque gives its own magnitude."""
    K, floor = np.array([50.0, 20.0]), np.array([0.5, 0.0])
    mon = TorqueLevel(2, K, floor)
    tau1, tau2 = np.array([3.0, -1.0]), np.array([-1.0, 4.0])
    t = np.arange(301) * T
    out = np.array([mon.update(tk, _sample(tk, tau1 if tk < 0.1 - 1e-12 else tau2), np.zeros(2)) for tk in t])
    before = t < 0.1 - 1e-12
    np.testing.assert_allclose(out[before], np.broadcast_to(np.sqrt(floor**2 + tau1**2), out[before].shape), rtol=1e-15)
    # the first sample of tau2 is at 0.1 s: S there = b S + (1 - b) tau2^2, one step of the filter
    after = t[~before]
    S = tau2**2 + (tau1**2 - tau2**2) * np.exp(-2 * K * (after[:, None] - 0.1 + T))
    np.testing.assert_allclose(out[~before], np.sqrt(floor**2 + S), rtol=1e-12)


def test_a_batch_is_its_rows_one_by_one_and_snapshots_restore_them():
    rng = np.random.default_rng(4)
    mons = [TorqueLevel(3, g, f) for g, f in ((50.0, 0.1), (10.0, (0.0, 1.0, 2.0)), ((5.0, 50.0, 500.0), 0.3))]
    stacked = TorqueLevel.stack(mons)
    taus = rng.normal(size=(200, 3, 3)) * [1.0, 10.0, 0.1]
    for k, tau in enumerate(taus):
        both = stacked.update(k * T, _sample(k * T, tau, np.zeros((3, 3))), np.zeros((3, 3)))
        for v, m in enumerate(mons):
            np.testing.assert_allclose(both[v], m.update(k * T, _sample(k * T, tau[v]), np.zeros(3)), rtol=1e-14)
    fresh = TorqueLevel(3, 10.0, (0.0, 1.0, 2.0))
    fresh.restore(stacked.snapshot(row=1))
    nxt = rng.normal(size=3)
    np.testing.assert_allclose(fresh.update(1.0, _sample(1.0, nxt), np.zeros(3)),
                               mons[1].update(1.0, _sample(1.0, nxt), np.zeros(3)), rtol=1e-14)


def test_bad_parameters_and_samples_are_refused_and_change_nothing():
    for kwargs, name in (({"gain": 0.0}, "gain"), ({"gain": (1.0, 2.0)}, "gain"), ({"gain": 1.0, "floor": -1.0}, "floor"),
                         ({"gain": 1.0, "floor": np.nan}, "floor")):
        with pytest.raises(ParameterError, match=name):
            TorqueLevel(3, **kwargs)
    with pytest.raises(ParameterError, match="n=0"):
        TorqueLevel(0, 1.0)
    mon = TorqueLevel(2, 50.0)
    first = mon.update(0.0, _sample(0.0, [1.0, 2.0]), np.zeros(2)).copy()
    with pytest.raises(MeasurementError, match="tau_J"):
        mon.update(T, _sample(T, [np.nan, 2.0]), np.zeros(2))
    with pytest.raises(MeasurementError, match="t="):
        mon.update(0.0, _sample(0.0, [1.0, 2.0]), np.zeros(2))
    np.testing.assert_array_equal(mon.level, first)


@pytest.mark.parametrize("gain", [50.0, 200.0])
def test_the_link_residual_noise_is_the_torque_level_times_gamma_sqrt_half_one_minus_a(elbow, gain):
    """The 3R held still in four poses, its torque sensors reading the gravity torque with 1 % multiplicative
    noise: std(r_j) = gamma |tau_j| sqrt((1 - a) / 2), a = exp(-K T), whatever the pose, so |r_j| / L_j has
    one spread in every pose (the torque level L is the torque's magnitude here)."""
    gamma, N = 0.01, 40000
    poses = np.array([[0.0, 0.3, 0.5], [1.0, -0.8, 1.6], [2.0, 1.2, -0.4], [-1.0, 0.1, 2.5]])
    model, data = elbow.model, elbow.model.createData()
    g = np.array([pin.computeGeneralizedGravity(model, data, q).copy() for q in poses])
    r_mon = MomentumResidual.stack([MomentumResidual(elbow, gain=gain) for _ in poses])
    level = TorqueLevel.stack([TorqueLevel(3, gain) for _ in poses])
    rng = np.random.default_rng(7)
    r, L = np.empty((N, 4, 3)), np.empty((N, 4, 3))
    zero = np.zeros((4, 3))
    for k in range(N):
        m = Measurement(t=k * T, q=poses, dq=zero, theta=poses, dtheta=zero,
                        tau_J=g * (1.0 + gamma * rng.standard_normal((4, 3))))
        r[k] = r_mon.update(k * T, m, zero)
        L[k] = level.update(k * T, m, zero)
    a = math.exp(-gain * T)
    settled = slice(int(10 / (gain * T)), None)
    std = r[settled].std(axis=0)  # (poses, joints)
    loaded = np.abs(g) > 1.0  # joints carrying a torque (joint 1's axis is vertical: no gravity torque)
    expected = gamma * np.abs(g) * math.sqrt((1.0 - a) / 2.0)
    np.testing.assert_allclose(std[loaded], expected[loaded], rtol=0.06)
    ratio = (r[settled][:, loaded] / L[settled][:, loaded]).std(axis=0)
    np.testing.assert_allclose(ratio, gamma * math.sqrt((1.0 - a) / 2.0), rtol=0.06)
    assert np.ptp(np.abs(g[loaded])) > 10.0  # the poses' torques differ by far more than the tolerance
