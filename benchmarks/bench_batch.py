"""(e) Batches: N scenario variants simulated together against N runs one after another.

The variants are the sweeps of section 5.2: plant and monitor viscous
friction cycling through D_v = 0.8, 2, 5, 10 Nms/rad, encoder noise
(gamma = 0.001) with a different seed per variant, the energy residual and
its report-sign variant, the ideal case's path, controller and contacts.
:func:`elasticjoint.batch.simulate_batch` steps them in lockstep;
sequentially each is one :func:`elasticjoint.simulate` call. Sequential
throughput does not depend on N (the runs are independent), so it is
measured on min(N, 8) runs. The table also times the 8 cases of
``elasticjoint reproduce --case all`` end to end (scenario set-up,
simulation, post-processing of the logs), and the command itself.

Run: ``python benchmarks/bench_batch.py``
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np
from _common import ROOT, Section, ideal_case
from elasticjoint.batch import default_threads, run_scenarios_batch, simulate_batch

import elasticjoint as ej
from elasticjoint.batch import default_threads, run_scenarios_batch, simulate_batch
from elasticjoint.experiments import SCENARIOS, expand_cases, run_scenario
from elasticjoint.monitors import EnergyResidual

FRICTIONS = (0.8, 2.0, 5.0, 10.0)


def _variants(N: int, T: float):
    c = ideal_case(T)
    base = c.plant
    plants, ctrls, sensors, monitors = [], [], [], []
    from elasticjoint.control import MotorPDController

    for i in range(N):
        dv = FRICTIONS[i % len(FRICTIONS)]
        p = base.with_parameters(motor_friction=dv)
        plants.append(p)
        ctrls.append(MotorPDController(p, c.trajectory, c.scenario.gains))
        sensors.append(
            ej.SensorModel(
                link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=i
            )
        )
        monitors.append(
            [
                EnergyResidual(p, 900.0, dv),
                EnergyResidual(p, 900.0, dv, friction_sign="report", name="sigma_report"),
            ]
        )
    return c, plants, ctrls, sensors, monitors


def run(quick: bool = False, end_to_end: bool | None = None) -> Section:
    sec = Section("batch", "(e) Batches against one run after another")
    T = 1.0 if quick else 5.0
    end_to_end = (not quick) if end_to_end is None else end_to_end
    rows = []
    c, plants, ctrls, sensors, monitors = _variants(2, T)
    simulate_batch(
        plants, T, c.state, controllers=ctrls, externals=c.contacts, sensors=sensors, monitors=monitors
    )
    for N in (1, 8, 64):
        c, plants, ctrls, sensors, monitors = _variants(N, T)
        m = min(N, 8)
        seq, t_seq = [], float("inf")
        for _ in range(2 if N == 1 else 1):  # a batch of one is timed against the best of two
            t0 = time.perf_counter()
            seq = [
                ej.simulate(
                    plants[i],
                    T,
                    c.state,
                    controller=ctrls[i],
                    external=c.contacts,
                    sensors=sensors[i],
                    monitors=monitors[i],
                )
                for i in range(m)
            ]
            t_seq = min(t_seq, (time.perf_counter() - t0) / m)
        bat, t_bat = [], float("inf")
        for _ in range(2 if N == 1 else 1):
            _, plants, ctrls, sensors, monitors = _variants(N, T)  # fresh monitors
            t0 = time.perf_counter()
            bat = simulate_batch(
                plants,
                T,
                c.state,
                controllers=ctrls,
                externals=c.contacts,
                sensors=sensors,
                monitors=monitors,
            )
            t_bat = min(t_bat, time.perf_counter() - t0)
        dq = max(float(np.abs(a.q - b.q).max()) for a, b in zip(seq, bat[: len(seq)], strict=True))
        ds = max(
            float(np.abs(a.signals["sigma"] - b.signals["sigma"]).max())
            for a, b in zip(seq, bat[: len(seq)], strict=True)
        )
        ratio = t_seq * N / t_bat
        rows.append(
            [
                N,
                default_threads(N),
                f"{t_seq * N:.2f}",
                f"{t_bat:.2f}",
                f"{N * T / t_bat:.1f}",
                f"**{ratio:.2f}**",
                f"{dq:.1e} / {ds:.1e}",
            ]
        )
        sec.numbers[f"ratio_{N}"] = ratio
    sec.table(
        [
            "N",
            "ABA threads",
            "N runs one after another [s]",
            "batch [s]",
            "simulated s per wall s (batch)",
            "throughput ratio",
            "max difference q [rad] / sigma [W]",
        ],
        rows,
    )
    sec.numbers["duration"] = T
    # the floor: Pinocchio's ABA, batched for 64 variants and alone
    import pinocchio as pin

    c = ideal_case(0.01)
    model = c.plant.model
    threads = default_threads(64)
    pool = pin.ModelPool(model, threads)
    Q = np.asfortranarray(np.tile(c.state.q[:, None], (1, 64)))
    Z = np.zeros_like(Q)
    out = np.zeros_like(Q)
    data = model.createData()
    from _common import per_call

    def batched() -> None:
        for _ in range(2000):
            pin.abaInParallel(threads, pool, Q, Z, Z, out)

    def single() -> None:
        q, z = c.state.q, np.zeros(3)
        for _ in range(20000):
            pin.aba(model, data, q, z, z)

    sec.numbers["aba_64"] = per_call(batched, 2000)
    sec.numbers["aba_1"] = per_call(single, 20000)
    sec.text(
        f"Each variant simulates {T:g} s. A batch of one is the sequential simulation itself. The "
        "differences are round-off: the batch's ABA (Pinocchio's abaInParallel) uses the WORLD "
        "convention where simulate calls ABA in the LOCAL one, and its contact torques come from a "
        "batched RNEA."
    )
    if end_to_end:
        names = expand_cases(["all"])
        t0 = time.perf_counter()
        seq_runs = [run_scenario(n) for n in names]
        t_seq = time.perf_counter() - t0
        t0 = time.perf_counter()
        bat_runs = run_scenarios_batch(names)
        t_bat = time.perf_counter() - t0
        sim_seq = sum(r.result.wall_time for r in seq_runs)
        sim_bat = sum(r.result.wall_time for r in bat_runs)
        # the same batch without the momentum residuals: what they cost inside it
        quiet = [
            SCENARIOS[n].with_(
                monitor=replace(
                    SCENARIOS[n].monitor, momentum=replace(SCENARIOS[n].monitor.momentum, enabled=False)
                )
            )
            for n in names
        ]
        sim_bat_energy = sum(r.result.wall_time for r in run_scenarios_batch(quiet))
        dq = max(
            float(np.abs(a.result.q - b.result.q).max()) for a, b in zip(seq_runs, bat_runs, strict=True)
        )
        from pathlib import Path

        from elasticjoint.plotting import write_figures

        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            for n, r in zip(names, bat_runs, strict=True):
                r.result.to_csv(Path(tmp) / f"{n}.csv")
            t_csv = time.perf_counter() - t0
            t0 = time.perf_counter()
            bat_runs[0].result.to_dataframe().to_csv(
                Path(tmp) / "pandas.csv", index=False, float_format="%.10g"
            )
            t_pandas = (time.perf_counter() - t0) * len(names)
            t0 = time.perf_counter()
            write_figures(dict(zip(names, bat_runs, strict=True)), Path(tmp))
            t_fig = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "elasticjoint", "reproduce", "--case", "all", "--out", tmp, "--quiet"],
                check=True,
                cwd=ROOT,
                capture_output=True,
            )
            t_cli = time.perf_counter() - t0
        sec.numbers.update(
            cases_seq=t_seq,
            cases_batch=t_bat,
            cases_sim_seq=sim_seq,
            cases_sim_batch=sim_bat,
            cases_csv=t_csv,
            cases_csv_pandas=t_pandas,
            cases_figures=t_fig,
            cases_sim_batch_energy_only=sim_bat_energy,
            cli=t_cli,
        )
        sec.text(
            "**The 8 cases of `elasticjoint reproduce --case all`** (30 s each, with the momentum residuals):"
        )
        sec.table(
            ["", "one after another (run_scenario)", "batch (run_scenarios_batch)", "ratio"],
            [
                ["simulation loops [s]", f"{sim_seq:.2f}", f"{sim_bat:.2f}", f"{sim_seq / sim_bat:.2f}"],
                ["batch loops without the momentum residuals [s]", "", f"{sim_bat_energy:.2f}", ""],
                [
                    "set-up, simulation and post-processing [s]",
                    f"{t_seq:.2f}",
                    f"{t_bat:.2f}",
                    f"{t_seq / t_bat:.2f}",
                ],
            ],
        )
        sec.text(
            f"Largest difference of q(t) between the two: {dq:.1e} rad. The command "
            f"`elasticjoint reproduce --case all` (batch, then CSV logs, figures, summary.json) took "
            f"**{t_cli:.1f} s**; of it, writing the 8 CSV logs takes {t_csv:.1f} s (pandas would take "
            f"{t_pandas:.1f} s for the same files) and the figures {t_fig:.1f} s (measured apart)."
        )
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv, end_to_end="--cases" in sys.argv or None).print()
