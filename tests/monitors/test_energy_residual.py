"""Tests of elasticjoint.monitors.energy_residual: the energy residual of eq. 13 as a monitor.

What sigma is (a first-order filter, gain k_sigma, of the external power
q_dot^T tau_ext), that it runs on its own over a log, its options (friction
sign, elastic energy source, no friction term) and how it refuses malformed
samples without changing its state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _runs import (
    D_V,
    K_SIGMA,
    first_order_filter,
    friction_run,
    ideal_robot,
    ideal_run,
    measurement,
    replay,
    trapezoid,
)

from elasticjoint import ElasticJointError, ParameterError
from elasticjoint.errors import MeasurementError
from elasticjoint.experiments import SCENARIOS, run_scenario
from elasticjoint.experiments.run import build_monitors
from elasticjoint.monitors import EnergyResidual

FIELDS = ("q", "dq", "theta", "dtheta", "tau_J")


def filtered_external_power(result) -> np.ndarray:
    """The first-order filter (gain k_sigma) of the trapezoid mean of dq^T tau_ext over each period."""
    power = np.sum(np.asarray(result.dq) * np.asarray(result.tau_ext), axis=1)
    return first_order_filter(trapezoid(power), K_SIGMA, result.control_period)


# ------------------------------------------------------------ the monitor over a log
def test_monitor_replayed_over_the_log_gives_the_logged_sigma():
    """Fed Measurement(t, q, dq, theta, dtheta, tau_J) and the previous row's tau_m, sample
    by sample, a fresh monitor reproduces result.signals["sigma"] to 1e-12 W over 30 s."""
    result = ideal_run().result
    sigma = replay(EnergyResidual(ideal_robot(), K_SIGMA), result)
    assert sigma.shape == result.signals["sigma"].shape == (30001,)
    np.testing.assert_allclose(sigma, result.signals["sigma"], rtol=0, atol=1e-12)


def test_first_update_sets_energy0_and_returns_zero_and_energy_is_eq8():
    result = ideal_run().result
    mon = EnergyResidual(ideal_robot(), K_SIGMA)
    assert mon.update(0.0, measurement(result, 0), np.zeros(3)) == 0.0
    # the monitor's energy estimate on an ideal measurement is the plant's E_J (eq. 8)
    assert mon.energy0 == pytest.approx(result.energy[0], rel=1e-12, abs=1e-9)
    for k in (1000, 4000, 13000, 27000):
        assert mon.energy(measurement(result, k)) == pytest.approx(result.energy[k], rel=1e-12, abs=1e-9)


def test_reset_forgets_every_sample():
    result = ideal_run().result
    a = EnergyResidual(ideal_robot(), K_SIGMA)
    replay(a, result, stop=3050)
    assert a.sigma != 0.0
    a.reset()
    assert a.sigma == 0.0 and a.energy0 is None
    b = EnergyResidual(ideal_robot(), K_SIGMA)
    np.testing.assert_array_equal(replay(a, result, stop=3020), replay(b, result, stop=3020))


# ------------------------------------------------------------ sigma is filtered external power
def test_sigma_is_the_first_order_filter_of_the_external_power_during_contact_B():
    """sigma' = k_sigma (P_ext - sigma): during contact B (3-6 s), after a 10 ms transient,
    sigma equals the discrete filter (a = exp(-k T)) of the trapezoid mean of dq^T tau_ext
    within 0.5 % of max |sigma|.

    Measured: 3.9e-3 W against a peak of 8.03 W (0.05 %). In the first samples after the
    onset the trapezoid is a poor mean (the force switches on inside the first period: at
    t = 3.0 the logged tau_ext is 0), there the difference is up to 0.59 W.
    """
    result = ideal_run().result
    t, sigma = result.t, result.signals["sigma"]
    y = filtered_external_power(result)
    peak = np.max(np.abs(sigma))
    assert peak == pytest.approx(8.03, abs=0.05)
    contact = (t > 3.01) & (t < 6.0)
    diff = np.max(np.abs(sigma[contact] - y[contact]))
    assert diff < 0.005 * peak
    # the filter's values are not trivially small there
    assert np.max(np.abs(y[contact])) > 0.95 * peak


def test_sigma_follows_the_filtered_external_power_over_the_whole_run():
    """Outside 10 ms after each contact switches on or off, |sigma - filter(P_ext)| < 0.02 W
    over the 30 s (measured 8.3e-3 W, at 23.014 s: the integrator's O(h) energy error after
    contact F is released)."""
    result = ideal_run().result
    t, sigma = result.t, result.signals["sigma"]
    y = filtered_external_power(result)
    keep = np.ones(t.size, dtype=bool)
    for c in ideal_run().scenario.contacts:
        for switch in (c.start, c.end):
            keep &= ~((t >= switch) & (t <= switch + 0.01))
    assert np.max(np.abs(sigma[keep] - y[keep])) < 0.02


# ------------------------------------------------------------ options
def test_torque_elastic_energy_equals_encoders_when_the_torque_sensor_is_exact():
    """With noise-free sensors tau_J = K_J (theta - q), so 0.5 tau_J^T K_J^-1 tau_J is the
    encoders' elastic energy: the two residuals agree to 1e-9 W (measured 1.6e-11 W)."""
    result = ideal_run().result
    np.testing.assert_allclose(
        result.tau_J, ideal_robot().joint_stiffness * (result.theta - result.q), rtol=0, atol=1e-10
    )
    torque = replay(EnergyResidual(ideal_robot(), K_SIGMA, elastic_energy="torque"), result)
    np.testing.assert_allclose(torque, result.signals["sigma"], rtol=0, atol=1e-9)


