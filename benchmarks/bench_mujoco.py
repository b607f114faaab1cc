"""(c) The MuJoCo peer: the same elastic 3R in MuJoCo, side by side with the project.

Both run the ideal case (30 s, four contacts, contacts between bodies off)
with the same controller object (``MotorPDController``, eq. 22) called from
Python at 1 kHz, plant step 0.1 ms, semi-implicit Euler in both (MuJoCo's
``Euler`` with ``eulerdamp`` off). MuJoCo used well takes 10 physics steps
per ``mj_step(nstep=10)`` call, the contact wrenches held over the control
period; MuJoCo stepped from Python calls ``mj_step`` once per plant step and
re-evaluates the wrenches before each step, which is the project's forcing.
The first rows run no monitor in either loop. The target row compares
``run_scenario(SCENARIOS["ideal"])``, everything it does (set-up, the loop
with sigma and the momentum residuals r and r_total, the post-processing of
the log), with MuJoCo used well updating the same ``EnergyResidual`` object
(the one ``run_scenario`` builds) in its Python loop at 1 kHz, fed the same
measurements the controller gets. All candidates run interleaved, the
fastest of the repetitions kept. A profile (``cProfile``, one more call)
splits ``run_scenario('ideal')`` into the engine's stages and the
post-processing.

Run: ``python benchmarks/bench_mujoco.py`` (needs the ``bench`` extra).
"""

from __future__ import annotations

import sys

import numpy as np
from _common import Section, breakdown_table, engine_breakdown, ideal_case, interleaved, profile, top_table

import elasticjoint as ej
from elasticjoint.experiments import SCENARIOS, prepare_run, run_scenario
from elasticjoint.monitors import EnergyResidual


