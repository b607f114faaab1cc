"""Tests of the fast paths: the fused integrator step, Störmer-Verlet, the contact torques, the CSV writer.

The fused step (one ABA, one matrix product) must equal the semi-implicit
Euler step written out operation by operation (as in the first
implementation, here as an independent check) up to round-off, for every
friction configuration; Störmer-Verlet must converge at second order, also
through a contact force that switches on; the loop's contact torques must be
the bound schedule's numbers bit for bit; the CSV writer's floats must read
back bit for bit, NaN as an empty field.
"""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from elasticjoint import ParameterError, State, simulate
from elasticjoint.model.friction import CoulombViscousFriction
from elasticjoint.simulation.integrator import SemiImplicitEuler, StormerVerlet, make_integrator
from elasticjoint.simulation.point_forces import (
    ContactSchedule,
    PointForce,
    PointForceTorque,
    report_contacts,
)
from elasticjoint.simulation.result import csv_text

Q0 = np.array([0.3, 0.2, 0.5])
STATE = State(Q0, np.array([1.0, 0.0, -1.0]), Q0 + np.array([0.01, -0.01, 0.02]), np.array([0.0, 0.5, 0.0]))
TAU = np.array([1.0, 30.0, 5.0])


def reference_step(robot, x: np.ndarray, tau_m: np.ndarray, tau_ext: np.ndarray, h: float) -> np.ndarray:
    """One semi-implicit Euler step written out (eqs. 1, 4, 5), x = [q, theta, dq, dtheta]."""
    n = robot.n
    q, th, dq, dth = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
    tau_j = robot.joint_stiffness * (th - q)
    coupling = robot.joint_damping * (dth - dq)
    tau_link = tau_j + tau_ext + coupling - robot.link_friction.torque(dq)
    ddq = pin.aba(robot.model, robot.model.createData(), q, dq, tau_link)
    ddth = (tau_m - tau_j - coupling - robot.motor_friction.torque(dth)) / robot.motor_inertia
    dq2, dth2 = dq + h * ddq, dth + h * ddth
    return np.concatenate([q + h * dq2, th + h * dth2, dq2, dth2])


FRICTIONS = {
    "none": {},
    "viscous": {"motor_friction": 0.8},
    "coulomb": {"motor_friction": CoulombViscousFriction(0.5, 0.3, 0.05)},
    "damping and link friction": {"joint_damping": 2.0, "link_friction": 0.4, "motor_friction": 0.8},
    "nonlinear link friction": {"link_friction": CoulombViscousFriction(0.2, 0.1, 0.05)},
}


@pytest.mark.parametrize("case", sorted(FRICTIONS))
def test_fused_step_equals_the_written_out_step(make_robot, case):
    robot = make_robot(**FRICTIONS[case])
    integ = SemiImplicitEuler(robot, 1e-4)
    integ.set_state(STATE)
    x = np.concatenate([STATE.q, STATE.theta, STATE.dq, STATE.dtheta])
    ext = np.array([0.5, -2.0, 1.0])
    for i in range(200):
        tau_ext = ext if i % 3 else np.zeros(3)
        integ.step(TAU, tau_ext)
        x = reference_step(robot, x, TAU, tau_ext, 1e-4)
    np.testing.assert_allclose(integ.buffer, x, rtol=0, atol=1e-12)
    assert np.abs(integ.buffer - np.concatenate([STATE.q, STATE.theta, STATE.dq, STATE.dtheta])).max() > 1e-3


@pytest.mark.parametrize("cls", [SemiImplicitEuler, StormerVerlet])
def test_advance_equals_repeated_steps_of_one_period(elbow_viscous, cls):
    # advance(10) holds tau_m: the same as 10 calls of step for Euler (the link torque slot is
    # refreshed at each call of step, at the start of advance only: round-off apart)
    a, b = cls(elbow_viscous, 1e-4), cls(elbow_viscous, 1e-4)
    a.set_state(STATE)
    b.set_state(STATE)
    ext = lambda t, q, dq=None: np.array([0.0, 3.0 * q[1], 1.0])  # noqa: E731
    for k in range(20):
        a.advance(TAU, 10, ext, k * 1e-3)
        if cls is SemiImplicitEuler:
            for i in range(10):
                b.step(TAU, ext(k * 1e-3 + i * 1e-4, b.q))
    if cls is SemiImplicitEuler:
        np.testing.assert_allclose(a.buffer, b.buffer, rtol=0, atol=1e-12)
    # the state-dependent external torque is evaluated within advance: the method keeps its order
    # (Euler 1, Verlet 2) against a run at h = 2e-6 s, so the force is not held over the period

    def run(h: float) -> np.ndarray:
        integ = cls(elbow_viscous, h)
        integ.set_state(STATE)
        for k in range(20):
            integ.advance(TAU, round(1e-3 / h), ext, k * 1e-3)
        return integ.buffer.copy()

    ref = run(2e-6)
    errors = [np.abs(run(h) - ref).max() for h in (1e-4, 5e-5)]
    np.testing.assert_allclose(run(1e-4), a.buffer, rtol=0, atol=1e-12)
    order = 1 if cls is SemiImplicitEuler else 2
    assert 0.8 * 2**order < errors[0] / errors[1] < 1.2 * 2**order, errors
    assert np.abs(a.buffer - ref).max() < 0.01 < np.abs(ref - np.concatenate([STATE.q, STATE.theta, STATE.dq, STATE.dtheta])).max()


