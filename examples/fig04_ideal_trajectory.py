"""Figure 4 of the report: the desired tool-tip path of eqs. 15-17."""

from pathlib import Path

from elasticjoint.plotting import plot_ideal_trajectory

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_ideal_trajectory()
    path = out / "fig04_ideal_trajectory.png"
    fig.savefig(path, dpi=110)
    print(path)
