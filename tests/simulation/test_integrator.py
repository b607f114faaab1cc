"""Tests of elasticjoint.simulation.integrator: energy behaviour, power balance (eq. 9), one step by hand.

Free motion (tau_m = 0, no friction) from q = (0.3, 0.2, 0.5), dq = (1, 0, -1),
theta = q + (0.01, -0.01, 0.02), dtheta = (0, 0.5, 0), for 20 s (a chaotic
spatial triple pendulum on springs). Measured at plant step 1e-4 s:

* ``symplectic`` (momentum form): max |E - E(0)| = 0.12 J with gravity, 0.05 J
  without; the mean energy over the last second is within 0.002 J of the mean
  over the first (no secular drift; the band is 0.12 J peak to peak).
* ``euler`` (velocity form, the default, the map of MuJoCo's Euler): not
  symplectic whenever ``M`` depends on ``q``, with or without gravity, so its
  energy drifts at an O(h) rate. With gravity: 0.55 J over 20 s at 1e-4 s,
  0.26 J at 5e-5 s. Without gravity the drift depends on the motion: from
  this state it stays below the band (0.001 J), from dq = (3, 2, -3) it is
  0.067 J over 10 s at 1e-4 s and 0.033 J at 5e-5 s.
* Halving the step halves the band (first order) for both, measured over 5 s
  where the trajectories of the two steps have not yet separated.
"""

from __future__ import annotations

import numpy as np
import pytest

from elasticjoint import ParameterError, State, simulate
from elasticjoint.model.friction import CoulombViscousFriction
from elasticjoint.simulation.integrator import SemiImplicitEuler, SymplecticEuler

Q0 = np.array([0.3, 0.2, 0.5])
FREE_STATE = State(
    q=Q0,
    dq=np.array([1.0, 0.0, -1.0]),
    theta=Q0 + np.array([0.01, -0.01, 0.02]),
    dtheta=np.array([0.0, 0.5, 0.0]),
)
DURATION = 20.0
CONVERGENCE_DURATION = 5.0
SAMPLES_PER_SECOND = 1000  # control period 1 ms
BOUND = {"gravity": 0.25, "no-gravity": 0.07}  # [J], max |E - E(0)| at h = 1e-4 over 20 s (symplectic)
GRAVITY = {"gravity": (0.0, 0.0, -9.81), "no-gravity": (0.0, 0.0, 0.0)}
INTEGRATORS = ("euler", "symplectic")


@pytest.fixture(scope="module")
def free_runs(make_robot):
    """Free-motion runs: (integrator, case, step, duration) -> SimulationResult, computed once."""
    runs = {}
    for case, g in GRAVITY.items():
        robot = make_robot(gravity=g)
        for integrator in INTEGRATORS:
            runs[integrator, case, 1e-4, DURATION] = simulate(
                robot, DURATION, FREE_STATE, plant_step=1e-4, integrator=integrator
            )
            runs[integrator, case, 5e-5, CONVERGENCE_DURATION] = simulate(
                robot, CONVERGENCE_DURATION, FREE_STATE, plant_step=5e-5, integrator=integrator
            )
        runs["euler", case, 5e-5, DURATION] = simulate(robot, DURATION, FREE_STATE, plant_step=5e-5)
    return runs


def max_deviation(energy: np.ndarray) -> float:
    return float(np.max(np.abs(energy - energy[0])))


def window_drift(energy: np.ndarray) -> tuple[float, float]:
    """(mean over the last second - mean over the first second, peak-to-peak in the first second)."""
    first = energy[: SAMPLES_PER_SECOND + 1]
    last = energy[-SAMPLES_PER_SECOND - 1 :]
    return float(last.mean() - first.mean()), float(np.ptp(first))


