"""(f) A batch of 64 scenario variants against the same runs one after another.

The variants: ``SCENARIOS["encoder-noise"].with_(sensors=SensorModel(...,
seed=i), plant_friction=dv)`` for i = 0..63, dv cycling through 0.8, 2, 5,
10 Nms/rad (the monitors' friction follows the plant's), every monitor of
the case (sigma, r, r_total). They run for a shorter duration than the
report's 30 s (5 s; 2 s with ``--quick``), with three of the report's
contacts moved inside it (B on the tool tip over 0.1-0.3 of the duration,
the ramp F over 0.4-0.6, G on link 2 over 0.7-0.9) and phases to match.

Two levels, each timed interleaved and the fastest of the repetitions kept:

* scenarios: ``run_scenarios(variants)`` (set-up, one batched simulation,
  the post-processing of every log) against ``[run_scenario(s) for s in
  variants]``;
* the engine: ``simulate_runs(specs)`` and ``simulate_batch(...)`` on the
  same 64 runs with only the energy residual sigma as monitor (plant,
  contacts, noisy sensors, controller as above) against ``simulate`` called
  once per run.

A run one after another costs the same whatever the number of runs, so the
sequential candidates run the first 8 variants (4 with ``--quick``, all
four frictions among them) and their time is scaled to 64. The profile
(``cProfile``, one run of ``run_scenarios`` on the 64 variants) splits the
batch's time per variant and control period into the engine's stages and
the post-processing; it lists the functions with the most time of their own.
A profile slows Python calls down, so its shares lean towards the stages
with many small calls.

Run: ``python benchmarks/bench_batch.py``
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin
from _common import (
    Section,
    batch_variants,
    breakdown_table,
    engine_breakdown,
    interleaved,
    per_call,
    profile,
    profile_time,
    top_table,
)

import elasticjoint as ej
from elasticjoint.experiments import prepare_run, run_scenario, run_scenarios
from elasticjoint.monitors import EnergyResidual
from elasticjoint.simulation.loop import RunSpec, simulate_batch, simulate_runs

VARIANTS = 64


def energy_only_specs(variants) -> list[RunSpec]:
    """The variants' run specs with only the energy residual sigma as monitor."""
    specs = []
    for s in variants:
        spec = prepare_run(s).spec
        sigma = next(m for m in spec.monitors if isinstance(m, EnergyResidual) and m.name == "sigma")
        specs.append(replace(spec, monitors=(sigma,)))
    return specs


def simulate_spec(spec: RunSpec) -> ej.SimulationResult:
    """``simulate`` with the arguments of ``spec``."""
    return ej.simulate(
        spec.robot,
        spec.duration,
        spec.initial_state,
        controller=spec.controller,
        tau_m=spec.tau_m,
        external=spec.external,
        sensors=spec.sensors,
        monitors=spec.monitors,
        plant_step=spec.plant_step,
        control_period=spec.control_period,
        metadata=spec.metadata,
        integrator=spec.integrator,
    )


def batch_of_specs(specs: list[RunSpec]) -> list[ej.SimulationResult]:
    """``simulate_batch`` with the per-variant lists of ``specs``."""
    first = specs[0]
    return simulate_batch(
        [s.robot for s in specs],
        first.duration,
        [s.initial_state for s in specs],
        controllers=[s.controller for s in specs],
        externals=[s.external for s in specs],
        sensors=[s.sensors for s in specs],
        monitors=[list(s.monitors) for s in specs],
        plant_step=first.plant_step,
        control_period=first.control_period,
        integrator=first.integrator,
    )


