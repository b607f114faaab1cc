"""Cost of the energy residual and of a whole run on the 7-joint Panda.

    python benchmarks/bench_panda.py [--quick]

1. ``EnergyResidual.update`` (eq. 13) fed the measurements of a real run (the Panda
   moving under the PD of eq. 22, logged at 1 kHz), mean over many calls; beside it
   the bare Pinocchio calls it makes (kinetic and potential energy) and the ratio.
   Target: at most 20 us per update.
2. A 10 s Panda run, plant 10 kHz, control and monitor 1 kHz: wall time of the
   simulation loop, and of the whole study (inverse kinematics, controller set-up,
   logging of the tool tip and contacts).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

import elasticjoint as ej
from elasticjoint.experiments import run_study
from elasticjoint.measurement import Measurement
from elasticjoint.monitors import EnergyResidual
from elasticjoint.simulation.point_forces import PointForce
from elasticjoint.trajectories import CartesianWaypointPath, cartesian_trajectory, joint_trajectory

READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
TARGET_US = 20.0


def measurements(robot: ej.ElasticRobot) -> tuple[list[Measurement], list[np.ndarray]]:
    """The samples of a 2 s move (all joints, 0.3-0.6 rad), as the monitor saw them."""
    goal = READY + np.array([0.6, 0.3, -0.3, 0.4, 0.3, 0.3, -0.4])
    traj = joint_trajectory([READY, READY, goal], [0.0, 0.2, 2.0], robot=robot)
    res = run_study(robot, traj, []).result
    ms = [Measurement(t=float(t), q=q.copy(), dq=dq.copy(), theta=th.copy(), dtheta=dth.copy(), tau_J=tj.copy())
          for t, q, dq, th, dth, tj in zip(res.t, res.q, res.dq, res.theta, res.dtheta, res.tau_J, strict=True)]
    # update(t_k, m_k, tau) takes the torque held over the period that ended at t_k
    taus = [np.zeros(robot.n)] + [row.copy() for row in res.tau_m[:-1]]
    return ms, taus


def time_updates(monitor: EnergyResidual, ms: list[Measurement], taus: list[np.ndarray], passes: int) -> list[float]:
    """Mean seconds per update, one value per pass over the samples."""
    out = []
    for _ in range(passes):
        monitor.reset()
        update = monitor.update
        start = time.perf_counter()
        for m, tau in zip(ms, taus, strict=True):
            update(m.t, m, tau)
        out.append((time.perf_counter() - start) / len(ms))
    return out


def time_bare(robot: ej.ElasticRobot, ms: list[Measurement], passes: int) -> list[float]:
    model, data = robot.model, robot.model.createData()
    kinetic, potential = pin.computeKineticEnergy, pin.computePotentialEnergy
    out = []
    for _ in range(passes):
        start = time.perf_counter()
        for m in ms:
            kinetic(model, data, m.q, m.dq)
            potential(model, data, m.q)
        out.append((time.perf_counter() - start) / len(ms))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, a 2 s run")
    args = parser.parse_args()
    passes = 3 if args.quick else 10
    duration = 2.0 if args.quick else 10.0

    print(f"python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}, "
          f"{platform.machine()}")
    robot = ej.load_robot("panda")
    ms, taus = measurements(robot)
    print(f"\n1. EnergyResidual.update on the Panda (n = {robot.n}), {len(ms)} logged samples x {passes} passes")
    bare = statistics.median(time_bare(robot, ms, passes)) * 1e6
    print(f"   bare Pinocchio (computeKineticEnergy + computePotentialEnergy): {bare:6.2f} us")
    for label, friction in (("plant's friction model (Coulomb + viscous)", robot.motor_friction),
                            ("no friction term (eq. 26)", None),
                            ("viscous friction only", ej.ViscousFriction(robot.motor_friction.viscous))):
        per = time_updates(EnergyResidual(robot, 900.0, friction), ms, taus, passes)
        mean = statistics.median(per) * 1e6
        verdict = "within" if mean <= TARGET_US else "ABOVE"
        print(f"   update, {label:44s}: {mean:6.2f} us (best pass {min(per) * 1e6:.2f}), "
              f"{mean / bare:4.1f} x bare, {verdict} the {TARGET_US:g} us target")

    print(f"\n2. A {duration:g} s Panda run: plant 10 kHz, control and monitor 1 kHz")
    start_tip = robot.point_position(READY)
    moves = [[0, 0, 0], [0, 0, 0], [0.0, 0.25, 0.1], [0.15, 0.25, -0.1], [0.1, -0.25, 0.0], [0, 0, 0]]
    times = np.array([0.0, 0.5, 2.5, 4.5, 7.0, 9.0]) * (duration / 10.0)
    t0 = time.perf_counter()
    traj = cartesian_trajectory(robot, CartesianWaypointPath.relative(start_tip, moves, times), READY,
                                duration=duration)
    t_ik = time.perf_counter() - t0
    contacts = [PointForce("panda_link5", (-30.0, 0.0, 0.0), 0.31 * duration, 0.39 * duration,
                           offset=(0.0, 0.0, -0.1), label="forearm"),
                PointForce("panda_hand", (0.0, 20.0, 0.0), 0.55 * duration, 0.62 * duration,
                           offset=(0.0, 0.0, 0.05), label="hand")]
    t0 = time.perf_counter()
    run = run_study(robot, traj, contacts)
    res = run.result
    t_study = time.perf_counter() - t0
    steps = int(round(duration / res.plant_step))
    print(f"   inverse kinematics (RK4 CLIK, {traj.t.size} samples):  {t_ik:6.2f} s")
    print(f"   simulation loop (simulate):                  {res.wall_time:6.2f} s = "
          f"{res.wall_time / steps * 1e6:5.1f} us per plant step, real-time factor {res.real_time_factor:.2f}")
    print(f"   whole run_study (controller set-up, loop, logging): {t_study:6.2f} s")
    t0 = time.perf_counter()
    bare_run = ej.simulate(robot, duration, robot.equilibrium_state(READY), tau_m=robot.gravity(READY))
    t_bare = time.perf_counter() - t0
    print(f"   the same loop with a constant torque, no monitor, no contacts: {t_bare:6.2f} s "
          f"(run_study's loop is {res.wall_time / bare_run.wall_time:.2f} x)")
    print("   detections: " + ", ".join(
        f"{c.label} at {c.first_detection:.3f} s" if c.detected else f"{c.label} missed"
        for c in run.contacts))


if __name__ == "__main__":
    main()
