"""Run every benchmark, print the results, and optionally write them as docs/BENCHMARKS.md.

    python benchmarks/run_all.py                              # print
    python benchmarks/run_all.py --write docs/BENCHMARKS.md   # print and write the document
    python benchmarks/run_all.py --quick                      # short runs, to check the scripts

Every number in the document comes from this run (the figure too:
work_precision.png, written beside the document); nothing in it is typed
by hand. The sections: (a) bench_monitors, (b) bench_ideal, (c)
bench_mujoco, (d) bench_work_precision, (e) bench_reproduce, (f)
bench_batch, (g) bench_rollout; the MuJoCo peers are in mujoco_peer.py.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import bench_batch
import bench_ideal
import bench_monitors
import bench_mujoco
import bench_reproduce
import bench_rollout
import bench_work_precision
from _common import Section, load_average, machine

#: The sections in the order they run and appear: key (module bench_KEY), runner.
ORDER = ("monitors", "ideal", "mujoco", "work_precision", "reproduce", "batch", "rollout")


def _verdict(met: bool | None) -> str:
    return "n/a" if met is None else ("**met**" if met else "**not met**")


def _targets(s: dict[str, Section]) -> list[list[str]]:
    """The engine's targets: wanted, measured, met or not."""
    a, c, e, f, g = (s[k].numbers for k in ("monitors", "mujoco", "reproduce", "batch", "rollout"))
    rows: list[list[str]] = []

    def row(name: str, target: str, value: str, met: bool | None) -> None:
        rows.append([name, target, value, _verdict(met)])

    if "ratio_scenario" in c:
        row(
            "`run_scenario(SCENARIOS['ideal'])` (everything it does) / MuJoCo used well "
            "(mj_step(nstep=10), the same controller and EnergyResidual updated in Python at 1 kHz)",
            "<= 0.75",
            f"{c['ratio_scenario']:.2f} ({c['scenario_total']:.2f} s / {c['mujoco_energy']:.2f} s, "
            f"{c['duration']:g} s simulated)",
            c["ratio_scenario"] <= 0.75,
        )
    if "ratio" in e:
        row(
            "`elasticjoint reproduce` of the report's 8 cases (logs, figures, summary) / 8 MuJoCo loops "
            "(plant, contacts, noise, controller, energy residuals)",
            "<= 1.0 (about 15 s)",
            f"{e['ratio']:.2f} ({e['reproduce']:.1f} s / {e['mujoco_8']:.1f} s)",
            e["ratio"] <= 1.0,
        )
    row(
        f"64 scenario variants ({f['duration']:g} s each, all monitors, post-processing): "
        "`run_scenarios(list)` against `[run_scenario(s) for s in list]`, throughput",
        ">= 6x",
        f"{f['ratio_scenarios']:.2f}x",
        f["ratio_scenarios"] >= 6,
    )
    row(
        "the same 64 runs with only the energy residual: `simulate_runs` against 64 `simulate` calls, throughput",
        ">= 10x",
        f"{f['ratio_engine']:.2f}x",
        f["ratio_engine"] >= 10,
    )
    row(
        "same, `simulate_batch` with per-variant lists",
        ">= 10x",
        f"{f['ratio_engine_batch']:.2f}x",
        f["ratio_engine_batch"] >= 10,
    )
    if "ratio" in g:
        row(
            "the 64 variants: project (`simulate_runs`, contacts, noise, energy residual) / MuJoCo's "
            "`rollout` (2 threads, PD law in numpy, no contacts or monitor), simulated s per wall s",
            ">= 2x",
            f"{g['ratio']:.2f}x ({g['throughput_project']:.0f} / {g['throughput_mujoco']:.0f})",
            g["ratio"] >= 2,
        )
    for key, name, wanted in (
        ("energy_update_elbow3r", "EnergyResidual.update on the 3R, one call", 6.1e-6),
        ("momentum_link_update_elbow3r", "MomentumResidual.update (link) on the 3R, one call", 8.2e-6),
        ("momentum_total_update_elbow3r", "MomentumResidual.update (total) on the 3R, one call", 8.5e-6),
    ):
        row(name, f"<= {wanted * 1e6:.1f} us", f"{a[key] * 1e6:.2f} us", a[key] <= wanted)
    return rows


