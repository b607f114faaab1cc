"""Figure 17 of the report: the energy residual for D_v = 0.8, 2, 5 and 10 Nms/rad on one scale."""

from pathlib import Path

from elasticjoint.experiments import CASE_GROUPS, run_scenario
from elasticjoint.plotting import plot_friction_compare

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    runs = [run_scenario(name, progress=True) for name in CASE_GROUPS["friction-sweep"]]
    fig = plot_friction_compare(runs)
    path = out / "fig17_friction_compare.png"
    fig.savefig(path, dpi=110)
    print(path)
