"""Figure 9 of the report: noise on the joint torque sensors, forces and energy residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_overview

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_overview(run_scenario("torque-noise", progress=True))
    path = out / "fig09_torque_noise.png"
    fig.savefig(path, dpi=110)
    print(path)
