"""(b) The ideal case (report section 5.1): wall time, real-time factor, where the time goes.

The 30 s path with the four contacts, plant 10 kHz (semi-implicit Euler),
controller and monitor 1 kHz. Rows add one part at a time to the loop, so
their differences are the cost of each part. ``run_scenario('ideal')`` is
the scenario as the package runs it (with the momentum residuals logged
beside sigma, and the post-processing of the log); the straightforward loop
(``baseline.py``) is the same computation written plainly, for the speed-up.

Run: ``python benchmarks/bench_ideal.py``
"""

from __future__ import annotations

import sys
import time

import numpy as np
from _common import Section, ideal_case, interleaved, per_call, us
from baseline import StraightforwardEnergyResidual, straightforward_simulate

import elasticjoint as ej
from elasticjoint.experiments import SCENARIOS, run_scenario
from elasticjoint.monitors import EnergyResidual


def run(quick: bool = False, energy_update: float | None = None) -> Section:
    sec = Section("ideal", "(b) The ideal case: wall time and real-time factor")
    T = 3.0 if quick else 30.0
    repeat = 2 if quick else 3
    c = ideal_case(T)
    p, x0 = c.plant, c.state
    g = p.gravity(x0.q)

    def sim(**kw):
        return lambda: ej.simulate(p, T, x0, **kw).wall_time

    scenario = SCENARIOS["ideal"].with_(duration=T)
    last: dict[str, float] = {}

    def scenario_run() -> float:
        t0 = time.perf_counter()
        r = run_scenario(scenario)
        last["total"] = min(last.get("total", np.inf), time.perf_counter() - t0)
        return r.result.wall_time

    configs = {
        "plant only (constant torque)": sim(tau_m=g),
        "+ controller (eq. 22)": sim(controller=c.controller),
        "+ contacts (eq. 19)": sim(controller=c.controller, external=c.contacts),
        "+ energy residual: the ideal case": sim(
            controller=c.controller, external=c.contacts, monitors=[EnergyResidual(p, 900.0)]
        ),
        "same, Störmer-Verlet h = 1 ms (option)": sim(
            controller=c.controller,
            external=c.contacts,
            monitors=[EnergyResidual(p, 900.0)],
            plant_step=1e-3,
            integrator="verlet",
        ),
        "same, symplectic Euler (momentum form) h = 0.1 ms (option)": sim(
            controller=c.controller,
            external=c.contacts,
            monitors=[EnergyResidual(p, 900.0)],
            integrator="symplectic",
        ),
        "run_scenario('ideal'): + momentum residuals r, r_total (loop)": scenario_run,
    }
    times = interleaved(configs, repeat)
    base = interleaved(
        {
            "straightforward loop (baseline.py)": lambda: straightforward_simulate(
                p, T, x0, c.controller, c.contacts, StraightforwardEnergyResidual(p, 900.0)
            )[1]
        },
        max(1, repeat - 1),
    )
    rows, prev = [], 0.0
    for name, t in times.items():
        step = "" if name.startswith(("same", "run_")) else f"{(t - prev) / (T / 1e-3) * 1e6:.1f} us"
        rows.append([name, f"{t:.3f}", f"{T / t:.1f}", step])
        if not name.startswith(("same", "run_")):
            prev = t
    rows.append(
        [
            "run_scenario('ideal') total, with the post-processing of the log",
            f"{last['total']:.3f}",
            f"{T / last['total']:.1f}",
            "",
        ]
    )
    ((bname, bt),) = base.items()
    rows.append([bname, f"{bt:.3f}", f"{T / bt:.1f}", ""])
    sec.table(["loop", "wall [s]", "real-time factor", "added per control period"], rows)
    ideal = times["+ energy residual: the ideal case"]
    sec.numbers.update(
        ideal_wall=ideal,
        ideal_rtf=T / ideal,
        scenario_loop=times["run_scenario('ideal'): + momentum residuals r, r_total (loop)"],
        scenario_total=last["total"],
        baseline=bt,
        speedup=bt / ideal,
        verlet=times["same, Störmer-Verlet h = 1 ms (option)"],
        symplectic=times["same, symplectic Euler (momentum form) h = 0.1 ms (option)"],
        duration=T,
    )
    plant = times["plant only (constant torque)"]
    sec.text(
        f"Simulated {T:g} s. The ideal case takes **{ideal:.2f} s** (real-time factor {T / ideal:.1f}), "
        f"{bt / ideal:.1f} times faster than the straightforward loop ({bt:.2f} s) measured in the same run. "
        f"The plant alone costs {plant / (T / 1e-4) * 1e6:.2f} us per plant step (one call of Pinocchio's "
        f"ABA costs {us(_aba_call(p, x0))} of it, measured apart), the last column the cost each part adds "
        "per control period."
        + (
            f" The energy residual's update costs {us(energy_update)} on the 3R (benchmark (a))."
            if energy_update
            else ""
        )
    )
    return sec


def _aba_call(robot: ej.ElasticRobot, state: ej.State) -> float:
    """Seconds per ``pin.aba`` call on the robot's model at ``state``, fastest of five passes."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    q, v = state.q, np.zeros(robot.n)

    def calls() -> None:
        for _ in range(20000):
            pin.aba(model, data, q, v, v)

    return per_call(calls, 20000)


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
