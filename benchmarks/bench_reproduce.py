"""(e) ``elasticjoint reproduce --case all`` against eight MuJoCo loops of the same cases.

The command's work, run in-process through ``elasticjoint.reproduction.reproduce``:
the 8 cases of the report (30 s each: ideal, encoder noise, torque noise,
no friction model, the four friction sweeps), each with sigma and its
variants, the momentum residuals r and r_total, the post-processing of the
logs, a CSV and a Parquet log per case, the figures and summary.json. The
peer is the wall time of eight MuJoCo loops used well (``mj_step(nstep=10)``
per control period, ``mujoco_peer.py``), one per case, each with the case's
plant (its viscous motor friction as the rotor joints' damping), its
contacts (wrenches held over the control period), its sensor noise (drawn
by the project's ``SensorReader`` from MuJoCo's state), the case's own
controller object and its energy residuals (sigma and the case's sigma
variants, the objects ``prepare_run`` builds) updated in Python at 1 kHz.
MuJoCo's loops write no logs and no figures and run no momentum residual.
The two candidates run interleaved, the fastest of the repetitions kept.

The breakdown times the pieces of the same ``reproduce`` call (the
inclusive time spent inside each function while it runs): set-up
(``prepare_run``), simulation (``simulate_runs``), post-processing
(``finish_run``, with its parts), the logs (``to_csv``, ``to_parquet``), the
figures and the summaries. The full run also times the command itself as a
subprocess (interpreter start and imports included).

Run: ``python benchmarks/bench_reproduce.py`` (needs the ``bench`` extra).
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, Section, Stopwatch

from elasticjoint.experiments import ScenarioRun, expand_cases, prepare_run
from elasticjoint.monitors import EnergyResidual
from elasticjoint.simulation.result import SimulationResult


def _pieces() -> dict[str, tuple[object, str]]:
    """The pieces of ``reproduce`` timed apart: label -> (owner, function); indented labels are parts."""
    run = importlib.import_module("elasticjoint.experiments.run")
    plotting = importlib.import_module("elasticjoint.plotting")
    return {
        "set-up (prepare_run: plant, trajectory, controller, monitors)": (run, "prepare_run"),
        "simulation (simulate_runs: the 8 loops, every monitor)": (run, "simulate_runs"),
        "post-processing (finish_run)": (run, "finish_run"),
        "  log columns (add_log_columns)": (run, "add_log_columns"),
        "  momentum columns (add_momentum_columns)": (run, "add_momentum_columns"),
        "  momentum summary (summarize_momentum)": (run, "summarize_momentum"),
        "  contact summaries (summarize_contacts)": (run, "summarize_contacts"),
        "  phase summaries (summarize_phases)": (run, "summarize_phases"),
        "  variant summaries (summarize_signal)": (run, "summarize_signal"),
        "  events (find_events)": (run, "find_events"),
        "logs: CSV (to_csv)": (SimulationResult, "to_csv"),
        "logs: Parquet (to_parquet)": (SimulationResult, "to_parquet"),
        "figures (write_figures)": (plotting, "write_figures"),
        "figures (write_momentum_figure)": (plotting, "write_momentum_figure"),
        "summaries (ScenarioRun.summary)": (ScenarioRun, "summary"),
    }


def _mujoco_loops(names: list[str]):
    """Per case: a function running its MuJoCo loop and returning the loop's wall time."""
    from mujoco_peer import MuJoCoElastic

    loops = []
    for name in names:
        p = prepare_run(name)
        monitors = [m for m in p.monitors if isinstance(m, EnergyResidual)]
        mj = MuJoCoElastic(p.plant, p.scenario.plant_step, "euler")
        s = p.scenario

        def loop(mj=mj, p=p, s=s, monitors=monitors) -> float:
            _, _, wall = mj.run(
                s.duration,
                p.spec.initial_state,
                p.spec.controller,
                s.contacts,
                control_period=s.control_period,
                monitors=monitors,
                sensors=p.spec.sensors,
            )
            return wall

        loops.append((name, [m.name for m in monitors], loop))
    return loops


