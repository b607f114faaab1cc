"""Tests of elasticjoint.model.friction: torques against closed forms, dissipativity, checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elasticjoint import ElasticJointError, ParameterError
from elasticjoint.model.friction import CoulombViscousFriction, FrictionModel, NoFriction, ViscousFriction


def test_viscous_torque_closed_form(rng):
    f = ViscousFriction([0.8, 1.5, 0.0])
    for _ in range(20):
        v = rng.uniform(-10, 10, size=3)
        tau = f.torque(v)
        np.testing.assert_allclose(tau, [0.8 * v[0], 1.5 * v[1], 0.0], rtol=1e-15, atol=0)
        assert f.power(v) == pytest.approx(0.8 * v[0] ** 2 + 1.5 * v[1] ** 2, rel=1e-12)


def test_viscous_default_is_report_value():
    np.testing.assert_array_equal(ViscousFriction().coefficient, [0.8])


def test_coulomb_viscous_torque_closed_form(rng):
    fc, dv, vs = [2.0, 1.0, 0.5], [0.8, 0.1, 0.0], 0.05
    f = CoulombViscousFriction(fc, dv, vs)
    for _ in range(20):
        v = rng.uniform(-1, 1, size=3)
        expected = [fc[i] * math.tanh(v[i] / vs) + dv[i] * v[i] for i in range(3)]
        np.testing.assert_allclose(f.torque(v), expected, rtol=1e-14, atol=1e-15)
    # far above the smoothing velocity the Coulomb part is F_c sign(v)
    np.testing.assert_allclose(
        f.torque(np.array([10.0, -10.0, 10.0])), [2.0 + 8.0, -1.0 - 1.0, 0.5], rtol=1e-12
    )
    np.testing.assert_array_equal(f.torque(np.zeros(3)), np.zeros(3))


def test_no_friction_is_zero(rng):
    f = NoFriction()
    v = rng.uniform(-5, 5, size=4)
    np.testing.assert_array_equal(f.torque(v), np.zeros(4))
    assert f.power(v) == 0.0
    assert f.is_zero
    assert not ViscousFriction(0.8).is_zero
    assert ViscousFriction(0.0).is_zero
    assert CoulombViscousFriction(0.0, 0.0).is_zero
    assert not CoulombViscousFriction(0.1, 0.0).is_zero


@pytest.mark.parametrize(
    "model",
    [
        ViscousFriction([0.8, 0.0, 3.0]),
        CoulombViscousFriction([2.0, 0.0, 0.3], [0.0, 0.8, 0.1], 0.01),
        NoFriction(),
    ],
    ids=["viscous", "coulomb+viscous", "none"],
)
def test_dissipative(model: FrictionModel, rng):
    v = rng.normal(0.0, 2.0, size=(2000, 3))
    v[:10] *= 1e-6  # also inside the smoothing band
    for row in v:
        tau = model.torque(row)
        assert np.all(row * tau >= 0.0)  # joint by joint
        assert model.power(row) >= 0.0
        assert model.power(row) == pytest.approx(float(row @ tau), rel=1e-12, abs=1e-300)


@pytest.mark.parametrize(
    ("build", "shown"),
    [
        (lambda: ViscousFriction(-0.8), "-0.8"),
        (lambda: ViscousFriction([0.8, float("nan")]), "nan"),
        (lambda: ViscousFriction([[0.8, 0.8]]), "[[0.8, 0.8]]"),
        (lambda: CoulombViscousFriction(-1.0, 0.8), "-1.0"),
        (lambda: CoulombViscousFriction(1.0, float("inf")), "inf"),
        (lambda: CoulombViscousFriction(1.0, 0.8, 0.0), "0.0"),
        (lambda: CoulombViscousFriction(1.0, 0.8, -0.01), "-0.01"),
        (lambda: ViscousFriction([0.8, 0.8]).broadcast(3), "[0.8, 0.8]"),
    ],
)
def test_bad_coefficients_raise_parameter_error(build, shown):
    with pytest.raises(ParameterError) as info:
        build()
    assert isinstance(info.value, ElasticJointError)
    assert shown in str(info.value)


def test_non_numeric_coefficient_raises_parameter_error():
    # ParameterError documents "wrong value, shape or type"; ElasticRobot's own
    # parameters turn a non-numeric value into ParameterError, friction should too.
    with pytest.raises(ParameterError) as info:
        ViscousFriction("abc")
    assert "abc" in str(info.value)


def test_broadcast_to_n_joints():
    f = ViscousFriction(0.8).broadcast(3)
    np.testing.assert_array_equal(f.coefficient, [0.8, 0.8, 0.8])
    np.testing.assert_array_equal(f.torque(np.array([1.0, -2.0, 0.5])), [0.8, -1.6, 0.4])
    g = CoulombViscousFriction(2.0, [0.1, 0.2, 0.3], 0.02).broadcast(3)
    np.testing.assert_array_equal(g.coulomb, [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(g.viscous, [0.1, 0.2, 0.3])
    assert g.smoothing_velocity == 0.02
    # coefficients are read-only copies
    with pytest.raises(ValueError, match="read-only"):
        f.coefficient[0] = 1.0


def test_robot_turns_a_number_into_viscous_friction(make_robot):
    robot = make_robot(motor_friction=0.8)
    assert isinstance(robot.motor_friction, ViscousFriction)
    np.testing.assert_array_equal(robot.motor_friction.coefficient, [0.8, 0.8, 0.8])
    np.testing.assert_allclose(robot.motor_friction_torque([1.0, 2.0, -3.0]), [0.8, 1.6, -2.4])
    robot = make_robot(motor_friction=CoulombViscousFriction(1.0, 0.5, 0.1))
    np.testing.assert_allclose(
        robot.motor_friction_torque([0.1, 0.0, -0.1]),
        [math.tanh(1.0) + 0.05, 0.0, -math.tanh(1.0) - 0.05],
        rtol=1e-14,
    )
    with pytest.raises(ParameterError, match=r"\[0.8, 0.8\]"):
        make_robot(motor_friction=[0.8, 0.8])
