"""Run every benchmark, print the results, and optionally write them as docs/BENCHMARKS.md.

    python benchmarks/run_all.py                              # print
    python benchmarks/run_all.py --write docs/BENCHMARKS.md   # print and write the document
    python benchmarks/run_all.py --quick                      # short runs, to check the scripts

Every number in the document comes from this run (the figure too:
docs/work_precision.png); nothing in it is typed by hand.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import bench_batch
import bench_ideal
import bench_monitors
import bench_mujoco
import bench_work_precision
from _common import Section, machine


def _targets(s: dict[str, Section]) -> list[list[str]]:
    a, b, c, d, e = (s[k].numbers for k in ("monitors", "ideal", "mujoco", "work_precision", "batch"))
    rows = []

    def row(name: str, target: str, value: str, met: bool | None) -> None:
        rows.append([name, target, value, "n/a" if met is None else ("**met**" if met else "**not met**")])

    full = b["duration"] == 30.0
    row(
        "ideal case, simulate (plant 10 kHz, controller and energy residual 1 kHz)",
        "<= 3 s",
        f"{b['ideal_wall']:.2f} s",
        b["ideal_wall"] <= 3.0 if full else None,
    )
    row(
        "ideal case, simulate",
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
        "monitor overhead ratio, energy residual in a batch of 64 (3R / Panda)",
        "<= 2",
        f"{a['batch_energy_overhead_elbow3r']:.2f} / {a['batch_energy_overhead_panda']:.2f}",
        max(a["batch_energy_overhead_elbow3r"], a["batch_energy_overhead_panda"]) <= 2,
    )
    if "ratio_same_scheme" in c:
        row(
            "project / MuJoCo used well, same scheme and step (Euler, 0.1 ms)",
            "(reported)",
            f"{c['ratio_same_scheme']:.2f}",
            None,
        )
        row(
            "project / MuJoCo used well at equal or better accuracy (Verlet 1 ms against Euler 0.1 ms), full run",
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
    row(
        "batch of 64 against 64 sequential runs, throughput",
        ">= 10x",
        f"{e['ratio_64']:.2f}x",
        e["ratio_64"] >= 10,
    )
    if "cli" in e:
        row("`elasticjoint reproduce --case all`", "<= 15 s", f"{e['cli']:.1f} s", e["cli"] <= 15)
    return rows


def _explanations(s: dict[str, Section]) -> list[str]:
    a, b, e = (s[k].numbers for k in ("monitors", "ideal", "batch"))
    bare = a["energy_update_elbow3r"] / a["energy_overhead_elbow3r"]
    per_step = b["ideal_wall"] / (b["duration"] / 1e-4)
    out = [
        "**Where the time goes, for the targets not met.**",
        "",
        "* *Monitor overhead, one update call.* The bare Pinocchio calls of the energy residual "
        f"cost {bare * 1e6:.2f} us on the 3R; a call of `update` adds the check that the sample is well "
        "formed (six arrays of shape (n,), finite), eight numpy operations on n-vectors at about "
        "0.3 us each and the Python call itself. Its numbers are those of the first "
        "implementation bit for bit (the same operations in the same order), which rules out "
        f"fusing the quadratic forms; a ratio of 2 would leave {bare * 1e6:.1f} us for all of it. "
        "Vectorised over the variants of a batch the same work is shared and the ratio is met.",
        f"* *Batch of 64 at 10x.* The floor is Pinocchio's parallel ABA: {e['aba_64'] * 1e6:.0f} us for "
        f"64 variants ({e['aba_64'] / 64 * 1e6:.2f} us each; one `pin.aba` call costs {e['aba_1'] * 1e6:.2f} us), "
        f"against {per_step * 1e6:.1f} us per plant step for a whole sequential run of the ideal case "
        "(the step, the contacts, and the per-period work spread over its 10 steps). With everything "
        f"else free the ratio could not pass about {per_step / (e['aba_64'] / 64):.0f}. The rest goes to "
        "the contact torques (one batched RNEA per acting contact, as costly as the ABA on the 3R), "
        "the per-variant step matrices (the frictions differ: a stack of matrix-vector products), "
        "the kinetic and potential energies of every variant for the monitors and the log (the "
        "potential energy is not batched in Pinocchio) and the sensors' noise. "
        f"Measured: {e['ratio_64']:.1f}x.",
    ]
    if "cli" in e:
        momentum = e["cases_sim_batch"] - e["cases_sim_batch_energy_only"]
        out.append(
            f"* *`reproduce --case all` in 15 s.* It took {e['cli']:.1f} s. The batch runs the 8 cases' "
            f"loops in {e['cases_sim_batch']:.1f} s, of which {momentum:.1f} s are the momentum residuals r and "
            "r_total that every scenario now logs: the batch calls them variant by variant, as a run "
            "one after another does (they are not vectorised here; without them the 8 loops take "
            f"{e['cases_sim_batch_energy_only']:.1f} s). `run_scenario`'s set-up and post-processing "
            f"add {e['cases_batch'] - e['cases_sim_batch']:.1f} s (tool-tip and contact columns, the momentum "
            f"summary: not part of this work), the 8 CSV logs {e['cases_csv']:.1f} s (72 columns x 30001 rows, "
            f"the bytes pandas wrote, which takes {e['cases_csv_pandas']:.1f} s) and the figures "
            f"{e['cases_figures']:.1f} s: together more than 15 s before any simulation."
        )
    if b["duration"] == 30.0 and b["scenario_loop"] > 1.5:
        m = a.get("momentum_link_update_elbow3r")
        out.append(
            f"* *`run_scenario('ideal')` loop in 1.5 s.* The report's ideal case (energy residual) takes "
            f"{b['ideal_wall']:.2f} s; the scenario now also logs two momentum residuals, which bring its "
            f"loop to {b['scenario_loop']:.2f} s"
            + (f" (their `update` costs about {m * 1e6:.0f} us each, table (a))." if m else ".")
        )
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
    sections: dict[str, Section] = {}
    order = [
        ("monitors", lambda: bench_monitors.run(args.quick)),
        (
            "ideal",
            lambda: bench_ideal.run(args.quick, sections["monitors"].numbers.get("energy_update_elbow3r")),
        ),
        ("mujoco", lambda: bench_mujoco.run(args.quick)),
        ("work_precision", lambda: bench_work_precision.run(args.quick)),
        ("batch", lambda: bench_batch.run(args.quick)),
    ]
    for key, fn in order:
        t0 = time.perf_counter()
        sections[key] = fn()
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
        "Machine: " + ", ".join(f"{k} {v}" for k, v in info.items()) + ".",
        "",
        "## Targets",
        "",
    ]
    head = Section("targets", "Targets")
    head.table(["target", "wanted", "measured", ""], _targets(sections))
    lines += head.lines
    lines += _explanations(sections)
    lines.append("")
    for key, _ in order:
        sec = sections[key]
        lines += [f"## {sec.title}", ""]
        doc = getattr(globals()[f"bench_{key}"], "__doc__", "") or ""
        body = doc.strip().split("\n\n")[1:]
        lines += [" ".join(p.split()) for p in body if not p.strip().startswith("Run:")] + [""]
        lines += sec.lines
    text = "\n".join(lines).rstrip() + "\n"
    print("\n".join(head.lines))
    if args.write:
        path = args.write if args.write.is_absolute() else Path.cwd() / args.write
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
