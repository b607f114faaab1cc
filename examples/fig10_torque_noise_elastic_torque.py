"""Figure 10 of the report: noise on the joint torque sensors, elastic torque and residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_elastic_torque

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_elastic_torque(run_scenario("torque-noise", progress=True))
    path = out / "fig10_torque_noise_elastic_torque.png"
    fig.savefig(path, dpi=110)
    print(path)
