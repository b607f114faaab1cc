"""Figure 13 of the report: viscous friction D_v = 0.8 Nms/rad, forces and energy residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_overview

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_overview(run_scenario("friction-sweep-0.8", progress=True))
    path = out / "fig13_friction_0_8.png"
    fig.savefig(path, dpi=110)
    print(path)