def run(quick: bool = False, subprocess_run: bool | None = None) -> Section:
    sec = Section("reproduce", "(e) `elasticjoint reproduce --case all` against eight MuJoCo loops")
    try:
        import mujoco_peer  # noqa: F401
    except ImportError as exc:
        sec.text(f"MuJoCo is not installed ({exc}): `pip install -e '.[bench]'`.")
        return sec
    from elasticjoint.reproduction import reproduce

    repeat = 1 if quick else 2
    subprocess_run = (not quick) if subprocess_run is None else subprocess_run
    # the report's eight cases (the two of its own noise model, added since, are left out of the ratio)
    names = expand_cases(["ideal", "encoder-noise", "torque-noise", "no-friction-model", "friction-sweep"])
    loops = _mujoco_loops(names)
    best = {"reproduce": float("inf"), "mujoco": float("inf")}
    per_case: dict[str, float] = {}
    breakdown: dict[str, float] = {}
    # the breakdown: the pieces of one call in this process (reproduce(jobs=1)); the timed calls use the
    # default of one process per core, whose pieces the watch in this process cannot see
    with tempfile.TemporaryDirectory() as tmp:
        watch = Stopwatch(_pieces())
        with watch:
            t0 = time.perf_counter()
            reproduce(names, Path(tmp), progress=False, jobs=1)
            one_process = time.perf_counter() - t0
        breakdown = dict(watch.seconds)
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            reproduce(names, Path(tmp), progress=False)
            wall = time.perf_counter() - t0
            files = sorted(p.name for p in Path(tmp).iterdir())
        best["reproduce"] = min(best["reproduce"], wall)
        walls = {}
        for name, _, loop in loops:
            walls[name] = loop()
        total = sum(walls.values())
        if total < best["mujoco"]:
            best["mujoco"], per_case = total, walls
    t_rep, t_mj = best["reproduce"], best["mujoco"]
    ratio = t_rep / t_mj
    t_cli = None
    if subprocess_run:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "elasticjoint", "reproduce", *(a for n in names for a in ("--case", n)),
                 "--out", tmp, "--quiet"],
                check=True,
                cwd=ROOT,
                capture_output=True,
            )
            t_cli = time.perf_counter() - t0
    rows = [
        [
            "`reproduce(['all'], out)` in-process: 8 cases, logs, figures, summary",
            f"{t_rep:.2f}",
            f"**{ratio:.2f}**",
        ],
        [
            "8 MuJoCo loops used well (plant, contacts, noise, controller, energy residuals)",
            f"{t_mj:.2f}",
            "1.00",
        ],
    ]
    if t_cli is not None:
        rows.append(
            ["`elasticjoint reproduce --case all` as a command (once)", f"{t_cli:.2f}", f"{t_cli / t_mj:.2f}"]
        )
    sec.table(["", "wall [s]", "wall / 8 MuJoCo loops"], rows)
    sec.text("**MuJoCo's loops, per case** (each with the case's energy residuals):")
    sec.table(
        ["case", "energy residuals in the loop", "MuJoCo loop [s]"],
        [[name, ", ".join(mons), f"{per_case[name]:.2f}"] for name, mons, _ in loops],
    )
    top = [k for k in breakdown if not k.startswith("  ")]
    accounted = sum(breakdown[k] for k in top)
    rows = [
        [k.strip() if not k.startswith("  ") else "&nbsp;&nbsp;" + k.strip(), f"{v:.2f}", f"{v / one_process:.0%}"]
        for k, v in breakdown.items()
    ]
    rows.append(
        [
            "the rest (summary.json, directory, the calls' own overhead)",
            f"{one_process - accounted:.2f}",
            f"{(one_process - accounted) / one_process:.0%}",
        ]
    )
    sec.text(
        f"**Where `reproduce` spends its time**, timed piece by piece in one process (`jobs=1`: "
        f"{one_process:.1f} s, against {t_rep:.1f} s in its default of one process per core, whose pieces "
        "run in processes of their own):"
    )
    sec.table(["piece", "wall [s]", "share"], rows)
    sec.text(
        f"It wrote {sum(f.endswith('.csv') for f in files)} CSV and "
        f"{sum(f.endswith('.parquet') for f in files)} Parquet logs, {sum(f.endswith('.png') for f in files)} "
        f"figures and {', '.join(f for f in files if f.endswith('.json'))}."
    )
    sim = breakdown["simulation (simulate_runs: the 8 loops, every monitor)"]
    post = breakdown["post-processing (finish_run)"]
    logs = breakdown["logs: CSV (to_csv)"] + breakdown["logs: Parquet (to_parquet)"]
    figs = breakdown["figures (write_figures)"] + breakdown["figures (write_momentum_figure)"]
    sec.numbers.update(
        reproduce=t_rep,
        reproduce_one_process=one_process,
        mujoco_8=t_mj,
        ratio=ratio,
        simulation=sim,
        setup=breakdown["set-up (prepare_run: plant, trajectory, controller, monitors)"],
        post=post,
        logs=logs,
        figures=figs,
        summaries=breakdown["summaries (ScenarioRun.summary)"],
    )
    if t_cli is not None:
        sec.numbers["cli"] = t_cli
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv, subprocess_run="--command" in sys.argv or None).print()