def run(quick: bool = False) -> Section:
    sec = Section("mujoco", "(c) The MuJoCo peer")
    try:
        from mujoco_peer import MuJoCoElastic
    except ImportError as exc:
        sec.text(f"MuJoCo is not installed ({exc}): `pip install -e '.[bench]'`.")
        return sec
    T = 7.0 if quick else 30.0
    repeat = 2 if quick else 3
    c = ideal_case(T)
    p, x0 = c.plant, c.state
    mj = MuJoCoElastic(p, 1e-4, "euler")
    scenario = SCENARIOS["ideal"].with_(duration=T)
    prepared = prepare_run(scenario)
    sigma = next(m for m in prepared.monitors if isinstance(m, EnergyResidual) and m.name == "sigma")
    out: dict[str, np.ndarray] = {}
    loops: dict[str, float] = {}

    def project(h: float = 1e-4, integrator: str = "euler", key: str = "project", monitors=()):
        def f() -> float:
            r = ej.simulate(
                p,
                T,
                x0,
                controller=c.controller,
                external=c.contacts,
                plant_step=h,
                integrator=integrator,
                monitors=monitors,
            )
            out[key] = r.q
            return r.wall_time

        return f

    def mujoco(inside: bool, key: str, monitors=(), controller=c.controller):
        def f() -> float:
            _, q, wall = mj.run(T, x0, controller, c.contacts, substeps_inside=inside, monitors=monitors)
            out[key] = q
            if monitors:
                out[key + "_sigma"] = mj.signals["sigma"]
            return wall

        return f

    def scenario_run() -> None:
        r = run_scenario(scenario)
        out["scenario_sigma"] = r.result.signals["sigma"]
        out["scenario"] = r.result.q
        loops["scenario"] = min(loops.get("scenario", np.inf), r.result.wall_time)

    names = {
        "p": "project, semi-implicit Euler, h = 0.1 ms",
        "mj": "MuJoCo used well: Euler, mj_step(nstep=10) per control period",
        "v": "project, Störmer-Verlet, h = 1 ms (option)",
        "pe": "project + energy residual (simulate)",
        "mje": "MuJoCo used well + the same EnergyResidual updated in Python at 1 kHz",
        "sc": "run_scenario('ideal'): set-up, loop (sigma, r, r_total), post-processing",
    }
    times = interleaved(
        {
            names["p"]: project(),
            names["mj"]: mujoco(True, "mj10"),
            names["v"]: project(1e-3, "verlet", "verlet"),
            names["pe"]: project(key="project_sigma", monitors=[EnergyResidual(p, 900.0)]),
            names["mje"]: mujoco(True, "mj10e", monitors=[sigma], controller=prepared.spec.controller),
            names["sc"]: scenario_run,
        },
        repeat,
    )
    stepped = interleaved({"MuJoCo stepped from Python: one mj_step per plant step": mujoco(False, "mj1")}, 1)
    t_p, t_mj, t_v = times[names["p"]], times[names["mj"]], times[names["v"]]
    t_mje, t_sc = times[names["mje"]], times[names["sc"]]
    t_mj1 = stepped["MuJoCo stepped from Python: one mj_step per plant step"]
    rows = [[k, f"{v:.3f}", f"{v / t_mj:.2f}", f"{v / t_mje:.2f}"] for k, v in {**times, **stepped}.items()]
    rows.append(
        [
            "run_scenario('ideal'): its simulation loop alone (result.wall_time)",
            f"{loops['scenario']:.3f}",
            f"{loops['scenario'] / t_mj:.2f}",
            f"{loops['scenario'] / t_mje:.2f}",
        ]
    )
    sec.table(
        ["loop", "wall [s]", "wall / MuJoCo used well", "wall / MuJoCo used well + energy residual"], rows
    )
    t = np.arange(out["project"].shape[0]) * 1e-3
    pre = t < min(c.contacts.intervals())[0]
    d1 = np.abs(out["mj1"] - out["project"])
    d10 = np.abs(out["mj10"] - out["project"])
    dv = np.abs(out["verlet"] - out["project"])
    dsig = np.abs(out["mj10e_sigma"] - out["scenario_sigma"])
    sec.table(
        [
            "q(t) compared with the project (Euler, 0.1 ms)",
            "max abs difference [rad]",
            "before the first contact [rad]",
        ],
        [
            [
                "MuJoCo, one mj_step per plant step (the project's forcing)",
                f"{d1.max():.2e}",
                f"{d1[pre].max():.2e}",
            ],
            ["MuJoCo used well (wrenches held over 1 ms)", f"{d10.max():.2e}", f"{d10[pre].max():.2e}"],
            ["project, Störmer-Verlet 1 ms", f"{dv.max():.2e}", f"{dv[pre].max():.2e}"],
            [
                "sigma [W]: MuJoCo used well + energy residual against run_scenario('ideal')",
                f"{dsig.max():.2e}",
                f"{dsig[pre].max():.2e}",
            ],
        ],
    )
    sec.numbers.update(
        ratio_same_scheme=t_p / t_mj,
        ratio_verlet=t_v / t_mj,
        ratio_scenario=t_sc / t_mje,
        ratio_scenario_loop=loops["scenario"] / t_mje,
        scenario_total=t_sc,
        scenario_loop=loops["scenario"],
        mujoco_energy=t_mje,
        mujoco=t_mj,
        project_energy=times[names["pe"]],
        agreement_stepped=float(d1.max()),
        agreement_used_well=float(d10.max()),
        agreement_pre_contact=float(d10[pre].max()),
        agreement_sigma_pre_contact=float(dsig[pre].max()),
        duration=T,
    )
    sec.text(
        f"Simulated {T:g} s. Same scheme, same step: project / MuJoCo used well = **{t_p / t_mj:.2f}** "
        f"({t_p:.2f} s against {t_mj:.2f} s); stepping MuJoCo from Python once per plant step takes "
        f"{t_mj1:.2f} s. With the Störmer-Verlet option at 1 ms (more accurate than either Euler run, "
        f"benchmark (d)) the project takes {t_v:.2f} s: **{t_v / t_mj:.2f}** of MuJoCo used well.",
        f"With the energy residual in MuJoCo's loop ({t_mje:.2f} s), `run_scenario('ideal')` takes "
        f"{t_sc:.2f} s: **{t_sc / t_mje:.2f}** (its loop alone {loops['scenario']:.2f} s, "
        f"{loops['scenario'] / t_mje:.2f}; it also updates the two momentum residuals, which MuJoCo's "
        f"loop does not). Both loops' sigma agree to {dsig[pre].max():.1e} W before the first contact.",
        _physics(d1.max(), d10[pre].max(), d10.max()),
    )
    stats, wall = profile(lambda: run_scenario(scenario))
    sec.text(
        f"**Where `run_scenario('ideal')` spends its time** (cProfile of one call: {wall:.2f} s profiled "
        f"against {t_sc:.2f} s unprofiled):"
    )
    breakdown_table(sec, engine_breakdown(stats), wall, 1, int(round(T / scenario.control_period)))
    sec.text("**The functions with the most time of their own** in that profile:")
    top_table(sec, stats, 8)
    return sec


def _physics(stepped: float, used_well_before: float, used_well: float) -> str:
    """The physics check, in words that follow the measured differences."""
    same = stepped < 1e-10
    text = (
        "Physics check. Driven with the same forcing (one `mj_step` per plant step, the wrench "
        f"re-evaluated before every step), MuJoCo's q(t) and the project's differ by at most {stepped:.1e} rad "
        "over the whole run, contacts included"
    )
    if same:
        text += (
            ": round-off. The two engines assemble the same equations differently (MuJoCo: tendon "
            "spring forces, the rotor dofs in one mass matrix with the links, its own recursive "
            "algorithms; the project: Pinocchio's ABA on the links and a diagonal motor layer), and "
            "their semi-implicit Euler maps are the same, so the rotor-tendon coupling reproduces the "
            "elastic joint exactly. "
        )
    else:
        text += ": more than round-off, so the two models differ somewhere. "
    text += (
        f"MuJoCo used well agrees to {used_well_before:.1e} rad before the first contact and differs by "
        f"up to {used_well:.1e} rad after it: the zero-order hold of the contact wrench in "
        "`mj_step(nstep=10)`. MuJoCo keeps `xfrc_applied` fixed for the 10 steps (the lever arm about "
        "the centre of mass frozen while the link turns, the ramp of contact F frozen, the onset at "
        "the start of the period) while the project evaluates J(q)^T F(t) at every plant step."
    )
    return text


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