@pytest.mark.parametrize("case", sorted(GRAVITY))
def test_symplectic_energy_band_bounded(free_runs, case):
    res = free_runs["symplectic", case, 1e-4, DURATION]
    assert res.energy.shape == (int(DURATION * SAMPLES_PER_SECOND) + 1,)
    assert np.all(np.isfinite(res.energy))
    dev = max_deviation(res.energy)
    assert dev <= BOUND[case], f"max |E - E(0)| = {dev:.4g} J over {DURATION:g} s > {BOUND[case]} J"
    # the run really moves: the energy is exchanged between its parts
    assert np.ptp(res.q[:, 0]) > 1.0


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("case", sorted(GRAVITY))
def test_energy_error_is_first_order(free_runs, integrator, case):
    n = int(CONVERGENCE_DURATION * SAMPLES_PER_SECOND) + 1
    coarse = max_deviation(free_runs[integrator, case, 1e-4, DURATION].energy[:n])
    fine = max_deviation(free_runs[integrator, case, 5e-5, CONVERGENCE_DURATION].energy)
    assert 1.7 <= coarse / fine <= 2.3


@pytest.mark.parametrize("case", sorted(GRAVITY))
def test_symplectic_energy_has_no_secular_drift(free_runs, case):
    drift, band = window_drift(free_runs["symplectic", case, 1e-4, DURATION].energy)
    assert band > 0.0
    assert abs(drift) < 0.05 * band, f"drift {drift:.4g} J over {DURATION:g} s, band {band:.4g} J"


def test_euler_without_gravity_drifts_too_at_a_rate_of_order_h(make_robot):
    """Without gravity the velocity-form step is still not symplectic (M depends on q): a fast motion drifts."""
    robot = make_robot(gravity=(0.0, 0.0, 0.0))
    fast = State(FREE_STATE.q, np.array([3.0, 2.0, -3.0]), FREE_STATE.theta, FREE_STATE.dtheta)
    coarse, band = window_drift(simulate(robot, 10.0, fast, plant_step=1e-4).energy)
    fine, _ = window_drift(simulate(robot, 10.0, fast, plant_step=5e-5).energy)
    assert coarse > 0.3 * band  # 0.067 J against a band of 0.14 J
    assert 1.7 <= coarse / fine <= 2.3  # of order h
    symplectic, _ = window_drift(simulate(robot, 10.0, fast, plant_step=1e-4, integrator="symplectic").energy)
    assert abs(symplectic) < 0.1 * coarse
    # from the slower state the same step happens to stay within its band
    drift, band = window_drift(simulate(robot, 10.0, FREE_STATE, plant_step=1e-4).energy)
    assert abs(drift) < 0.05 * band


def test_euler_velocity_form_drifts_at_a_rate_of_order_h_with_gravity(free_runs):
    """The velocity-form step is not symplectic when M(q) and gravity act: its drift halves with h."""
    coarse, band = window_drift(free_runs["euler", "gravity", 1e-4, DURATION].energy)
    fine, _ = window_drift(free_runs["euler", "gravity", 5e-5, DURATION].energy)
    assert coarse > 2.0 * band  # a real drift, several times the band ...
    assert 1.7 <= coarse / fine <= 2.3  # ... of order h
    symplectic, _ = window_drift(free_runs["symplectic", "gravity", 1e-4, DURATION].energy)
    assert abs(symplectic) < 0.02 * coarse


def test_logged_energy_matches_independent_evaluation(free_runs, make_robot):
    res = free_runs["euler", "gravity", 1e-4, DURATION]
    robot = make_robot()
    rows = range(0, res.t.size, 97)
    for k in rows:
        q, dq, th, dth = res.q[k], res.dq[k], res.theta[k], res.dtheta[k]
        recomputed = robot.total_energy(q, dq, th, dth)
        assert res.energy[k] == pytest.approx(recomputed, rel=1e-13, abs=1e-12)
        by_hand = (
            0.5 * dq @ robot.mass_matrix(q) @ dq
            + 0.5 * np.sum(robot.motor_inertia * dth**2)
            + robot.gravity_potential(q)
            + 0.5 * np.sum(robot.joint_stiffness * (th - q) ** 2)
        )
        assert res.energy[k] == pytest.approx(by_hand, rel=1e-10)
    # the logged joint torque is K_J (theta - q)
    np.testing.assert_allclose(res.tau_J, 9000.0 * (res.theta - res.q), rtol=1e-12, atol=1e-9)


