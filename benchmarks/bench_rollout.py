"""(g) The 64 variants against MuJoCo's own batch runner, ``mujoco.rollout``.

MuJoCo's side: the 64 variants of benchmark (f) (the encoder-noise case,
plant friction cycling through 0.8, 2, 5, 10 Nms/rad, 5 s each: 5000
control periods, 2 s with ``--quick``; the report's 30 s would take 30000
``rollout`` calls) in MuJoCo's elastic model of the 3R
(``mujoco_peer.py``), stepped by ``Rollout.rollout`` with a
pool of 2 threads (2 ``MjData``, one chunk of variants per thread, input
checks off, the output array allocated once): one call per control period
of ``nstep=10`` physics steps of 0.1 ms (semi-implicit Euler), every
variant's state in and out, and between calls the PD law of eq. 22
evaluated in numpy on the 64 states at once (the tables of the project's
controllers), its torques held over the period. MuJoCo's side has no
contacts, no sensor noise and no monitor.

The project's side: ``simulate_runs`` on the same 64 variants as in (f),
with their contacts, noisy sensors and the energy residual sigma, the
engine's default of one thread, the whole ``simulate_runs`` call timed (its
set-up and results included; MuJoCo's side is timed from its first
``rollout`` call to its last). A second project row runs what MuJoCo's
side runs (no contacts, ideal sensors, no monitor); its q(t) is compared
with MuJoCo's. Throughput: simulated seconds (all variants) per wall
second. The candidates run interleaved, the fastest of the repetitions kept.

Run: ``python benchmarks/bench_rollout.py`` (needs the ``bench`` extra).
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
from _common import Section, batch_variants, interleaved
from bench_batch import VARIANTS, energy_only_specs

from elasticjoint.simulation.loop import simulate_runs


def run(quick: bool = False) -> Section:
    sec = Section("rollout", "(g) The 64 variants against MuJoCo's batch runner (mujoco.rollout)")
    try:
        from mujoco_peer import MuJoCoRollout
    except ImportError as exc:
        sec.text(f"MuJoCo is not installed ({exc}): `pip install -e '.[bench]'`.")
        return sec
    T = 2.0 if quick else 5.0
    repeat = 2 if quick else 3
    specs = energy_only_specs(batch_variants(VARIANTS, T))
    bare = [replace(s, external=None, sensors=None, monitors=()) for s in specs]
    peer = MuJoCoRollout([s.robot for s in specs], specs[0].plant_step, nthread=2)
    states = [s.initial_state for s in specs]
    controllers = [s.controller for s in specs]
    out: dict[str, np.ndarray] = {}

    def mujoco() -> float:
        q, wall = peer.run(T, states, controllers, specs[0].control_period)
        out["mujoco"] = q
        return wall

    def project() -> None:  # timed whole: the engine's set-up and the results included
        simulate_runs(specs)

    def project_bare() -> None:
        res = simulate_runs(bare)
        out["bare"] = np.stack([r.q for r in res], axis=1)

    names = {
        "mj": "MuJoCo: Rollout.rollout(nstep=10), 2 threads, PD law in numpy between calls",
        "p": "project: simulate_runs, contacts, noisy sensors, energy residual (1 thread)",
        "pb": "project: simulate_runs, as MuJoCo's side (no contacts, no noise, no monitor)",
    }
    mujoco()  # warm-up: the pool, the models
    times = interleaved({names["mj"]: mujoco, names["p"]: project, names["pb"]: project_bare}, repeat)
    sim_s = VARIANTS * T
    t_mj = times[names["mj"]]
    sec.table(
        [
            f"{VARIANTS} variants of {T:g} s",
            "wall [s]",
            "simulated s per wall s",
            "throughput / MuJoCo rollout's",
        ],
        [[k, f"{v:.2f}", f"{sim_s / v:.1f}", f"**{t_mj / v:.2f}**"] for k, v in times.items()],
    )
    dq = float(np.abs(out["mujoco"] - out["bare"]).max())
    periods = int(round(T / specs[0].control_period))
    sec.text(
        f"{periods} `rollout` calls of {VARIANTS} x 10 steps ({peer.distinct} MuJoCo models for the "
        f"frictions): {t_mj / periods * 1e6:.0f} us per call, {t_mj / (periods * 10 * VARIANTS) * 1e6:.2f} us "
        f"per variant and physics step. Without contacts, noise and monitor the two engines' q(t) differ by "
        f"at most {dq:.1e} rad over the {VARIANTS} variants (the same scheme and step)."
    )
    sec.numbers.update(
        duration=T,
        mujoco=t_mj,
        project=times[names["p"]],
        project_bare=times[names["pb"]],
        ratio=t_mj / times[names["p"]],
        ratio_bare=t_mj / times[names["pb"]],
        throughput_mujoco=sim_s / t_mj,
        throughput_project=sim_s / times[names["p"]],
        agreement=dq,
    )
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
