"""Figure 6 of the report: the ideal case, tool-tip position and velocity vs desired."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_tool_tip

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_tool_tip(run_scenario("ideal", progress=True))
    path = out / "fig06_ideal_tool_tip.png"
    fig.savefig(path, dpi=110)
    print(path)