def test_report_friction_sign_differs_by_twice_the_filtered_friction_power():
    """Plant with D_v = 0.8: the report's sign (theta_dot^T (tau_m - f), f = -D_v theta_dot)
    adds the friction power to the motor input instead of removing it, so
    sigma_report - sigma = -filter(2 D_v |theta_dot|^2) (trapezoid over each period), to
    round-off (1e-12 W), and is never positive."""
    result = friction_run().result
    assert result.metadata["scenario"] == "friction-sweep-0.8"
    friction_power = D_V * np.sum(np.asarray(result.dtheta) ** 2, axis=1)
    expected = -first_order_filter(trapezoid(2.0 * friction_power), K_SIGMA, result.control_period)
    diff = result.signals["sigma_report"] - result.signals["sigma"]
    np.testing.assert_allclose(diff, expected, rtol=0, atol=1e-12)
    assert np.max(diff) <= 0.0
    assert np.min(diff) < -0.3  # ~ -0.36 W on this path: the term is not negligible


def test_monitor_without_friction_term_shows_the_negative_friction_bias():
    """No friction term on a plant with friction (eq. 26): sigma loses the friction power,
    sigma_nofriction - sigma = -filter(D_v |theta_dot|^2) exactly (1e-12 W); in phase A
    (no contact) sigma_nofriction itself is that negative bias within 1e-3 W (measured
    5e-5 W, the ideal residual's own error) and is < 0 wherever the motors move."""
    result = friction_run().result
    t = result.t
    plain = replay(EnergyResidual(ideal_robot(), K_SIGMA, friction=None), result)
    friction_power = D_V * np.sum(np.asarray(result.dtheta) ** 2, axis=1)
    bias = -first_order_filter(trapezoid(friction_power), K_SIGMA, result.control_period)
    np.testing.assert_allclose(plain - result.signals["sigma"], bias, rtol=0, atol=1e-12)
    a = (t > 0.0) & (t < 3.0)
    assert np.max(np.abs(plain[a] - bias[a])) < 1e-3
    assert np.min(bias[a]) < -0.04  # about -0.046 W at most on the arc
    moving = a & (bias < -1e-3)
    assert moving.sum() > 2500
    assert np.all(plain[moving] < 0.0)


def test_no_friction_model_scenario_is_the_monitor_without_friction():
    """The case "no-friction-model" (5.2.3) logs exactly the residual without friction term
    on the plant with D_v = 0.8 (same plant as friction-sweep-0.8), here over 1 s."""
    s = SCENARIOS["no-friction-model"]
    monitors = build_monitors(s, ideal_robot().with_parameters(motor_friction=D_V))
    energy = [m for m in monitors if isinstance(m, EnergyResidual)]  # other monitors may be logged beside
    assert [m.name for m in energy] == ["sigma"]
    assert energy[0].friction.is_zero
    short = run_scenario(s.with_(duration=1.0)).result
    plain = replay(EnergyResidual(ideal_robot(), K_SIGMA, friction=None), friction_run().result, stop=1001)
    np.testing.assert_allclose(short.signals["sigma"], plain, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gain": 0.0},
        {"gain": -900.0},
        {"gain": float("nan")},
        {"friction_sign": "wrong"},
        {"elastic_energy": "strain-gauge"},
        {"friction": "lots"},
    ],
)
def test_bad_options_raise_parameter_error(kwargs):
    with pytest.raises(ParameterError):
        EnergyResidual(ideal_robot(), **kwargs)


# ------------------------------------------------------------ malformed samples
def _fed_twins(stop: int = 3050):
    """Two monitors fed the same valid samples 0..stop-1 of the ideal log (inside contact B)."""
    result = ideal_run().result
    a = EnergyResidual(ideal_robot(), K_SIGMA)
    b = EnergyResidual(ideal_robot(), K_SIGMA)
    replay(a, result, stop)
    replay(b, result, stop)
    return result, a, b


