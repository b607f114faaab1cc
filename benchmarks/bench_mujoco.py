"""(c) The MuJoCo peer: the same elastic 3R in MuJoCo, side by side with the project.

Both run the ideal case (30 s, four contacts, contacts between bodies off)
with the same controller object (``MotorPDController``, eq. 22) called from
Python at 1 kHz, plant step 0.1 ms, semi-implicit Euler in both (MuJoCo's
``Euler`` with ``eulerdamp`` off). MuJoCo used well takes 10 physics steps
per ``mj_step(nstep=10)`` call, the contact wrenches held over the control
period; MuJoCo stepped from Python calls ``mj_step`` once per plant step and
re-evaluates the wrenches before each step, which is the project's forcing.
No monitor runs in either loop.

Run: ``python benchmarks/bench_mujoco.py`` (needs the ``bench`` extra).
"""

from __future__ import annotations

import sys

import numpy as np
from _common import Section, ideal_case, interleaved

import elasticjoint as ej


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
    out: dict[str, np.ndarray] = {}

    def project(h: float = 1e-4, integrator: str = "euler", key: str = "project"):
        def f() -> float:
            r = ej.simulate(
                p, T, x0, controller=c.controller, external=c.contacts, plant_step=h, integrator=integrator
            )
            out[key] = r.q
            return r.wall_time

        return f

    def mujoco(inside: bool, key: str):
        def f() -> float:
            _, q, wall = mj.run(T, x0, c.controller, c.contacts, substeps_inside=inside)
            out[key] = q
            return wall

        return f

    times = interleaved(
        {
            "project, semi-implicit Euler, h = 0.1 ms": project(),
            "MuJoCo used well: Euler, mj_step(nstep=10) per control period": mujoco(True, "mj10"),
            "project, Störmer-Verlet, h = 1 ms (option)": project(1e-3, "verlet", "verlet"),
        },
        repeat,
    )
    stepped = interleaved({"MuJoCo stepped from Python: one mj_step per plant step": mujoco(False, "mj1")}, 1)
    t_p = times["project, semi-implicit Euler, h = 0.1 ms"]
    t_mj = times["MuJoCo used well: Euler, mj_step(nstep=10) per control period"]
    t_v = times["project, Störmer-Verlet, h = 1 ms (option)"]
    t_mj1 = stepped["MuJoCo stepped from Python: one mj_step per plant step"]
    rows = [[k, f"{v:.3f}", f"{v / t_mj:.2f}"] for k, v in {**times, **stepped}.items()]
    sec.table(["loop", "wall [s]", "wall / MuJoCo used well"], rows)
    t = np.arange(out["project"].shape[0]) * 1e-3
    pre = t < min(c.contacts.intervals())[0]
    d1 = np.abs(out["mj1"] - out["project"])
    d10 = np.abs(out["mj10"] - out["project"])
    dv = np.abs(out["verlet"] - out["project"])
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
        ],
    )
    sec.numbers.update(
        ratio_same_scheme=t_p / t_mj,
        ratio_verlet=t_v / t_mj,
        agreement_stepped=float(d1.max()),
        agreement_used_well=float(d10.max()),
        agreement_pre_contact=float(d10[pre].max()),
        duration=T,
    )
    sec.text(
        f"Simulated {T:g} s. Same scheme, same step: project / MuJoCo used well = **{t_p / t_mj:.2f}** "
        f"({t_p:.2f} s against {t_mj:.2f} s); stepping MuJoCo from Python once per plant step takes "
        f"{t_mj1:.2f} s. With the Störmer-Verlet option at 1 ms (more accurate than either Euler run, "
        f"benchmark (d)) the project takes {t_v:.2f} s: **{t_v / t_mj:.2f}** of MuJoCo used well.",
        _physics(d1.max(), d10[pre].max(), d10.max()),
    )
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
