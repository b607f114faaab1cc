"""The noise of the report's own model (OriginalModelNoise): in the plant, one number shared by the joints, held."""

from __future__ import annotations

import math

import numpy as np
import pytest

import elasticjoint as ej
from elasticjoint import OriginalModelNoise, ParameterError
from elasticjoint.simulation.loop import simulate_batch
from elasticjoint.simulation.point_forces import ContactSchedule

Q_START = np.array([math.pi / 2, -0.8230, 1.9823])
QUIET = ContactSchedule([])


def _ratio(res, robot) -> np.ndarray:
    """The plant's elastic torque over K_J (theta - q), per sample and joint (NaN where undeflected)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return res.tau_J / (robot.joint_stiffness * (res.theta - res.q))


@pytest.mark.parametrize(
    "kwargs", [{"torque": -0.1}, {"encoder": np.nan}, {"hold": 0.0}, {"hold": -1.0}, {"seed": "abc"}, {"seed": -1}]
)
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(ParameterError):
        OriginalModelNoise(**kwargs)


def test_the_plant_torque_carries_one_shared_number_held_for_a_tenth_of_a_second():
    robot = ej.load_robot("elbow3r")
    state = robot.equilibrium_state(Q_START)
    tau = robot.gravity(Q_START) + np.array([5.0, 0.0, 0.0])  # every joint deflects
    res = ej.simulate(robot, 30.0, state, tau_m=tau, sensors=OriginalModelNoise(torque=0.01))
    ratio = _ratio(res, robot)[1:]  # (the first sample: joint 1 not yet deflected)
    loaded = np.abs(robot.joint_stiffness * (res.theta - res.q))[1:] > 0.5  # [Nm], where the ratio is well defined
    assert loaded[:, 1].all() and loaded.sum() > 0.5 * loaded.size
    shared = np.broadcast_to(ratio[:, 1:2], ratio.shape)
    np.testing.assert_allclose(ratio[loaded], shared[loaded], rtol=1e-9)  # one number for every joint
    n = (ratio[:, 1] - 1.0) / 0.01
    held = n.reshape(-1, 100)  # samples 1..30000 in blocks of 0.1 s (sample k at k ms: block (k-1)//100 ...)
    # ... the draw changes exactly at the multiples of 0.1 s: sample k belongs to the block floor(k / 100)
    blocks = np.floor(np.arange(1, res.t.size) / 100).astype(int)
    per_block = [n[blocks == b] for b in range(blocks.max() + 1)]
    assert all(np.ptp(b) < 1e-6 for b in per_block)
    draws = np.array([b[0] for b in per_block])
    assert draws.size == 301 and abs(draws.mean()) < 0.2 and 0.85 < draws.std() < 1.15  # standard normal
    assert held.shape == (300, 100)
    # seeded: the same seed gives the same draws, another seed others
    again = ej.simulate(robot, 0.5, state, tau_m=tau, sensors=OriginalModelNoise(torque=0.01))
    other = ej.simulate(robot, 0.5, state, tau_m=tau, sensors=OriginalModelNoise(torque=0.01, seed=5))
    np.testing.assert_array_equal(again.tau_J, res.tau_J[: again.t.size])
    assert np.abs(other.tau_J - again.tau_J).max() > 1e-3


def test_encoder_noise_reads_and_drives_the_plant_with_the_same_number():
    robot = ej.load_robot("elbow3r")
    noise = OriginalModelNoise(encoder=1e-3)
    res = ej.simulate(robot, 1.0, robot.equilibrium_state(Q_START), tau_m=robot.gravity(Q_START), sensors=noise)
    factor = _ratio(res, robot)[1:, 1]  # joint 2 carries the arm's weight
    reader = noise.reader()
    for k in (1, 99, 100, 250, 999):
        m = reader.measure(float(res.t[k]), res.q[k], res.dq[k], res.theta[k], res.dtheta[k], res.tau_J[k])
        np.testing.assert_allclose(m.q, res.q[k] * factor[k - 1], rtol=1e-12)
        np.testing.assert_allclose(m.theta, res.theta[k] * factor[k - 1], rtol=1e-12)
        np.testing.assert_array_equal(m.dq, res.dq[k])  # no velocity noise
        np.testing.assert_array_equal(m.tau_J, res.tau_J[k])
    assert 1e-5 < np.abs(factor - 1.0).max() < 5e-3


def test_torque_noise_in_the_plant_leaves_the_residual_as_in_the_ideal_case():
    # the report's claim for 5.2.2: injected power (dq - dtheta)^T delta_tau is tiny; a torque sensor's noise
    # read by the monitor's elastic energy is not
    base = ej.SCENARIOS["ideal"].with_(duration=3.0, contacts=QUIET, phases=())
    ideal = ej.run_scenario(base).result.signals["sigma"]
    original = ej.run_scenario(base.with_(sensors=OriginalModelNoise(torque=0.01))).result.signals["sigma"]
    physical = ej.run_scenario(
        base.with_(sensors=ej.SensorModel(torque=0.01, seed=2), monitor=ej.SCENARIOS["torque-noise"].monitor)
    ).result.signals["sigma"]
    assert np.abs(original).max() < 0.2  # W, against the threshold of 2 W
    assert np.abs(physical).max() > 5.0 * np.abs(original).max()
    assert np.abs(original - ideal).max() > 1e-3  # the noise does act


def test_a_batch_with_original_noise_equals_its_runs():
    robot = ej.load_robot("elbow3r")
    state = robot.equilibrium_state(Q_START)
    sensors = [OriginalModelNoise(torque=0.01), OriginalModelNoise(encoder=1e-3, seed=3), ej.SensorModel(torque=0.01)]
    tau = robot.gravity(Q_START)
    batch = simulate_batch(robot, 0.35, state, tau_m=tau, sensors=sensors)
    for s, b in zip(sensors, batch, strict=True):
        a = ej.simulate(robot, 0.35, state, tau_m=tau, sensors=s)
        np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.tau_J, a.tau_J, rtol=0, atol=1e-8)


def test_a_hold_between_control_instants_is_refused():
    robot = ej.load_robot("elbow3r")
    with pytest.raises(ParameterError, match="hold"):
        ej.simulate(robot, 0.1, robot.equilibrium_state(Q_START), sensors=OriginalModelNoise(torque=0.01, hold=0.0155))


def test_the_original_cases_follow_the_report_model():
    for name, field in (("torque-noise-original", "torque"), ("encoder-noise-original", "encoder")):
        s = ej.SCENARIOS[name]
        assert isinstance(s.sensors, OriginalModelNoise) and getattr(s.sensors, field) > 0
        assert s.monitor.friction_sign == "report" and s.torque_limit == "urdf" and s.plant_friction == 0.8
    assert "torque-noise-original" in ej.experiments.expand_cases(["all"])