def test_odd_substeps_land_in_the_buffer(elbow):
    a, b = SemiImplicitEuler(elbow, 1e-4), SemiImplicitEuler(elbow, 1e-4)
    a.set_state(STATE)
    b.set_state(STATE)
    a.advance(TAU, 7)
    for _ in range(7):
        b.advance(TAU, 1)
    np.testing.assert_allclose(a.buffer, b.buffer, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(a.q, a.buffer[:3])


def _max_error(robot, integrator, h, T, reference, **kw):
    res = simulate(robot, T, STATE, tau_m=TAU, plant_step=h, integrator=integrator, **kw)
    return float(np.abs(res.q - reference.q).max())


@pytest.mark.parametrize("case", ["viscous", "damping and link friction", "nonlinear link friction"])
def test_verlet_is_second_order_and_euler_first(make_robot, case):
    robot = make_robot(**FRICTIONS[case])
    T = 0.2
    ref = simulate(robot, T, STATE, tau_m=TAU, plant_step=2e-6, integrator="verlet")
    ev = [_max_error(robot, "verlet", h, T, ref) for h in (5e-4, 2.5e-4)]
    ee = [_max_error(robot, "euler", h, T, ref) for h in (5e-4, 2.5e-4)]
    assert 3.5 < ev[0] / ev[1] < 4.5, ev
    assert 1.7 < ee[0] / ee[1] < 3.0, ee  # first order (not yet asymptotic at 0.5 ms)
    assert ev[0] < ee[0] and ev[1] < ee[1] / 2


def test_verlet_stays_second_order_through_a_contact_switching_on(make_robot):
    robot = make_robot()
    schedule = ContactSchedule([PointForce("tool_tip", (-30.0, -20.0, 0.0), 0.05, 0.15, label="B")])
    T = 0.2
    ref = simulate(robot, T, STATE, tau_m=TAU, external=schedule, plant_step=2e-6, integrator="verlet")
    ev = [_max_error(robot, "verlet", h, T, ref, external=schedule) for h in (5e-4, 2.5e-4)]
    assert 3.5 < ev[0] / ev[1] < 4.5, ev


def test_make_integrator_names():
    with pytest.raises(ParameterError, match="integrator") as info:
        make_integrator("rk4", None, 1e-4)
    assert (info.value.name, info.value.value) == ("integrator", "rk4")
    assert "euler" in str(info.value) and "verlet" in str(info.value)  # says which names exist


def test_point_force_torque_is_the_bound_schedule_bit_for_bit(elbow, rng):
    schedule = report_contacts()
    bound = schedule.bind(elbow)
    fast = PointForceTorque(schedule, elbow)
    times = np.arange(30001) * 1e-3
    periods = fast.periods(times, 1e-3)
    for _ in range(3000):
        k = int(rng.integers(0, 30000))
        t = times[k] + int(rng.integers(0, 10)) * 1e-4
        q = rng.normal(size=3)
        np.testing.assert_array_equal(fast(t, q), bound(t, q))
        fn = periods[k]
        assert (fn is None) == (not bound.active_between(times[k], times[k] + 1e-3))
        if fn is not None:
            np.testing.assert_array_equal(fn(t, q), bound(t, q))


def test_csv_text_round_trips_floats(rng):
    cols = {
        "t": np.arange(50) * 1e-3,
        "x_1": rng.normal(size=50) * 10.0 ** rng.integers(-12, 12, size=50),
        "flag": (rng.normal(size=50) > 0).astype(np.int8),
        "gap": np.where(rng.normal(size=50) > 0, np.nan, 1.5),
        "edge": np.array([0.0, -0.0, np.inf, -np.inf, 1e-300, 123456789012.5] * 8 + [0.1, 2.0]),
    }
    text = csv_text(cols)
    lines = text.split("\n")
    assert lines[0] == '"t","x_1","flag","gap","edge"' and lines[-1] == "" and len(lines) == 52
    rows = [line.split(",") for line in lines[1:-1]]
    assert all(len(row) == 5 for row in rows)
    for j, (name, arr) in enumerate(cols.items()):
        fields = [row[j] for row in rows]
        if arr.dtype.kind == "i":
            assert fields == [str(v) for v in arr.tolist()], name  # integers as integers
            continue
        assert [f == "" for f in fields] == np.isnan(arr).tolist(), name  # NaN: an empty field
        back = np.array([float(f) if f else np.nan for f in fields])
        assert back.tobytes() == arr.tobytes(), name  # the same doubles, -0.0 and inf included
    pd.testing.assert_frame_equal(
        pd.read_csv(io.StringIO(text)), pd.DataFrame(cols), check_dtype=False, rtol=1e-15, atol=1e-300
    )
    # a name with a comma is quoted, and read back
    assert list(pd.read_csv(io.StringIO(csv_text({"a,b": np.zeros(2)}))).columns) == ["a,b"]


def test_verlet_is_second_order_with_nonlinear_motor_friction(make_robot):
    # a smooth Coulomb-like friction of a few Nm: the drift's predicted motor velocity must include it
    # (an unwritten friction slot there leaves an O(h) error that shows below h = 1e-4 s)
    robot = make_robot(motor_friction=CoulombViscousFriction(3.0, 0.3, 1.0))
    n = robot.n
    q0 = np.linspace(0.2, 0.5, n)
    state = robot.state(q0, np.linspace(1.0, -1.0, n), q0 + 0.01, 0.5 * np.ones(n))
    tau = robot.gravity(q0) + 1.0
    T = 0.2
    ref = simulate(robot, T, state, tau_m=tau, plant_step=5e-7, integrator="verlet")
    err = [
        float(np.abs(simulate(robot, T, state, tau_m=tau, plant_step=h, integrator="verlet").q - ref.q).max())
        for h in (1.25e-4, 6.25e-5, 3.125e-5)
    ]
    assert 3.7 < err[0] / err[1] < 4.3, err
    assert 3.7 < err[1] / err[2] < 4.3, err