def _earlier(s: dict[str, Section]) -> list[list[str]]:
    """The targets of the earlier benchmark runs, still measured."""
    a, b, c, d = (s[k].numbers for k in ("monitors", "ideal", "mujoco", "work_precision"))
    rows: list[list[str]] = []

    def row(name: str, target: str, value: str, met: bool | None) -> None:
        rows.append([name, target, value, _verdict(met)])

    full = b["duration"] == 30.0
    row(
        "ideal case, simulate (plant 10 kHz, controller and energy residual 1 kHz)",
        "<= 1.5 s",
        f"{b['ideal_wall']:.2f} s",
        b["ideal_wall"] <= 1.5 if full else None,
    )
    row(
        "ideal case, run_scenario('ideal') loop (with the momentum residuals)",
        "<= 1.5 s",
        f"{b['scenario_loop']:.2f} s",
        b["scenario_loop"] <= 1.5 if full else None,
    )
    row(
        "energy residual update on the 3R",
        "<= 10 us",
        f"{a['energy_update_elbow3r'] * 1e6:.2f} us",
        a["energy_update_elbow3r"] <= 10e-6,
    )
    row(
        "monitor overhead ratio, energy residual, one update call (3R / Panda)",
        "<= 2",
        f"{a['energy_overhead_elbow3r']:.2f} / {a['energy_overhead_panda']:.2f}",
        max(a["energy_overhead_elbow3r"], a["energy_overhead_panda"]) <= 2,
    )
    row(
        "monitor overhead ratio, EnergyResidual.stack of 64 (3R / Panda)",
        "<= 2",
        f"{a['batch_energy_overhead_elbow3r']:.2f} / {a['batch_energy_overhead_panda']:.2f}",
        max(a["batch_energy_overhead_elbow3r"], a["batch_energy_overhead_panda"]) <= 2,
    )
    if "ratio_same_scheme" in c:
        row(
            "project / MuJoCo used well, same scheme and step (Euler, 0.1 ms), no monitor",
            "(reported)",
            f"{c['ratio_same_scheme']:.2f}",
            None,
        )
        row(
            "project / MuJoCo used well at equal or better accuracy (Verlet 1 ms against Euler 0.1 ms)",
            "<= 0.5",
            f"{c['ratio_verlet']:.2f}",
            c["ratio_verlet"] <= 0.5,
        )
    if "ratio_equal_accuracy_used_well" in d:
        row(
            "same, from the work-precision runs (first seconds)",
            "<= 0.5",
            f"{d['ratio_equal_accuracy_used_well']:.2f}",
            d["ratio_equal_accuracy_used_well"] <= 0.5,
        )
    return rows


