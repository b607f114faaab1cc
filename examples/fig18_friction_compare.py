"""Figure 18 of the report: the residual after each contact ends, D_v = 0.8 vs 10 Nms/rad."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_friction_zoom

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    low = run_scenario("friction-sweep-0.8", progress=True)
    high = run_scenario("friction-sweep-10", progress=True)
    fig = plot_friction_zoom(low, high)
    path = out / "fig18_friction_compare.png"
    fig.savefig(path, dpi=110)
    print(path)