def _assert_unchanged_by(bad_call, field: str, stop: int = 3050):
    result, a, b = _fed_twins(stop)
    sigma_before = a.sigma
    with pytest.raises(MeasurementError) as info:
        bad_call(a, result, stop)
    err = info.value
    assert isinstance(err, ElasticJointError)
    assert err.field == field
    assert field in str(err)
    assert a.sigma == sigma_before
    # the next valid sample gives exactly what the twin (never given the bad one) gives
    tau_prev = np.array(result.tau_m[stop - 1])
    for k in range(stop, stop + 3):
        got = a.update(float(result.t[k]), measurement(result, k), tau_prev)
        want = b.update(float(result.t[k]), measurement(result, k), tau_prev)
        assert got == want
        tau_prev = np.array(result.tau_m[k])
    assert got != 0.0


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_measurement_field_is_refused_and_changes_nothing(field, bad):
    def call(mon, result, k):
        m = measurement(result, k)
        value = getattr(m, field).copy()
        value[1] = bad
        mon.update(float(result.t[k]), dataclasses.replace(m, **{field: value}), np.array(result.tau_m[k - 1]))

    _assert_unchanged_by(call, field)


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("length", [2, 4])
def test_wrong_length_measurement_field_is_refused_and_changes_nothing(field, length):
    def call(mon, result, k):
        m = measurement(result, k)
        value = np.resize(getattr(m, field), length)
        mon.update(float(result.t[k]), dataclasses.replace(m, **{field: value}), np.array(result.tau_m[k - 1]))

    _assert_unchanged_by(call, field)


@pytest.mark.parametrize("tau", [np.zeros(2), np.zeros(4), np.array([1.0, np.nan, 2.0])])
def test_bad_tau_m_is_refused_and_changes_nothing(tau):
    def call(mon, result, k):
        mon.update(float(result.t[k]), measurement(result, k), tau)

    _assert_unchanged_by(call, "tau_m")


@pytest.mark.parametrize("when", ["same", "earlier", "nan"])
def test_time_not_after_the_previous_sample_is_refused_and_changes_nothing(when):
    def call(mon, result, k):
        t = {"same": result.t[k - 1], "earlier": result.t[k - 2], "nan": np.nan}[when]
        mon.update(float(t), measurement(result, k), np.array(result.tau_m[k - 1]))

    _assert_unchanged_by(call, "t")


def test_large_finite_values_are_not_refused_as_non_finite():
    """Finite entries whose sum overflows are still finite: the check must not blame tau_m."""
    from elasticjoint.measurement import Measurement
    from elasticjoint.monitors.base import check_sample

    big = np.full(3, 1e308)
    m = Measurement(0.0, big, big, big, big, big)
    check_sample(0.0, m, np.zeros(3), 3, None)  # no error
    bad = Measurement(0.0, big, big, big, big, np.array([1.0, np.nan, 0.0]))
    with pytest.raises(MeasurementError, match="tau_J"):
        check_sample(0.0, bad, np.zeros(3), 3, None)


@pytest.mark.parametrize("link_friction", [0.4, "coulomb"], ids=["viscous link friction", "coulomb link friction"])
def test_joint_damping_and_link_friction_are_removed_from_the_balance(link_friction):
    # eq. 9 with D_J and link friction: dE/dt = dq^T tau_ext + dtheta^T (tau_m - tau_F) - P_int; without a
    # contact sigma must stay at its discretisation level, far below P_int (before: sigma = -P_int)
    import elasticjoint as ej
    from elasticjoint.model.friction import CoulombViscousFriction
    from elasticjoint.trajectories import report_joint_trajectory

    link = CoulombViscousFriction(0.3, 0.2, 0.05) if link_friction == "coulomb" else link_friction
    robot = ej.load_robot("elbow3r", joint_damping=2.0, link_friction=link)
    traj = report_joint_trajectory(np.arange(3001) * 1e-3)
    monitor = EnergyResidual(robot, 900.0, robot.motor_friction)
    res = ej.simulate(
        robot, 3.0, robot.equilibrium_state(traj.q[0]), controller=ej.MotorPDController(robot, traj), monitors=[monitor]
    )
    rel = res.dtheta - res.dq
    p_int = np.einsum("ij,ij->i", rel, robot.joint_damping * rel) + np.einsum(
        "ij,ij->i", res.dq, robot.link_friction.torque(res.dq)
    )
    assert p_int.max() > 0.02  # the robot dissipates inside
    assert np.abs(res.signals["sigma"][50:]).max() < 0.005 * p_int.max()


def test_sigma_without_contact_is_a_first_order_discretisation_error():
    # the report's path for 3 s without contacts: sigma is the plant's O(h) error, nothing else
    from elasticjoint.simulation.point_forces import ContactSchedule

    peaks = []
    for h in (1e-4, 5e-5):
        s = SCENARIOS["ideal"].with_(duration=3.0, plant_step=h, contacts=ContactSchedule([]), phases=())
        peaks.append(float(np.abs(run_scenario(s).result.signals["sigma"][10:]).max()))
    assert peaks[0] < 1e-4  # W (measured 5.2e-5 W)
    assert 1.9 < peaks[0] / peaks[1] < 2.1, peaks
