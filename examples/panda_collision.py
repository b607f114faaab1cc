"""An elastic-joint Franka Panda: its tool tip moves through a few waypoints, a force
hits its forearm and later its hand, and the energy residual (eq. 13) sees both.

    python examples/panda_collision.py

writes examples/output/panda_collision.png (tool tip, residual, forces) and
examples/output/panda_collision.html (a replay in the browser).

Gains: the report's K_P = 150, K_D = 50 were tuned for the 3R elbow; on the Panda
they give every joint a closed-loop pole at K_P / K_D = 3 rad/s (a sluggish arm
lagging ~0.3 s behind its path). ``motor_pd_gains`` instead sizes each joint for
the inertia its motor moves, m_i = B_i + M_ii(q_start):
K_P,i = m_i w^2, K_D,i = 2 m_i w with w = 20 rad/s, far below the elastic modes
sqrt(K_J / B) (140-220 rad/s) and the 1 kHz control rate. For this start pose:
K_P = 412, 821, 554, 542, 77, 82, 43 Nm/rad and K_D = 41, 82, 55, 54, 7.7, 8.2, 4.3 Nms/rad.
"""

from pathlib import Path

import numpy as np

import elasticjoint as ej
from elasticjoint.experiments import run_study
from elasticjoint.plotting import plot_study
from elasticjoint.simulation.gains import motor_pd_gains
from elasticjoint.simulation.point_forces import PointForce
from elasticjoint.trajectories import CartesianWaypointPath, cartesian_trajectory
from elasticjoint.viz import write_replay

OUT = Path(__file__).parent / "output"
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])  # Panda "ready" pose
THRESHOLD = 2.0  # eps_sigma [W], as in the report


def main() -> None:
    robot = ej.load_robot("panda")  # example-robot-data URDF + robots/panda.toml, fingers locked
    print(robot)

    # tool tip (panda_hand_tcp): rest, then four straight moves, at rest at every waypoint
    start = robot.point_position(READY)
    moves = [[0, 0, 0], [0, 0, 0], [0.0, 0.25, 0.1], [0.15, 0.25, -0.1], [0.1, -0.25, 0.0], [0, 0, 0]]
    path = CartesianWaypointPath.relative(start, moves, times=[0.0, 0.5, 2.5, 4.5, 7.0, 9.0])
    trajectory = cartesian_trajectory(robot, path, READY, duration=9.5)  # IK, null space -> READY

    contacts = [
        # 0.1 m up the forearm from the wrist, pushing against its motion (it moves along +x then)
        PointForce("panda_link5", (-30.0, 0.0, 0.0), 3.1, 3.9, offset=(0.0, 0.0, -0.1), label="forearm"),
        # on the hand, 5 cm beyond its flange, while the hand sweeps along -y
        PointForce("panda_hand", (0.0, 20.0, 0.0), 5.5, 6.2, offset=(0.0, 0.0, 0.05), label="hand"),
    ]
    gains = motor_pd_gains(robot, trajectory.q[0], bandwidth=20.0)
    run = run_study(robot, trajectory, contacts, gains=gains, threshold=THRESHOLD)

    print(f"simulated {run.result.t[-1]:g} s in {run.result.wall_time:.2f} s; IK tip error <= "
          f"{trajectory.info['tip_error_max']:.1e} m")
    for c in run.contacts:
        when = f"detected at {c.first_detection:.3f} s" if c.detected else "NOT detected"
        print(f"  {c.label:8s} on {c.link}, {c.start:g}-{c.end:g} s: {when}, "
              f"peak |sigma| = {c.max_abs_sigma:.2f} W")

    OUT.mkdir(parents=True, exist_ok=True)
    png = OUT / "panda_collision.png"
    plot_study(run, title="Elastic-joint Panda: forearm and hand contacts").savefig(png, dpi=120)
    print(f"wrote {png}")

    html = OUT / "panda_collision.html"
    write_replay(run, html, robot=robot, threshold=THRESHOLD)
    print(f"wrote {html}")


if __name__ == "__main__":
    main()