# ----------------------------------------------------------------- power balance
TAU_M = np.array([1.0, 30.0, 5.0])
TAU_EXT = np.array([2.0, -5.0, 3.0])


def balance_residual(robot, h, duration, tau_ext=None, integrator=SemiImplicitEuler, dissipation=True):
    """max_i |E_i - E_0 - W_i| with W the work of eq. 9 summed per plant step (``dissipation=False``:
    without the power the plant dissipates)."""
    integ = integrator(robot, h)
    integ.set_state(robot.equilibrium_state(Q0))
    E0 = robot.total_energy(integ.q, integ.dq, integ.theta, integ.dtheta)
    work, worst = 0.0, 0.0
    for i in range(int(round(duration / h))):
        theta0, q0 = integ.theta.copy(), integ.q.copy()
        integ.step(TAU_M, tau_ext)
        dq, dth = integ.dq, integ.dtheta
        rel = dth - dq
        dissipated = (
            dth @ robot.motor_friction.torque(dth) + rel @ (robot.joint_damping * rel) + dq @ robot.link_friction.torque(dq)
        )
        work += TAU_M @ (integ.theta - theta0) - (dissipated * h if dissipation else 0.0)
        if tau_ext is not None:
            work += tau_ext @ (integ.q - q0)
        if i % 10 == 9:
            E = robot.total_energy(integ.q, integ.dq, integ.theta, integ.dtheta)
            worst = max(worst, abs(E - E0 - work))
    E = robot.total_energy(integ.q, integ.dq, integ.theta, integ.dtheta)
    return worst, E - E0


@pytest.mark.parametrize("tau_ext", [None, TAU_EXT], ids=["no-external", "external"])
def test_power_balance_per_plant_step(elbow_viscous, tau_ext):
    # 1 s with D_v = 0.8: the arm falls under gravity, the energy changes by ~70 J.
    # Measured: max residual 0.0069 J (0.0127 J with tau_ext) at h = 1e-4 s, and
    # exactly half of it at 5e-5 s.
    coarse, change = balance_residual(elbow_viscous, 1e-4, 1.0, tau_ext)
    fine, _ = balance_residual(elbow_viscous, 5e-5, 1.0, tau_ext)
    assert abs(change) > 50.0
    assert coarse < 0.02  # J, against a change of ~70 J
    assert 1.9 <= coarse / fine <= 2.1  # the residual is integrator error: O(h)


@pytest.mark.parametrize(
    "params",
    [
        {"motor_friction": 0.8, "joint_damping": 2.0, "link_friction": 0.4},
        {"motor_friction": CoulombViscousFriction(0.5, 0.3, 0.05), "link_friction": CoulombViscousFriction(0.3, 0.2, 0.05)},
    ],
    ids=["joint damping and viscous link friction", "coulomb motor and link friction"],
)
def test_power_balance_with_internal_dissipation(make_robot, params):
    # eq. 9 with every dissipation the plant has: D_J (dtheta - dq), link friction, nonlinear motor friction
    robot = make_robot(**params)
    coarse, change = balance_residual(robot, 1e-4, 1.0, TAU_EXT)
    fine, _ = balance_residual(robot, 5e-5, 1.0, TAU_EXT)
    assert abs(change) > 20.0
    assert coarse < 0.03
    assert 1.8 <= coarse / fine <= 2.2  # the residual is integrator error: O(h)
    # the dissipation is not negligible: leaving it out of the work breaks the balance
    without, _ = balance_residual(robot, 1e-4, 1.0, TAU_EXT, dissipation=False)
    assert without > 20.0 * coarse


def test_power_balance_symplectic(elbow_viscous):
    # the momentum-form step balances the same work within the same O(h) error
    coarse, change = balance_residual(elbow_viscous, 1e-4, 1.0, TAU_EXT, SymplecticEuler)
    fine, _ = balance_residual(elbow_viscous, 5e-5, 1.0, TAU_EXT, SymplecticEuler)
    assert abs(change) > 50.0
    assert coarse < 0.02
    assert 1.7 <= coarse / fine <= 2.3


