"""Tests of the batched loop: variants stepped together equal the same runs one by one.

Short runs (a fraction of a second) with contacts acting early, so that every
vectorised part (plant with different frictions, the PD law, point forces and
a ramp, noisy sensors with their seeds, finite differences, the energy
residual and its variants) and every per-variant fallback (a callable
controller, a constant torque, a callable external torque, a monitor of
another kind) is exercised. Tolerance: the batch's ABA runs in Pinocchio's
WORLD convention and its contact torques come from a batched RNEA, so the
results agree to round-off, not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elasticjoint import ParameterError, SensorModel, simulate
from elasticjoint.errors import SimulationError
from elasticjoint.experiments import SCENARIOS, run_scenario, run_scenarios
from elasticjoint.model.friction import CoulombViscousFriction
from elasticjoint.monitors import EnergyResidual, MomentumResidual
from elasticjoint.simulation.control import MotorPDController
from elasticjoint.simulation.loop import simulate_batch
from elasticjoint.simulation.point_forces import ContactSchedule, PointForce
from elasticjoint.trajectories import report_joint_trajectory

T = 0.3
ATOL = {
    "q": 1e-11,
    "dq": 1e-9,
    "theta": 1e-11,
    "dtheta": 1e-9,
    "tau_m": 1e-7,
    "tau_J": 1e-7,
    "tau_ext": 1e-9,
    "energy": 1e-9,
}
EARLY = ContactSchedule(
    [
        PointForce("tool_tip", (-30.0, -20.0, 0.0), 0.05, 0.15, label="B"),
        PointForce("link3", (0.0, 0.0, -15.0), 0.1, 0.2, offset=(0.2, 0.0, 0.0), label="D"),
        PointForce("tool_tip", (25.0, -50.0, 0.0), 0.12, 0.25, profile="ramp", label="F"),
    ]
)
Q_START = np.array([math.pi / 2, -0.8230, 1.9823])


class Probe:
    """A monitor the batch does not know: it must be called variant by variant, like simulate does."""

    name = "probe"

    def __init__(self) -> None:
        self.calls = 0

    def reset(self) -> None:
        self.calls = 0

    def update(self, t, measurement, tau_m):
        self.calls += 1
        return float(measurement.q[1] + tau_m[2])


@pytest.fixture(scope="module")
def trajectory():
    return report_joint_trajectory(np.arange(int(round(T / 1e-3)) + 1) * 1e-3)


def variants(make_robot, trajectory):
    """(robot, controller, tau_m, external, sensors, monitors) per variant."""
    out = []
    frictions = (None, 0.8, 2.0, 10.0, 0.8, 0.8, CoulombViscousFriction(0.5, 0.8, 0.05))
    sensors = (
        None,
        SensorModel(link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=1),
        SensorModel(torque=1e-2, seed=2),
        SensorModel(link_encoder=1e-3, motor_encoder=2e-3, velocity="finite-difference", seed=3),
        SensorModel(link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=4),
        None,
        SensorModel(torque=1e-2, seed=5),
    )
    for i, (dv, sens) in enumerate(zip(frictions, sensors, strict=True)):
        extra = {"joint_damping": 1.5, "link_friction": 0.3} if i == 6 else {}  # the internal dissipation
        robot = make_robot(motor_friction=dv, **extra)
        ctrl = MotorPDController(robot, trajectory)
        tau, ext = None, EARLY
        mons = [
            EnergyResidual(robot, 900.0, dv),
            EnergyResidual(robot, 900.0, dv, friction_sign="report", name="sigma_report"),
            MomentumResidual(robot, 50.0 + 10.0 * i, "link", name="r"),
            MomentumResidual(robot, 50.0, "total", friction=dv, name="r_total"),
        ]
        if i == 2:
            mons = [EnergyResidual(robot, 900.0, dv, elastic_energy="torque"), Probe()]
        if i == 4:  # a controller and an external torque the batch calls as they are
            g = robot.gravity(Q_START)
            ctrl = lambda t, m, g=g: g + 100.0 * (Q_START - m.theta) - 20.0 * m.dtheta  # noqa: E731
            ext = lambda t, q: np.array([0.0, 2.0 * math.sin(20 * t), -1.0])  # noqa: E731
        if i == 5:
            ctrl, tau, ext = None, robot.gravity(Q_START) + 1.0, np.array([0.5, -1.0, 0.2])
        out.append((robot, ctrl, tau, ext, sens, mons))
    return out


def run_both(make_robot, trajectory, **kwargs):
    seq_v = variants(make_robot, trajectory)
    bat_v = variants(make_robot, trajectory)
    seq = [
        simulate(
            r,
            T,
            r.equilibrium_state(Q_START),
            controller=c,
            tau_m=tau,
            external=e,
            sensors=s,
            monitors=m,
            **kwargs,
        )
        for r, c, tau, e, s, m in seq_v
    ]
    bat = simulate_batch(
        [v[0] for v in bat_v],
        T,
        [v[0].equilibrium_state(Q_START) for v in bat_v],
        controllers=[v[1] for v in bat_v],
        tau_m=[v[2] for v in bat_v],
        externals=[v[3] for v in bat_v],
        sensors=[v[4] for v in bat_v],
        monitors=[v[5] for v in bat_v],
        **kwargs,
    )
    return seq, bat, seq_v, bat_v


@pytest.fixture(scope="module", params=["euler", "verlet", "symplectic"])
def both(request, make_robot, trajectory):
    h = 1e-3 if request.param == "verlet" else 1e-4
    return run_both(make_robot, trajectory, integrator=request.param, plant_step=h)


def test_batch_equals_sequential_runs(both):
    seq, bat, _, _ = both
    assert len(bat) == len(seq)
    for i, (a, b) in enumerate(zip(seq, bat, strict=True)):
        assert b.t.shape == a.t.shape
        for name, atol in ATOL.items():
            np.testing.assert_allclose(
                getattr(b, name), getattr(a, name), rtol=0, atol=atol, err_msg=f"variant {i}: {name}"
            )
        assert set(b.signals) == set(a.signals)
        for name in a.signals:
            np.testing.assert_allclose(
                b.signals[name], a.signals[name], rtol=0, atol=1e-8, err_msg=f"variant {i}: {name}"
            )
        assert b.plant_step == a.plant_step and b.control_period == a.control_period
    # the runs really differ from each other, and the contacts and the noise act
    assert np.abs(seq[0].q - seq[1].q).max() > 1e-4
    assert np.abs(seq[0].tau_ext).max() > 1.0
    assert np.abs(seq[1].signals["sigma"]).max() > np.abs(seq[0].signals["sigma"][:40]).max()


def test_batch_leaves_the_monitors_as_sequential_runs_do(both):
    _, _, seq_v, bat_v = both
    for a, b in zip(seq_v, bat_v, strict=True):
        for ma, mb in zip(a[5], b[5], strict=True):
            if isinstance(ma, EnergyResidual):
                assert mb.sigma == pytest.approx(ma.sigma, abs=1e-8)
                assert mb.energy0 == pytest.approx(ma.energy0, rel=1e-13)
                assert mb.snapshot()["t"] == ma.snapshot()["t"] == pytest.approx(T)
            elif isinstance(ma, MomentumResidual):
                np.testing.assert_allclose(mb.r, ma.r, rtol=0, atol=1e-8)
                np.testing.assert_allclose(mb.momentum0, ma.momentum0, rtol=1e-13, atol=1e-13)
                # the next sample continues the run as the sequential monitor would
                assert mb.snapshot()["t"] == ma.snapshot()["t"]
            else:
                assert mb.calls == ma.calls == int(round(T / 1e-3)) + 1


def test_batch_of_one_is_the_simulation(make_robot, trajectory):
    r = make_robot(motor_friction=0.8)
    ctrl = MotorPDController(r, trajectory)
    kw = dict(controller=ctrl, external=EARLY, monitors=[EnergyResidual(r, 900.0, 0.8)])
    a = simulate(r, T, r.equilibrium_state(Q_START), **kw)
    (b,) = simulate_batch(
        r,
        T,
        r.equilibrium_state(Q_START),
        controllers=ctrl,
        externals=EARLY,
        monitors=[[EnergyResidual(r, 900.0, 0.8)]],
    )
    for name in ("q", "dtheta", "energy"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.signals["sigma"], b.signals["sigma"])


def test_variants_must_share_the_pinocchio_model(make_robot):
    with pytest.raises(ParameterError, match="share one Pinocchio model"):
        simulate_batch([make_robot(), make_robot(gravity=(0.0, 0.0, -1.62))], 0.01)
    with pytest.raises(ParameterError, match="one item per variant"):
        simulate_batch([make_robot(), make_robot()], 0.01, sensors=[None, None, None])


def test_divergence_names_the_variant_and_the_time(make_robot):
    r = make_robot()
    state = r.equilibrium_state(Q_START)
    with pytest.raises(SimulationError, match="variant 1") as info:
        simulate_batch([r, r], 1.0, state, tau_m=[np.zeros(3), np.array([0.0, 1e300, 0.0])])
    assert info.value.time == pytest.approx(1e-3, abs=1e-15)


def test_scenario_runs_equal_one_by_one(make_robot):
    # the report's cases, shortened: the contacts of section 5 start at 3 s
    names = ("ideal", "torque-noise", "friction-sweep-10")
    scenarios = [
        SCENARIOS[n].with_(duration=0.4, contacts=EARLY, phases=SCENARIOS[n].phases[:1]) for n in names
    ]
    seq = [run_scenario(s) for s in scenarios]
    bat = run_scenarios(scenarios)
    for a, b in zip(seq, bat, strict=True):
        assert b.name == a.name
        np.testing.assert_allclose(b.result.q, a.result.q, rtol=0, atol=1e-11)
        assert set(b.result.signals) == set(a.result.signals)
        for k in a.result.signals:
            np.testing.assert_allclose(b.result.signals[k], a.result.signals[k], rtol=0, atol=1e-8, err_msg=k)
        assert set(b.result.columns) == set(a.result.columns)
        for k, col in a.result.columns.items():
            np.testing.assert_allclose(
                np.asarray(b.result.columns[k], float),
                np.asarray(col, float),
                rtol=1e-9,
                atol=1e-9,
                err_msg=k,
            )
        assert {k: len(v) for k, v in b.events.items()} == {k: len(v) for k, v in a.events.items()}
        assert b.phases.keys() == a.phases.keys()
        for letter, row in a.phases.items():
            for key, value in row.items():
                if isinstance(value, float):
                    assert b.phases[letter][key] == pytest.approx(value, rel=1e-9, abs=1e-9), (letter, key)
                else:
                    assert b.phases[letter][key] == value, (letter, key)
        assert b.result.metadata == a.result.metadata


def test_a_homogeneous_sweep_equals_sequential_runs(make_robot, trajectory):
    # every variant noisy and under the same schedule: the batch's all-rows paths
    def build():
        out = []
        for i, dv in enumerate((0.8, 2.0, 5.0, 10.0)):
            r = make_robot(motor_friction=dv)
            sens = SensorModel(
                link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=10 + i
            )
            out.append((r, MotorPDController(r, trajectory), sens, [EnergyResidual(r, 900.0, dv)]))
        return out

    seq = [
        simulate(r, T, r.equilibrium_state(Q_START), controller=c, external=EARLY, sensors=s, monitors=m)
        for r, c, s, m in build()
    ]
    v = build()
    bat = simulate_batch(
        [x[0] for x in v],
        T,
        v[0][0].equilibrium_state(Q_START),
        controllers=[x[1] for x in v],
        externals=EARLY,
        sensors=[x[2] for x in v],
        monitors=[x[3] for x in v],
    )
    for a, b in zip(seq, bat, strict=True):
        for name, atol in ATOL.items():
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=atol, err_msg=name)
        np.testing.assert_allclose(b.signals["sigma"], a.signals["sigma"], rtol=0, atol=1e-8)
    assert (
        np.abs(seq[0].signals["sigma"] - seq[1].signals["sigma"]).max() > 1e-3
    )  # seeds and frictions differ