def run(quick: bool = False) -> Section:
    sec = Section("batch", "(f) A batch of 64 scenario variants against one run after another")
    T = 2.0 if quick else 5.0
    K = 4 if quick else 8
    repeat = 1 if quick else 2
    variants = batch_variants(VARIANTS, T)
    periods = int(round(T / variants[0].control_period))
    run_scenarios(variants[:2])  # warm-up: imports, caches

    # ---- scenarios: run_scenarios(list) against run_scenario one by one
    keep: dict[str, list] = {}

    def scenarios_batch() -> None:
        keep["batch"] = run_scenarios(variants)

    def scenarios_seq() -> None:
        keep["seq"] = [run_scenario(s) for s in variants[:K]]

    ts = interleaved({"batch": scenarios_batch, "seq": scenarios_seq}, repeat)
    t_sb, t_ss = ts["batch"], ts["seq"] * VARIANTS / K
    loop_b = keep["batch"][0].result.wall_time * VARIANTS
    loop_s = sum(r.result.wall_time for r in keep["seq"]) * VARIANTS / K
    dq_s = max(
        float(np.abs(a.result.q - b.result.q).max()) for a, b in zip(keep["seq"], keep["batch"], strict=False)
    )
    dr_s = max(
        float(np.abs(a.result.signals["r"] - b.result.signals["r"]).max())
        for a, b in zip(keep["seq"], keep["batch"], strict=False)
    )
    detected = sum(c.detected for r in keep["batch"] for c in r.contacts)
    keep.clear()

    # ---- the engine: simulate_runs / simulate_batch against simulate, energy residual only
    specs = energy_only_specs(variants)
    out: dict[str, list] = {}

    def engine_runs() -> None:
        out["runs"] = simulate_runs(specs)

    def engine_batch() -> None:
        out["batch"] = batch_of_specs(specs)

    def engine_seq() -> None:
        out["seq"] = [simulate_spec(s) for s in specs[:K]]

    te = interleaved({"runs": engine_runs, "batch": engine_batch, "seq": engine_seq}, repeat)
    t_er, t_eb, t_es = te["runs"], te["batch"], te["seq"] * VARIANTS / K
    dq_e = max(float(np.abs(a.q - b.q).max()) for a, b in zip(out["seq"], out["runs"], strict=False))
    ds_e = max(
        float(np.abs(a.signals["sigma"] - b.signals["sigma"]).max())
        for a, b in zip(out["seq"], out["runs"], strict=False)
    )
    out.clear()

    sim_s = VARIANTS * T
    rows = [
        [
            "`run_scenarios(variants)`: set-up, batch, post-processing",
            f"{t_sb:.2f}",
            f"{sim_s / t_sb:.1f}",
            f"{t_ss:.2f}",
            f"{sim_s / t_ss:.1f}",
            f"**{t_ss / t_sb:.2f}**",
        ],
        [
            "  of it the simulation loops (result.wall_time)",
            f"{loop_b:.2f}",
            f"{sim_s / loop_b:.1f}",
            f"{loop_s:.2f}",
            f"{sim_s / loop_s:.1f}",
            f"{loop_s / loop_b:.2f}",
        ],
        [
            "`simulate_runs(specs)`, energy residual only",
            f"{t_er:.2f}",
            f"{sim_s / t_er:.1f}",
            f"{t_es:.2f}",
            f"{sim_s / t_es:.1f}",
            f"**{t_es / t_er:.2f}**",
        ],
        [
            "`simulate_batch(...)`, energy residual only",
            f"{t_eb:.2f}",
            f"{sim_s / t_eb:.1f}",
            f"{t_es:.2f}",
            f"{sim_s / t_es:.1f}",
            f"{t_es / t_eb:.2f}",
        ],
    ]
    sec.table(
        [
            f"{VARIANTS} variants of {T:g} s",
            "batch [s]",
            "simulated s per wall s",
            f"one after another [s] ({K} runs, scaled to {VARIANTS})",
            "simulated s per wall s",
            "throughput ratio",
        ],
        rows,
    )
    sec.text(
        f"Each variant simulates {T:g} s ({periods} control periods) with three contacts; the batch "
        f"detected {detected} of the {3 * VARIANTS} contacts by sigma. Largest differences between the "
        f"batch and the runs one after another: q {max(dq_s, dq_e):.1e} rad, r {dr_s:.1e} Nm, "
        f"sigma {ds_e:.1e} W (round-off: the batch's parallel ABA works in another frame convention "
        "than the single ABA)."
    )

    # ---- where a batch's time goes: a profile of run_scenarios on the 64 variants
    stats, wall = profile(lambda: run_scenarios(variants))
    br = engine_breakdown(stats)
    sec.text(
        f"**Where the batch's time goes** (cProfile of one `run_scenarios` call on the {VARIANTS} variants: "
        f"{wall:.1f} s profiled against {t_sb:.1f} s unprofiled):"
    )
    breakdown_table(sec, br, wall, VARIANTS, periods)
    sec.text("**The functions with the most time of their own** in that profile:")
    top_table(sec, stats, 10)
    stage = dict(br)

    # ---- the floor: Pinocchio's ABA, batched for 64 variants and alone
    model = specs[0].robot.model
    pool = pin.ModelPool(model, 1)
    q0 = specs[0].initial_state.q
    Q = np.asfortranarray(np.tile(q0[:, None], (1, VARIANTS)))
    Z = np.zeros_like(Q)
    acc = np.zeros_like(Q)
    data = model.createData()

    def batched() -> None:
        for _ in range(2000):
            pin.abaInParallel(1, pool, Q, Z, Z, acc)

    def single() -> None:
        z = np.zeros(model.nv)
        for _ in range(20000):
            pin.aba(model, data, q0, z, z)

    aba_64, aba_1 = per_call(batched, 2000), per_call(single, 20000)
    sec.text(
        f"Pinocchio's ABA alone: {aba_64 * 1e6:.1f} us for {VARIANTS} variants in one `abaInParallel` call "
        f"(one thread, {aba_64 / VARIANTS * 1e6:.2f} us each), {aba_1 * 1e6:.2f} us for one `pin.aba` call; "
        f"the engine's batch makes 10 such calls per control period."
    )
    sec.numbers.update(
        duration=T,
        sequential_sample=K,
        scenarios_batch=t_sb,
        scenarios_seq=t_ss,
        ratio_scenarios=t_ss / t_sb,
        engine_runs=t_er,
        engine_batch=t_eb,
        engine_seq=t_es,
        ratio_engine=t_es / t_er,
        ratio_engine_batch=t_es / t_eb,
        throughput_engine=sim_s / t_er,
        throughput_scenarios=sim_s / t_sb,
        aba_64=aba_64,
        aba_1=aba_1,
        profiled=wall,
        profile_post=stage["post-processing (finish_run)"],
        profile_locate=stage["    of it: contact location (identification.locate_contact)"],
        profile_loop=profile_time(stats, "simulation.py:_simulate_lockstep"),
        contacts_per_variant=len(variants[0].contacts),
    )
    return sec


if __name__ == "__main__":
    t0 = time.perf_counter()
    run(quick="--quick" in sys.argv).print()
    print(f"\n[{time.perf_counter() - t0:.0f} s]")
