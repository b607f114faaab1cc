"""Figure 11 of the report: friction in the plant but not in the residual, forces and residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_overview

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_overview(run_scenario("no-friction-model", progress=True))
    path = out / "fig11_no_friction_model.png"
    fig.savefig(path, dpi=110)
    print(path)
