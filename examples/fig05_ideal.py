"""Figure 5 of the report: the ideal case, external forces and energy residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_overview

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_overview(run_scenario("ideal", progress=True))
    path = out / "fig05_ideal.png"
    fig.savefig(path, dpi=110)
    print(path)