def test_power_balance_trapezoid_over_the_log(elbow_viscous):
    res = simulate(
        elbow_viscous, 2.0, elbow_viscous.equilibrium_state(Q0), tau_m=TAU_M, external=TAU_EXT
    )
    np.testing.assert_array_equal(res.tau_ext, np.tile(TAU_EXT, (res.t.size, 1)))
    P = np.sum(res.dtheta * (res.tau_m - 0.8 * res.dtheta), axis=1) + res.dq @ TAU_EXT
    for k in (0, 100, res.t.size - 1):
        terms = elbow_viscous.power_terms(res.dq[k], res.dtheta[k], res.tau_m[k], res.tau_ext[k])
        assert terms.total == pytest.approx(P[k], rel=1e-12, abs=1e-12)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(res.t))])
    change = res.energy - res.energy[0]
    assert abs(change[-1]) > 10.0
    assert np.max(np.abs(change - work)) < 0.03  # J (measured 0.012 J at h = 1e-4, 1 ms samples)


# ------------------------------------------------------------ one step by hand
@pytest.mark.parametrize(
    "params",
    [
        {},
        {"motor_friction": 0.8},
        {"motor_friction": 0.8, "joint_damping": 3.0},
        {
            "motor_friction": CoulombViscousFriction(1.5, 0.3, 0.05),
            "joint_damping": [2.0, 1.0, 0.5],
            "link_friction": 0.7,
        },
    ],
    ids=["ideal", "viscous", "viscous-damping", "coulomb-damping-linkfriction"],
)
@pytest.mark.parametrize("with_external", [False, True])
def test_one_step_by_hand(make_robot, rng, params, with_external):
    robot = make_robot(**params)
    h = 1e-4
    for _ in range(5):
        q, dq, dth, tau_m, tau_ext = rng.uniform(-1.5, 1.5, size=(5, 3))
        th = q + rng.uniform(-0.01, 0.01, size=3)
        tau_m = 40.0 * tau_m
        ext = 10.0 * tau_ext if with_external else None

        tau_J = robot.joint_stiffness * (th - q)
        coupling = robot.joint_damping * (dth - dq)
        link_tau = tau_J + coupling - robot.link_friction.torque(dq)
        if ext is not None:
            link_tau = link_tau + ext
        ddq = robot.link_acceleration(q, dq, link_tau)
        ddth = (tau_m - tau_J - coupling - robot.motor_friction.torque(dth)) / robot.motor_inertia
        dq1 = dq + h * ddq
        dth1 = dth + h * ddth
        q1 = q + h * dq1
        th1 = th + h * dth1

        integ = SemiImplicitEuler(robot, h)
        integ.set_state(State(q.copy(), dq.copy(), th.copy(), dth.copy()))
        np.testing.assert_allclose(integ.joint_torque(), tau_J, rtol=1e-14, atol=1e-10)
        integ.step(tau_m, ext)
        s = integ.get_state()
        np.testing.assert_allclose(s.dq, dq1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.dtheta, dth1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.q, q1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.theta, th1, rtol=0, atol=1e-12)
        # velocities first, then positions: explicit Euler would differ by h^2 ddq
        assert np.max(np.abs(s.q - (q + h * dq))) > 1e-9


def test_state_buffer_round_trip(elbow):
    integ = SemiImplicitEuler(elbow, 1e-4)
    s = State(*np.arange(1.0, 13.0).reshape(4, 3))
    integ.set_state(s)
    np.testing.assert_array_equal(integ.buffer, [1, 2, 3, 7, 8, 9, 4, 5, 6, 10, 11, 12])
    out = integ.get_state()
    np.testing.assert_array_equal(out.as_vector(), np.arange(1.0, 13.0))
    integ.q[0] = 99.0  # get_state returned copies
    assert out.q[0] == 1.0
    np.testing.assert_array_equal(State.from_vector(np.arange(1.0, 13.0)).theta, [7, 8, 9])


@pytest.mark.parametrize("step", [0.0, -1e-4, float("nan"), float("inf")])
def test_bad_step_is_parameter_error(elbow, step):
    with pytest.raises(ParameterError) as info:
        SemiImplicitEuler(elbow, step)
    assert repr(step) in str(info.value)
