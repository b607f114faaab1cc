"""Figure 3 of the report: the 3R spatial elbow robot at the start of the path."""

from pathlib import Path

from elasticjoint import load_robot
from elasticjoint.plotting import plot_robot

#: q at t = 0: the tool tip at the arc's start point (0, 0.5, 0.5) m [rad]
Q_START = (1.5707963267948966, -0.8230, 1.9823)

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    robot = load_robot(Path(__file__).parents[1] / "robots" / "elbow3r.toml")
    fig = plot_robot(robot, Q_START, title="Fig. 3: 3R spatial elbow robot at q = (pi/2, -0.8230, 1.9823)")
    path = out / "fig03_robot.png"
    fig.savefig(path, dpi=110)
    print(path)