def _explanations(s: dict[str, Section]) -> list[str]:
    """Where the time goes, for each target not met: sentences made of the measured numbers."""
    a, c, e, f, g = (s[k].numbers for k in ("monitors", "mujoco", "reproduce", "batch", "rollout"))
    out = []
    if "ratio_scenario" in c and c["ratio_scenario"] > 0.75:
        out.append(
            f"* *`run_scenario('ideal')` against MuJoCo with the energy residual.* It takes "
            f"{c['scenario_total']:.2f} s: its loop {c['scenario_loop']:.2f} s (sigma, r and r_total; "
            f"{c['ratio_scenario_loop']:.2f} of MuJoCo's {c['mujoco_energy']:.2f} s alone), set-up and "
            f"post-processing {c['scenario_total'] - c['scenario_loop']:.2f} s. The project's loop with the "
            f"energy residual only takes {c['project_energy']:.2f} s "
            f"({c['project_energy'] / c['mujoco_energy']:.2f} of MuJoCo's); a ratio of 0.75 leaves "
            f"{0.75 * c['mujoco_energy']:.2f} s for all of it. Benchmark (c)."
        )
    if "ratio" in e and e["ratio"] > 1.0:
        out.append(
            f"* *`reproduce` of the report's 8 cases against 8 MuJoCo loops.* {e['reproduce']:.1f} s (in "
            f"one process per core) against {e['mujoco_8']:.1f} s. In one process ({e['reproduce_one_process']:.1f} s) "
            f"the simulation of the 8 cases as one batch takes {e['simulation']:.1f} s "
            f"({e['simulation'] / e['mujoco_8']:.2f} of MuJoCo's loops), the post-processing "
            f"{e['post']:.1f} s, the logs {e['logs']:.1f} s, the figures {e['figures']:.1f} s, the set-up "
            f"{e['setup']:.1f} s: beside MuJoCo's bare loops, everything else is the work the target asks on top. "
            "Benchmark (e)."
        )
    if f["ratio_scenarios"] < 6:
        out.append(
            f"* *64 scenario variants, `run_scenarios` at 6x.* Measured {f['ratio_scenarios']:.2f}x. In the "
            f"profile of the batch ({f['profiled']:.1f} s), `finish_run`, which runs variant by variant, "
            f"takes {f['profile_post']:.1f} s ({f['profile_post'] / f['profiled']:.0%}), of which the "
            f"contact location of the momentum summary (`locate_contact`) {f['profile_locate']:.1f} s "
            f"({f['profile_locate'] / 64 * 1e3:.0f} ms per variant, "
            f"{f['profile_locate'] / (64 * f['contacts_per_variant']) * 1e3:.0f} ms per contact); the batched "
            f"simulation takes {f['profile_loop']:.1f} s. Benchmark (f)."
        )
    if min(f["ratio_engine"], f["ratio_engine_batch"]) < 10:
        per_step = f["engine_seq"] / 64 / (f["duration"] / 1e-4)
        out.append(
            f"* *`simulate_runs` of 64 at 10x.* Measured {f['ratio_engine']:.2f}x "
            f"(`simulate_batch` {f['ratio_engine_batch']:.2f}x). One `simulate` run costs "
            f"{per_step * 1e6:.2f} us per plant step, everything included; Pinocchio's parallel ABA alone "
            f"costs {f['aba_64'] / 64 * 1e6:.2f} us per variant and plant step (one `pin.aba` call "
            f"{f['aba_1'] * 1e6:.2f} us), so with everything else free the ratio could not pass about "
            f"{per_step / (f['aba_64'] / 64):.0f}. Benchmark (f) splits the rest by stage."
        )
    if "ratio" in g and g["ratio"] < 2:
        out.append(
            f"* *The batch against MuJoCo's rollout at 2x.* Measured {g['ratio']:.2f}x; without contacts, "
            f"noise and monitor (MuJoCo's side's work) {g['ratio_bare']:.2f}x. Benchmark (g)."
        )
    slow = [
        (k, name, wanted)
        for k, name, wanted in (
            ("energy_update_elbow3r", "energy residual", 6.1e-6),
            ("momentum_link_update_elbow3r", "momentum residual (link)", 8.2e-6),
            ("momentum_total_update_elbow3r", "momentum residual (total)", 8.5e-6),
        )
        if a[k] > wanted
    ]
    if slow:
        out.append(
            "* *One update call on the 3R.* "
            + "; ".join(
                f"{name}: {a[k] * 1e6:.2f} us against {wanted * 1e6:.1f} us" for k, name, wanted in slow
            )
            + f". Of an energy update the two Pinocchio calls take {a['energy_bare_elbow3r'] * 1e6:.2f} us, "
            f"the sample check {a['piece_check'] * 1e6:.2f} us, each numpy operation on n-vectors about "
            f"{a['piece_op'] * 1e6:.2f} us. Benchmark (a)."
        )
    if out:
        out.insert(0, "**Where the time goes, for the targets not met.**")
        out.insert(1, "")
    return out


