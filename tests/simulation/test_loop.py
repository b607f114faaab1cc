"""Tests of elasticjoint.simulation: rates, errors, the result and its files,
controller and monitor timing, determinism and sensor noise."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from elasticjoint import Measurement, ParameterError, SensorModel, SimulationResult, simulate
from elasticjoint._checks import check_rates
from elasticjoint.errors import SimulationError
from elasticjoint.monitors.base import Monitor
from elasticjoint.simulation.integrator import SemiImplicitEuler

Q_START = np.array([math.pi / 2, -0.8230, 1.9823])  # PARAMETERS.md start point
GROUPS = ("q", "dq", "theta", "dtheta", "tau_m", "tau_J", "tau_ext")


def expected_columns(n: int, extra: tuple[str, ...] = ()) -> list[str]:
    cols = ["t"]
    for g in GROUPS:
        cols += [f"{g}_{i}" for i in range(1, n + 1)]
    return cols + ["energy", *extra]


class Recorder:
    """A monitor that keeps what it was given and returns the sum of the command."""

    def __init__(self, name: str = "probe") -> None:
        self.name = name
        self.calls: list[tuple[float, Measurement, np.ndarray]] = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1
        self.calls.clear()

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> float:
        self.calls.append((t, measurement, np.array(tau_m, dtype=float)))
        return float(np.sum(tau_m))


class VectorMonitor:
    name = "vec"

    def update(self, t: float, measurement: Measurement, tau_m: np.ndarray) -> np.ndarray:
        return np.array([t, tau_m[1]])


class PD:
    """theta-PD with gravity compensation at the start point (report eq. 24 style)."""

    def __init__(self, robot) -> None:
        self.g = robot.gravity(Q_START)
        self.theta_d = Q_START + self.g / robot.joint_stiffness
        self.calls: list[tuple[float, Measurement]] = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def __call__(self, t: float, m: Measurement) -> np.ndarray:
        self.calls.append((t, m))
        ref = self.theta_d + np.array([0.2, 0.1, -0.1]) * math.sin(5.0 * t)
        return self.g + 150.0 * (ref - m.theta) - 50.0 * m.dtheta


# ----------------------------------------------------------------- rates
def test_check_rates_valid():
    assert check_rates(1e-4, 1e-3, 0.1) == (10, 100)
    assert check_rates(1e-3, 1e-3, 2.0) == (1, 2000)
    assert check_rates(5e-5, 1e-3) == (20, 0)


def test_plant_step_not_dividing_control_period(elbow):
    with pytest.raises(ParameterError) as info:
        check_rates(3e-4, 1e-3, 0.1)
    assert "0.0003" in str(info.value)
    assert info.value.name == "plant_step"
    with pytest.raises(ParameterError, match="0.0003"):
        simulate(elbow, 0.01, plant_step=3e-4, control_period=1e-3)
    with pytest.raises(ParameterError, match="0.002"):
        simulate(elbow, 0.01, plant_step=2e-3, control_period=1e-3)  # larger than the period


def test_duration_not_a_multiple_of_control_period(elbow):
    with pytest.raises(ParameterError) as info:
        simulate(elbow, 0.0105)
    assert "0.0105" in str(info.value)
    assert info.value.name == "duration"


@pytest.mark.parametrize("value", [0.0, -1e-4, float("nan")])
def test_bad_plant_step(value):
    with pytest.raises(ParameterError) as info:
        check_rates(value, 1e-3)
    assert repr(value) in str(info.value)


def first_nonfinite_period(robot, state, h, substeps, tau):
    """Index k of the control period (t_k, t_k + T_c] in which the state stops being finite."""
    integ = SemiImplicitEuler(robot, h)
    integ.set_state(state)
    with np.errstate(all="ignore"):
        for k in range(100000):
            for _ in range(substeps):
                integ.step(tau)
            if not np.isfinite(integ.buffer).all():
                return k
    raise AssertionError("did not diverge")


def test_divergence_names_the_time(elbow):
    # h = 1e-2 s is above the stability limit 2 sqrt(B3/K) = 7.3 ms of the stiff motor mode
    state = elbow.equilibrium_state([0.3, 0.2, 0.5])
    k = first_nonfinite_period(elbow, state, 1e-2, 1, np.zeros(3))
    t_fail = (k + 1) * 1e-2
    assert 0.0 < t_fail < 20.0
    with pytest.raises(SimulationError) as info:
        simulate(elbow, 20.0, state, plant_step=1e-2, control_period=1e-2)
    assert info.value.time == pytest.approx(t_fail, abs=1e-12)
    assert f"{t_fail:.6g}" in str(info.value)


def test_huge_torque_diverges_in_the_first_period(elbow):
    with pytest.raises(SimulationError) as info:
        simulate(elbow, 1.0, elbow.equilibrium_state(Q_START), tau_m=[0.0, 1e300, 0.0])
    assert info.value.time == pytest.approx(1e-3, abs=1e-15)
    assert "0.001" in str(info.value)


def test_controller_wrong_length_raises(elbow):
    def ctrl(t, m):
        return np.zeros(3) if t < 0.0045 else np.zeros(2)

    with pytest.raises(SimulationError) as info:
        simulate(elbow, 0.01, elbow.equilibrium_state(Q_START), controller=ctrl)
    assert info.value.time == pytest.approx(0.005, abs=1e-12)
    assert "(2,)" in str(info.value) and "(3,)" in str(info.value)


def test_controller_non_finite_raises(elbow):
    with pytest.raises(SimulationError, match="non-finite") as info:
        simulate(elbow, 0.01, controller=lambda t, m: np.array([0.0, np.nan, 0.0]))
    assert info.value.time == 0.0


def test_bad_torque_arguments(elbow):
    with pytest.raises(ParameterError, match="tau_m"):
        simulate(elbow, 0.01, tau_m=[1.0, 2.0])
    with pytest.raises(ParameterError, match="tau_m"):
        simulate(elbow, 0.01, tau_m=np.zeros(3), controller=lambda t, m: np.zeros(3))
    with pytest.raises(ParameterError, match="external"):
        simulate(elbow, 0.01, external=np.zeros(2))


# ------------------------------------------------------------------ result
@pytest.fixture(scope="module")
def pd_run(elbow):
    """0.2 s of theta-PD with two monitors, shared by the result tests."""
    ctrl = PD(elbow)
    rec = Recorder()
    vec = VectorMonitor()
    res = simulate(
        elbow,
        0.2,
        elbow.equilibrium_state(Q_START),
        controller=ctrl,
        monitors=[rec, vec],
        metadata={"case": "pd"},
    )
    return res, ctrl, rec


def test_result_shapes_and_times(pd_run):
    res, _, _ = pd_run
    assert isinstance(res, SimulationResult)
    N = 201
    assert res.t.shape == (N,)
    for g in GROUPS:
        assert getattr(res, g).shape == (N, 3), g
    assert res.energy.shape == (N,)
    assert res.t[0] == 0.0
    assert res.t[-1] == pytest.approx(0.2, abs=1e-15)
    np.testing.assert_allclose(np.diff(res.t), 1e-3, rtol=1e-9)
    assert res.n == 3
    assert res.joint_names == ("joint1", "joint2", "joint3")
    assert res.plant_step == 1e-4 and res.control_period == 1e-3
    assert res.metadata == {"case": "pd"}
    np.testing.assert_allclose(res.q[0], Q_START, atol=0)


def test_result_arrays_read_only(pd_run):
    res, _, _ = pd_run
    for name in ("t", *GROUPS, "energy"):
        arr = getattr(res, name)
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        res.signals["probe"][0] = 1.0


def test_dataframe_and_csv_round_trip(pd_run, tmp_path):
    res, _, _ = pd_run
    df = res.to_dataframe()
    assert list(df.columns) == expected_columns(3, ("probe", "vec_1", "vec_2"))
    assert len(df) == 201
    np.testing.assert_array_equal(df["q_2"].to_numpy(), res.q[:, 1])
    np.testing.assert_array_equal(df["energy"].to_numpy(), res.energy)
    path = res.to_csv(tmp_path / "sub" / "run.csv")
    back = pd.read_csv(path)
    assert list(back.columns) == list(df.columns)
    for col in df.columns:
        np.testing.assert_allclose(
            back[col].to_numpy(), df[col].to_numpy(), rtol=1e-9, atol=0, err_msg=col
        )


def test_csv_without_monitors_has_exact_columns(elbow, tmp_path):
    res = simulate(elbow, 0.01, elbow.equilibrium_state(Q_START), tau_m=elbow.gravity(Q_START))
    back = pd.read_csv(res.to_csv(tmp_path / "plain.csv"))
    assert list(back.columns) == expected_columns(3)
    assert len(back) == 11


def test_npz_is_loadable(pd_run, tmp_path):
    res, _, _ = pd_run
    path = res.to_npz(tmp_path / "run.npz")
    with np.load(path) as data:
        for col, arr in res.column_arrays().items():
            np.testing.assert_array_equal(data[col], arr)
        meta = json.loads(str(data["__meta__"]))
    assert meta["robot_name"] == "elbow3r"
    assert meta["joint_names"] == ["joint1", "joint2", "joint3"]
    assert meta["plant_step"] == 1e-4
    assert meta["metadata"] == {"case": "pd"}


# ------------------------------------------------- controller and monitors
def test_controller_called_once_per_period(elbow, pd_run):
    res, ctrl, _ = pd_run
    assert ctrl.resets == 1
    times = np.array([t for t, _ in ctrl.calls])
    assert times.size == res.t.size
    np.testing.assert_allclose(times, np.arange(201) * 1e-3, rtol=0, atol=1e-15)
    for k, (t, m) in enumerate(ctrl.calls):
        assert isinstance(m, Measurement)
        assert m.t == t
        # ideal sensors: the measurement is the logged true state
        np.testing.assert_array_equal(m.q, res.q[k])
        np.testing.assert_array_equal(m.dtheta, res.dtheta[k])
        np.testing.assert_allclose(m.tau_J, res.tau_J[k], rtol=1e-15, atol=1e-12)
    # the logged command is what the controller returned at that sample
    fresh = PD(elbow)
    recomputed = np.array([fresh(t, m) for t, m in ctrl.calls])
    np.testing.assert_array_equal(recomputed, res.tau_m)


def test_zero_order_hold_matches_manual_stepping(elbow, pd_run):
    res, _, _ = pd_run
    # replay: the command of sample k drives all 10 plant steps of (t_k, t_k+1]
    integ = SemiImplicitEuler(elbow, 1e-4)
    integ.set_state(elbow.equilibrium_state(Q_START))
    for k in range(res.t.size):
        np.testing.assert_allclose(integ.q, res.q[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(integ.theta, res.theta[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(integ.dtheta, res.dtheta[k], rtol=0, atol=1e-11)
        if k == res.t.size - 1:
            break
        for _ in range(10):
            integ.step(res.tau_m[k])
    # the command really varies from period to period
    assert np.ptp(res.tau_m[:, 1]) > 1.0


def test_monitor_gets_previous_command(pd_run):
    res, _, rec = pd_run
    assert isinstance(rec, Monitor)
    assert rec.resets == 1
    assert len(rec.calls) == res.t.size
    np.testing.assert_array_equal(rec.calls[0][2], np.zeros(3))
    for k in range(1, res.t.size):
        t, m, tau = rec.calls[k]
        assert t == pytest.approx(k * 1e-3, abs=1e-15)
        np.testing.assert_array_equal(tau, res.tau_m[k - 1])
        np.testing.assert_array_equal(m.theta, res.theta[k])
    probe = res.signals["probe"]
    assert probe.shape == (201,)
    np.testing.assert_allclose(probe[1:], res.tau_m[:-1].sum(axis=1), rtol=1e-15)
    assert probe[0] == 0.0
    vec = res.signals["vec"]
    assert vec.shape == (201, 2)
    np.testing.assert_allclose(vec[:, 0], res.t, atol=1e-15)
    np.testing.assert_array_equal(vec[1:, 1], res.tau_m[:-1, 1])
    df = res.to_dataframe()
    np.testing.assert_array_equal(df["probe"].to_numpy(), probe)
    np.testing.assert_array_equal(df["vec_2"].to_numpy(), vec[:, 1])


def test_external_torque_callable_is_applied_every_plant_step(elbow):
    state = elbow.equilibrium_state(Q_START)

    def ext(t, q):
        return np.array([0.0, 0.0, -20.0 * q[2]]) if t >= 0.0052 else np.zeros(3)

    res = simulate(elbow, 0.01, state, tau_m=elbow.gravity(Q_START), external=ext)
    integ = SemiImplicitEuler(elbow, 1e-4)
    integ.set_state(state)
    for i in range(100):
        integ.step(elbow.gravity(Q_START), ext(i * 1e-4, integ.q))
    np.testing.assert_allclose(integ.q, res.q[-1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(integ.dq, res.dq[-1], rtol=0, atol=1e-12)
    # logged at the samples: zero before 5.2 ms, -20 q3 from 6 ms on
    np.testing.assert_array_equal(res.tau_ext[:6], np.zeros((6, 3)))
    np.testing.assert_allclose(res.tau_ext[6:, 2], -20.0 * res.q[6:, 2], rtol=1e-15)
    assert np.abs(res.dq[-1, 2]) > 1e-3  # the push moved the arm


# -------------------------------------------------- determinism and sensors
def test_same_inputs_same_arrays(elbow):
    runs = [
        simulate(
            elbow,
            0.1,
            elbow.equilibrium_state(Q_START),
            controller=PD(elbow),
            monitors=[Recorder()],
        )
        for _ in range(2)
    ]
    for name in ("t", *GROUPS, "energy"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name), err_msg=name)
    np.testing.assert_array_equal(runs[0].signals["probe"], runs[1].signals["probe"])


NOISY = {
    "link_encoder": 0.01,
    "motor_encoder": 0.02,
    "torque": 0.05,
    "link_velocity": 0.1,
    "motor_velocity": 0.1,
}


def noisy_run(elbow, seed: int, **kwargs):
    rec = Recorder()
    sensors = SensorModel(**{**NOISY, **kwargs}, seed=seed)
    res = simulate(
        elbow,
        0.3,
        elbow.equilibrium_state(Q_START),
        tau_m=elbow.gravity(Q_START),
        sensors=sensors,
        monitors=[rec],
    )
    fields = ("q", "dq", "theta", "dtheta", "tau_J")
    meas = {f: np.array([getattr(m, f) for _, m, _ in rec.calls]) for f in fields}
    return res, meas


def test_sensor_noise_is_seeded(elbow):
    res_a, a = noisy_run(elbow, 7)
    res_b, b = noisy_run(elbow, 7)
    res_c, c = noisy_run(elbow, 8)
    for f in a:
        np.testing.assert_array_equal(a[f], b[f], err_msg=f)
    for f in ("q", "theta", "tau_J"):
        assert np.max(np.abs(a[f] - c[f])) > 1e-6, f
    # noise reaches the measurements, never the plant (constant torque, no controller)
    np.testing.assert_array_equal(res_a.q, res_c.q)
    # multiplicative noise of eq. 21: (x_meas - x) / (gamma x) is standard normal
    cases = (("q", 0.01, res_a.q), ("theta", 0.02, res_a.theta), ("tau_J", 0.05, res_a.tau_J))
    for f, gamma, true in cases:
        big = np.abs(true) > 1e-3  # tau_J1 = g1 = 0: noise proportional to zero is zero
        np.testing.assert_array_equal(a[f][~big], true[~big])
        z = (a[f][big] - true[big]) / (gamma * true[big])
        assert z.size >= 600, f
        assert abs(z.mean()) < 0.2, f
        assert 0.85 < z.std() < 1.15, f


def test_finite_difference_velocities(elbow):
    _, m = noisy_run(elbow, 3, velocity="finite-difference")
    np.testing.assert_array_equal(m["dq"][0], np.zeros(3))
    np.testing.assert_array_equal(m["dtheta"][0], np.zeros(3))
    np.testing.assert_allclose(m["dq"][1:], np.diff(m["q"], axis=0) / 1e-3, rtol=1e-9, atol=1e-9)
    fd = np.diff(m["theta"], axis=0) / 1e-3
    np.testing.assert_allclose(m["dtheta"][1:], fd, rtol=1e-9, atol=1e-9)
    # with 1 % encoder noise on ~1 rad the difference is noisy: std ~ 0.01 * sqrt(2) / 1e-3
    assert 5.0 < np.std(m["dq"][1:, 1]) < 30.0


def test_bad_sensor_model():
    with pytest.raises(ParameterError, match="-0.1"):
        SensorModel(torque=-0.1)
    with pytest.raises(ParameterError, match="estimated"):
        SensorModel(velocity="estimated")


def test_an_external_torque_that_uses_the_velocity_is_given_it(elbow):
    # -c dq as an external torque called with (t, q, dq) is the plant's own viscous link friction c:
    # the semi-implicit step evaluates both at the velocity at the start of each plant step
    from elasticjoint.model.friction import ViscousFriction

    c = np.array([0.5, 1.0, 0.3])

    class Damper:
        uses_velocity = True

        def __call__(self, t, q, dq):
            return -c * dq

    state = elbow.equilibrium_state(Q_START)
    state = elbow.state(state.q, np.array([0.5, -0.4, 0.8]), state.theta, state.dtheta)
    tau = elbow.gravity(Q_START)
    a = simulate(elbow, 0.3, state, tau_m=tau, external=Damper())
    b = simulate(elbow.with_parameters(link_friction=ViscousFriction(c)), 0.3, state, tau_m=tau)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.tau_ext[1:], -c * a.dq[1:], rtol=0, atol=1e-12)  # logged as it acted
    assert np.abs(a.dq - simulate(elbow, 0.3, state, tau_m=tau).dq).max() > 1e-2  # the damper acts
