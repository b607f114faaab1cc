"""Tests of the generalized-momentum residual (elasticjoint.monitors.momentum_residual) and its scenario log.

Numbers measured on the ideal case (30 s, plant 10 kHz, monitor 1 kHz, K_I = 50 1/s):
max |r_j| outside contacts and 0.2 s (10/K_I) after each, link-side variant,
4.2e-4, 9.9e-4, 4.5e-4 Nm (torque-free variant 1.1e-3, 2.5e-4, 4.2e-4 Nm);
the two variants differ by at most 0.018, 0.006, 0.023 Nm over the whole run
(at contact onsets). Contacts: B, D, F, G detected after 1, 2, 127, 2 ms,
isolated on links 3, 3, 3, 2.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from elasticjoint import ParameterError, load_robot, simulate
from elasticjoint.detection.events import quiet_mask
from elasticjoint.detection.isolation import isolate, isolate_series
from elasticjoint.errors import MeasurementError
from elasticjoint.experiments import SCENARIOS
from elasticjoint.measurement import Measurement
from elasticjoint.model.friction import CoulombViscousFriction
from elasticjoint.monitors import MomentumResidual

try:  # the session's shared run (tests/_runs.py), so the 30 s case runs once for every test file
    from _runs import ideal_run
except ImportError:  # pragma: no cover - running this file alone without the helpers
    from elasticjoint.experiments import run_scenario

    @lru_cache(maxsize=1)
    def ideal_run():
        return run_scenario("ideal")


Q0 = np.array([math.pi / 2, -0.8230, 1.9823])  # the path's start (PARAMETERS.md)
T = 1e-3


@lru_cache(maxsize=1)
def elbow():
    return load_robot("elbow3r", motor_friction=None)


def hold_controller(robot, q):
    """Motor PD about the static equilibrium at q (eq. 22 with a constant set point)."""
    eq = robot.equilibrium_state(q)
    g = robot.gravity(q)

    def ctrl(t, m):
        return g + 150.0 * (eq.theta - m.theta) - 50.0 * m.dtheta

    return ctrl, eq


def measurement(res, k):
    return Measurement(float(res.t[k]), res.q[k].copy(), res.dq[k].copy(), res.theta[k].copy(),
                       res.dtheta[k].copy(), res.tau_J[k].copy())


# ------------------------------------------------------------ the filter
@pytest.mark.parametrize("variant", ["link", "total"])
def test_constant_force_at_rest_converges_as_a_first_order_filter(variant):
    """Robot held at rest, a constant external torque from t = 0: r_j(t) = tau_j (1 - exp(-K_j t)).

    Measured: within 0.31 % of |tau_j| at every sample for the link variant (the trapezoid on
    tau_J's elastic oscillation, T^2 w^2 A / 12) and 0.0024 % for the total one; within 3e-4 of
    the filter's value after 5 time constants for both."""
    robot = elbow()
    gains = np.array([30.0, 50.0, 80.0])
    tau_ext = np.array([2.0, -5.0, 1.5])
    ctrl, eq = hold_controller(robot, Q0)
    mon = MomentumResidual(robot, gains, variant, name="r")
    res = simulate(robot, 0.2, eq, controller=ctrl, external=tau_ext, monitors=[mon])
    r = res.signals["r"]
    predicted = tau_ext * (1.0 - np.exp(-np.outer(res.t, gains)))
    assert np.max(np.abs(r - predicted) / np.abs(tau_ext)) < (0.004 if variant == "link" else 1e-4)
    for j in range(3):
        k = int(round(5.0 / gains[j] / T))
        assert abs(r[k, j] / tau_ext[j] - (1 - math.exp(-5))) < 4e-4
        assert abs(r[k, j] - tau_ext[j]) < 0.01 * abs(tau_ext[j])
    assert np.max(np.abs(res.dq)) > 1e-4  # the elastic robot does move a little: r must not rely on rest


def test_point_force_at_rest_follows_the_filtered_external_torque():
    """Contact D's force (-15 N along z on link 3 at 0.2 m) on the robot held at rest: the arm
    sags under it (tau_ext = J^T F on joint 3 grows by 4 % in 0.3 s), and r follows the
    first-order filter of the true tau_ext (its interval means) within 1 % of max |tau_ext| at every
    sample (the largest, 0.5 %, just after the onset, where the step excites the joint elasticity and
    the trapezoid on tau_J misses the kink) and within 0.1 % after 5 time constants."""
    from elasticjoint.simulation.point_forces import ContactSchedule, PointForce

    robot = elbow()
    ctrl, eq = hold_controller(robot, Q0)
    sched = ContactSchedule([PointForce("link3", (0.0, 0.0, -15.0), 0.0, 10.0, offset=(0.2, 0.0, 0.0))])
    mon = MomentumResidual(robot, 50.0)
    res = simulate(robot, 0.3, eq, controller=ctrl, external=sched, monitors=[mon])
    r, tau = res.signals["r"], res.tau_ext
    u = np.empty_like(tau)
    u[1:] = 0.5 * (tau[:-1] + tau[1:])
    u[1] = tau[1]  # the force acts from t = 0+, logged as zero at t = 0
    a = math.exp(-50.0 * T)
    y = np.zeros_like(tau)
    for k in range(1, len(y)):
        y[k] = a * y[k - 1] + (1 - a) * u[k]
    scale = np.abs(tau).max(axis=0)
    assert np.all(np.abs(r - y)[:, 1:] < 1e-2 * scale[1:])
    assert np.all(np.abs(r - y)[100:, 1:] < 1e-3 * scale[1:])
    assert np.max(np.abs(tau[:, 0])) < 1e-9 and np.max(np.abs(r[:, 0])) < 1e-6  # vertical force: none on joint 1


def test_seven_joint_arm_with_damping_and_coulomb_friction():
    """Panda (7 joints, D_J > 0, Coulomb + viscous motor friction): both variants reach tau_ext."""
    robot = load_robot("panda")
    q = np.zeros(robot.n) + 0.3
    ctrl, eq = hold_controller(robot, q)
    tau_ext = np.linspace(-2.0, 2.0, robot.n) + 0.1
    mons = [MomentumResidual(robot, 50.0, "link", name="rl"),
            MomentumResidual(robot, 50.0, "total", friction=robot.motor_friction, name="rt")]
    res = simulate(robot, 0.15, eq, controller=ctrl, external=tau_ext, monitors=mons)
    for name in ("rl", "rt"):
        r = res.signals[name]
        np.testing.assert_allclose(r[100], tau_ext * (1 - math.exp(-5)), rtol=2e-3, atol=2e-3)


@pytest.mark.parametrize("variant", ["link", "total"])
def test_update_is_the_docstring_discrete_form(variant, rng):
    """Random samples: r_k = a r_(k-1) + (1 - a) u_k / T with u_k from M, C, g computed here
    (robot.mass_matrix / coriolis_matrix / gravity), Coulomb + viscous motor friction."""
    robot = elbow()
    fric = CoulombViscousFriction(0.3, 0.8, 0.05)
    gains = np.array([40.0, 50.0, 60.0])
    mon = MomentumResidual(robot, gains, variant, friction=fric)
    b = np.asarray(robot.motor_inertia)

    def p_h(m):
        p = robot.mass_matrix(m.q) @ m.dq
        h = robot.coriolis_matrix(m.q, m.dq).T @ m.dq - robot.gravity(m.q)
        if variant == "total":
            p = p + b * m.dtheta
            h = h - fric.torque(m.dtheta)
        else:
            h = h + m.tau_J
        return p, h

    r = np.zeros(3)
    prev = None
    t = 0.0
    for k in range(6):
        period = T if k % 3 else 2 * T  # uneven sampling too
        t = 0.0 if k == 0 else t + period
        m = Measurement(t, *(rng.normal(size=3) for _ in range(5)))
        tau_m = rng.normal(size=3)
        out = mon.update(t, m, tau_m)
        p, h = p_h(m)
        if prev is not None:
            a = np.exp(-gains * period)
            u = p - prev[0] - 0.5 * period * (h + prev[1])
            if variant == "total":
                u -= period * tau_m
            r = a * r + (1 - a) * u / period
        prev = (p, h)
        np.testing.assert_allclose(out, r, rtol=1e-10, atol=1e-10)


def test_returns_a_new_array_each_sample():
    robot = elbow()
    mon = MomentumResidual(robot)
    res = ideal_run().result
    outs = [mon.update(float(res.t[k]), measurement(res, k), res.tau_m[k - 1] if k else np.zeros(3))
            for k in range(3000, 3004)]
    assert len({id(o) for o in outs}) == 4
    kept = outs[1].copy()
    mon.update(float(res.t[3004]), measurement(res, 3004), res.tau_m[3003])
    np.testing.assert_array_equal(outs[1], kept)


# ------------------------------------------------------------ bad input
def _good(k, res):
    return float(res.t[k]), measurement(res, k), (np.array(res.tau_m[k - 1]) if k else np.zeros(3))


@pytest.mark.parametrize("variant", ["link", "total"])
@pytest.mark.parametrize(
    "field,value",
    [("q", np.array([np.nan, 0.0, 0.0])), ("dq", np.zeros(2)), ("theta", np.array([0.0, np.inf, 0.0])),
     ("dtheta", np.zeros(4)), ("tau_J", np.array([0.0, 0.0, np.nan])), ("tau_m", np.array([np.nan, 0, 0])),
     ("tau_m", np.zeros(2)), ("t", float("nan")), ("t", 0.5)],
)
def test_bad_input_raises_and_changes_nothing(variant, field, value):
    """NaN, inf, wrong length or a time not after the last: MeasurementError naming the field;
    the next good samples give exactly what a monitor that never saw the bad one gives."""
    res = ideal_run().result
    mon, ref = MomentumResidual(elbow(), 50.0, variant), MomentumResidual(elbow(), 50.0, variant)
    for k in range(1000, 1003):
        mon.update(*_good(k, res))
        ref.update(*_good(k, res))
    t, m, tau = _good(1003, res)
    if field == "t":
        t = value
    elif field == "tau_m":
        tau = value
    else:
        m = Measurement(m.t, **{f: (value if f == field else getattr(m, f)) for f in ("q", "dq", "theta", "dtheta", "tau_J")})
    with pytest.raises(MeasurementError) as info:
        mon.update(t, m, tau)
    assert info.value.field == field
    for k in range(1003, 1006):
        np.testing.assert_array_equal(mon.update(*_good(k, res)), ref.update(*_good(k, res)))


def test_parameters_are_checked():
    robot = elbow()
    for kwargs in ({"gain": 0.0}, {"gain": [1.0, 2.0]}, {"gain": np.nan}, {"variant": "motor"},
                   {"thresholds": [-1.0, 1.0, 1.0]}):
        with pytest.raises(ParameterError):
            MomentumResidual(robot, **kwargs)
    mon = MomentumResidual(robot, [10.0, 20.0, 50.0], thresholds=0.5)
    assert mon.settling_time == pytest.approx(0.5)
    assert mon.signals == ("r_1", "r_2", "r_3")
    with pytest.raises(ParameterError):
        MomentumResidual(robot).detected()


def test_reset_starts_over():
    res = ideal_run().result
    mon = MomentumResidual(elbow())
    first = [mon.update(*_good(k, res)) for k in range(3000, 3050)]
    mon.reset()
    again = [mon.update(*_good(k, res)) for k in range(3000, 3050)]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    assert np.all(first[0] == 0.0)


# ------------------------------------------------------------ the ideal run
def test_quiet_while_the_robot_moves_without_contact():
    """Outside contacts and 10/K_I after each (phases A, C, E, FG, H; the arm moves in A, C, FG, H):
    |r_j| < 2e-3 Nm for both variants (measured 4.2e-4, 9.9e-4, 4.5e-4 and 1.1e-3, 2.5e-4, 4.2e-4)."""
    run = ideal_run()
    res = run.result
    quiet = quiet_mask(res.t, run.scenario.contacts, run.scenario.monitor.momentum.window)
    moving = quiet & (np.linalg.norm(res.dq, axis=1) > 0.05)
    assert moving.sum() > 8000  # most of the arc and the line
    for name in ("r", "r_total"):
        assert np.max(np.abs(res.signals[name][quiet])) < 2e-3
    assert run.momentum.false_positive_time == 0.0


def test_both_variants_agree_in_the_ideal_case():
    res = ideal_run().result
    diff = np.abs(res.signals["r"] - res.signals["r_total"])
    assert np.max(diff) < 0.03  # over the whole run, onsets included (measured 0.023 Nm)
    settled = np.ones(res.t.size, bool)
    for c in SCENARIOS["ideal"].contacts:  # leave out 10/K_I = 0.2 s after each onset and end
        settled &= ~(((res.t > c.start) & (res.t < c.start + 0.2)) | ((res.t > c.end) & (res.t < c.end + 0.2)))
    assert np.max(diff[settled]) < 2e-3


def test_r_matches_tau_ext_once_settled():
    """During each contact, from 5/K_I after its start: |r - tau_ext| < 0.2 Nm (the filter's lag
    behind a tau_ext that changes as the arm moves; the largest, 0.15 Nm, on joint 1 during F)."""
    res = ideal_run().result
    for c in SCENARIOS["ideal"].contacts:
        m = (res.t > c.start + 0.1) & (res.t < c.end)
        assert np.max(np.abs(res.signals["r"][m] - res.tau_ext[m])) < 0.2


EXPECTED_LINK = {"B": 3, "D": 3, "F": 3, "G": 2}


@pytest.mark.parametrize("label", ["B", "D", "F", "G"])
def test_isolation_on_the_reports_contacts(label):
    """The last joint with |r_j| > eps_j is the struck link: link 3 for B, D, F (tool tip, link 3),
    link 2 for G; at the middle of each contact and on most detected samples."""
    run = ideal_run()
    c = next(c for c in run.scenario.contacts if c.label == label)
    eps = np.array(run.scenario.monitor.momentum.thresholds)
    res = run.result
    k = int(np.searchsorted(res.t, 0.5 * (c.start + c.end) + (0.3 if label == "B" else 0.0)))
    assert isolate(res.signals["r"][k], eps) == EXPECTED_LINK[label]
    row = run.momentum.contacts[label]
    assert row["detected"] and row["isolated_link"] == EXPECTED_LINK[label] == row["expected_link"]
    assert row["isolation_share"] > (0.9 if label == "B" else 0.999)


def test_isolation_limit_force_parallel_to_the_joint_axes():
    """During B, around 4.3 s, the horizontal tip force is perpendicular to the arm's plane (parallel
    to the axes of joints 2 and 3): only joint 1 sees it and the rule answers link 1."""
    run = ideal_run()
    res = run.result
    iso = res.columns["isolated_link"]
    m = (res.t > 3.0) & (res.t < 6.0) & (iso == 1)
    assert 0.1 < m.sum() * T < 0.2
    assert 4.2 < res.t[m].min() and res.t[m].max() < 4.5


def test_isolate_rule():
    eps = np.array([0.5, 0.5, 0.2])
    assert isolate([0.0, 0.0, 0.0], eps) == 0
    assert isolate([3.0, 0.1, 0.0], eps) == 1
    assert isolate([3.0, -2.0, 0.1], eps) == 2
    assert isolate([0.0, 0.0, -0.21], eps) == 3
    assert isolate([0.0, 0.6, 0.2], eps) == 2  # at the threshold is not above
    rows = np.array([[0, 0, 0], [3, 0.1, 0], [3, -2, 0.1], [0, 0, -0.21]], dtype=float)
    np.testing.assert_array_equal(isolate_series(rows, eps), [0, 1, 2, 3])


def test_summary_and_log_columns():
    run = ideal_run()
    s = run.summary()
    assert s["contacts_detected_count"] == "2/4"  # the energy residual, unchanged
    m = s["momentum"]
    assert m["contacts_detected"] == ["B", "D", "F", "G"] and m["contacts_detected_count"] == "4/4"
    assert m["isolated_links"] == EXPECTED_LINK
    assert m["variants"]["r_total"]["contacts_detected_count"] == "4/4"
    assert m["combined"]["contacts_detected"] == ["B", "D", "F", "G"]
    assert all(m["contacts"][c]["detection_delay"] <= 0.003 for c in "BDG")
    assert m["contacts"]["F"]["detection_delay"] < 0.2  # a ramp from zero (sigma: about 3.5 s)
    cols = run.result.column_arrays()
    for name in ("r_1", "r_2", "r_3", "r_total_1", "F_hat_x", "F_hat_y", "F_hat_z", "collision_momentum",
                 "isolated_link"):
        assert name in cols
    detected = cols["collision_momentum"].astype(bool)
    assert np.all(np.isnan(cols["F_hat_x"][~detected])) and np.all(np.isfinite(cols["F_hat_x"][detected]))
    assert s["parameters"]["monitor"]["momentum"]["gain"] == 50.0


def test_figure_sigma_beside_r_phase_by_phase():
    import sys

    from elasticjoint.plotting import plot_sigma_and_momentum

    had_pyplot = "matplotlib.pyplot" in sys.modules
    fig = plot_sigma_and_momentum(ideal_run())
    assert len(fig.axes) == 3 * 4  # sigma, r, isolated link for B, D, F, G
    titles = [ax.get_title() for ax in fig.axes[:4]]
    assert titles[1].startswith("D: sigma misses, r detects") and "isolated link 2" in titles[3]
    assert len(fig.axes[4].lines) >= 3  # r_1..r_3 (and their thresholds)
    assert had_pyplot or "matplotlib.pyplot" not in sys.modules


@pytest.mark.parametrize("variant", ["link", "total"])
def test_a_refused_first_batch_leaves_room_for_another_batch_size(variant):
    robot = load_robot("elbow3r")
    mon, ref = MomentumResidual(robot, variant=variant), MomentumResidual(robot, variant=variant)
    q = np.tile([0.3, -0.5, 0.9], (3, 1))
    zeros = np.zeros((3, 3))
    with np.errstate(all="ignore"), pytest.raises(MeasurementError, match="non-finite momentum"):
        mon.update(0.0, Measurement(0.0, q, np.full((3, 3), 1e160), q, zeros, zeros), zeros)
    m2 = Measurement(0.0, q[:2], np.full((2, 3), 0.1), q[:2], np.zeros((2, 3)), np.zeros((2, 3)))
    for t in (0.0, 1e-3):
        np.testing.assert_array_equal(mon.update(t, m2, np.ones((2, 3))), ref.update(t, m2, np.ones((2, 3))))
    assert mon.snapshot()["buf"].shape == (2, 21)