def _paragraphs(doc: str) -> list[str]:
    """A script's docstring after its first line, as markdown: paragraphs on one line, bullets kept."""
    out = []
    for p in doc.strip().split("\n\n")[1:]:
        if p.strip().startswith("Run:"):
            continue
        items: list[str] = []
        for line in p.splitlines():
            line = line.strip()
            if line.startswith("* ") or not items:
                items.append(line)
            else:
                items[-1] += " " + line
        out.append("\n".join(items))
        out.append("")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, metavar="PATH", help="write the markdown document there")
    parser.add_argument(
        "--quick", action="store_true", help="short runs (checks the scripts; numbers not meaningful)"
    )
    args = parser.parse_args()
    started = time.perf_counter()
    info = machine()
    path = None
    if args.write:
        path = args.write if args.write.is_absolute() else Path.cwd() / args.write
        path.parent.mkdir(parents=True, exist_ok=True)
    scratch = tempfile.TemporaryDirectory()
    png = str((path.parent if path else Path(scratch.name)) / "work_precision.png")
    sections: dict[str, Section] = {}
    runners = {
        "monitors": lambda: bench_monitors.run(args.quick),
        "ideal": lambda: bench_ideal.run(
            args.quick, sections["monitors"].numbers.get("energy_update_elbow3r")
        ),
        "mujoco": lambda: bench_mujoco.run(args.quick),
        "work_precision": lambda: bench_work_precision.run(args.quick, png=png),
        "reproduce": lambda: bench_reproduce.run(args.quick),
        "batch": lambda: bench_batch.run(args.quick),
        "rollout": lambda: bench_rollout.run(args.quick),
    }
    for key in ORDER:
        t0 = time.perf_counter()
        sections[key] = runners[key]()
        sections[key].print()
        print(f"\n[{key}: {time.perf_counter() - t0:.0f} s]")
    total = time.perf_counter() - started
    lines = [
        "# Benchmarks",
        "",
        "Generated by `python benchmarks/run_all.py --write docs/BENCHMARKS.md` "
        f"({'quick runs, not representative' if args.quick else 'full runs'}; the whole run took {total:.0f} s). "
        "Do not edit by hand: rerun the command.",
        "",
        "```bash",
        'pip install -e ".[bench]"                                  # MuJoCo, pyinstrument',
        "python benchmarks/run_all.py --write docs/BENCHMARKS.md    # everything, writes this file and docs/work_precision.png",
        "python benchmarks/bench_ideal.py                           # one benchmark; --quick for short runs",
        "```",
        "",
        "Each script compares its candidates in the same run, interleaved, and keeps the fastest of a "
        "few repetitions of each: the numbers are meant as ratios on a shared machine.",
        "",
        "Machine: "
        + ", ".join(f"{k} {v}" for k, v in info.items())
        + f", load average at the end {load_average()}.",
        "",
        "## Targets",
        "",
    ]
    head = Section("targets", "Targets")
    head.table(["target", "wanted", "measured", ""], _targets(sections))
    lines += head.lines
    lines += _explanations(sections)
    lines.append("")
    earlier = Section("earlier", "Earlier targets, still measured")
    earlier.table(["target", "wanted", "measured", ""], _earlier(sections))
    lines += ["**Earlier targets, still measured.**", ""] + earlier.lines
    for key in ORDER:
        sec = sections[key]
        lines += [f"## {sec.title}", ""]
        lines += _paragraphs(getattr(globals()[f"bench_{key}"], "__doc__", "") or "")
        lines += sec.lines
    text = "\n".join(lines).rstrip() + "\n"
    print("\n## Targets\n")
    print("\n".join(head.lines))
    print("\n".join(_explanations(sections)))
    print("\n## Earlier targets, still measured\n")
    print("\n".join(earlier.lines))
    if path is not None:
        path.write_text(text)
        print(f"wrote {path} and {png}")
    scratch.cleanup()


if __name__ == "__main__":
    main()
