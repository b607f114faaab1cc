"""Figure 12 of the report: no friction term in the residual, elastic torque and residual."""

from pathlib import Path

from elasticjoint.experiments import run_scenario
from elasticjoint.plotting import plot_elastic_torque

if __name__ == "__main__":
    out = Path(__file__).parent / "output"
    out.mkdir(exist_ok=True)
    fig = plot_elastic_torque(run_scenario("no-friction-model", progress=True))
    path = out / "fig12_no_friction_model_elastic_torque.png"
    fig.savefig(path, dpi=110)
    print(path)
