"""Figure 8 of the report: noise on the position encoders, tool-tip position and velocity."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_tool_tip

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_tool_tip(run_scenario("encoder-noise", progress=True))
    path = out / "fig08_encoder_noise_tool_tip.png"
    fig.savefig(path, dpi=110)
    print(path)
