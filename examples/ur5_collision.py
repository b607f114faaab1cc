"""An elastic-joint UR5 moving through joint-space waypoints while a force hits its
forearm and later its tool flange; the energy residual (eq. 13) sees both.

    python examples/ur5_collision.py

writes examples/output/ur5_collision.png and examples/output/ur5_collision.html.

The same study as examples/panda_collision.py with another URDF: only the robot,
the waypoints and the link names change. Gains from ``motor_pd_gains`` (w = 20
rad/s, m_i = B_i + M_ii at the start pose): K_P = 698, 1328, 620, 216, 221, 127
Nm/rad, K_D = 70, 133, 62, 22, 22, 13 Nms/rad.
"""

from pathlib import Path

import numpy as np

import elasticjoint as ej
from elasticjoint.experiments import run_study
from elasticjoint.plotting import plot_study
from elasticjoint.simulation.gains import motor_pd_gains
from elasticjoint.simulation.point_forces import PointForce
from elasticjoint.trajectories import joint_trajectory
from elasticjoint.viz import write_replay

OUT = Path(__file__).parent / "output"
HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])  # upper arm up, forearm level
THRESHOLD = 2.0  # eps_sigma [W]


def main() -> None:
    robot = ej.load_robot("ur5")  # example-robot-data URDF + robots/ur5.toml
    print(robot)

    # rest, swing left and up, swing right and down, back; at rest at every waypoint (quintic)
    waypoints = [HOME, HOME, [0.7, -1.3, 1.2, -1.5, -1.57, 0.4], [-0.6, -1.8, 1.9, -1.7, -1.57, -0.4], HOME]
    trajectory = joint_trajectory(waypoints, [0.0, 0.5, 3.0, 6.0, 8.5], duration=9.0, robot=robot)

    contacts = [
        # 0.2 m along the forearm from the elbow, against its +y motion
        PointForce("forearm_link", (0.0, -30.0, 0.0), 1.4, 2.0, offset=(0.0, 0.0, 0.2), label="forearm"),
        # on the flange while the tool sweeps along -y
        PointForce("tool0", (0.0, 15.0, 0.0), 4.2, 4.8, label="tool"),
    ]
    gains = motor_pd_gains(robot, trajectory.q[0], bandwidth=20.0)
    run = run_study(robot, trajectory, contacts, gains=gains, threshold=THRESHOLD)

    print(f"simulated {run.result.t[-1]:g} s in {run.result.wall_time:.2f} s")
    for c in run.contacts:
        when = f"detected at {c.first_detection:.3f} s" if c.detected else "NOT detected"
        print(f"  {c.label:8s} on {c.link}, {c.start:g}-{c.end:g} s: {when}, "
              f"peak |sigma| = {c.max_abs_sigma:.2f} W")

    OUT.mkdir(parents=True, exist_ok=True)
    png = OUT / "ur5_collision.png"
    plot_study(run, title="Elastic-joint UR5: forearm and tool contacts").savefig(png, dpi=120)
    print(f"wrote {png}")

    html = OUT / "ur5_collision.html"
    write_replay(run, html, robot=robot, threshold=THRESHOLD)
    print(f"wrote {html}")


if __name__ == "__main__":
    main()
