"""(d) Work against precision: error in q(t) against a fine reference versus wall time.

The ideal case over its first seconds (free motion, then contact B switching
on at 3 s), the controller in the loop. The reference is classical RK4 with a
step of 25 us (``reference.py``; its own error, checked against a 100 us RK4
run, is printed). Every run's error is ``max_t |q(t) - q_ref(t)|`` over the
control instants. The project runs its semi-implicit Euler (the default) and
its Störmer-Verlet option; MuJoCo runs its ``Euler`` and ``RK4`` integrators
used well (``mj_step(nstep = T_c / h)``, wrenches held over the control
period). The plot is written to ``docs/work_precision.png``.

Run: ``python benchmarks/bench_work_precision.py``
"""

from __future__ import annotations

import sys

import numpy as np
from _common import ROOT, Section, ideal_case, interleaved
from reference import rk4_reference

import elasticjoint as ej

STEPS = (1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4, 5e-5)


def run(quick: bool = False, png: str | None = None) -> Section:
    sec = Section("work_precision", "(d) Work against precision")
    T = 3.5 if quick else 6.0
    repeat = 1 if quick else 2
    c = ideal_case(T)
    p, x0 = c.plant, c.state
    _, q_ref, w_ref = rk4_reference(p, T, x0, c.controller, c.contacts, step=2.5e-5)
    _, q_chk, _ = rk4_reference(p, T, x0, c.controller, c.contacts, step=1e-4)
    ref_err = float(np.abs(q_chk - q_ref).max())
    try:
        from mujoco_peer import MuJoCoElastic
    except ImportError:
        MuJoCoElastic = None
    steps = STEPS[::2] if quick else STEPS
    curves: dict[str, list[tuple[float, float, float]]] = {}
    for h in steps:
        fns = {}
        errs: dict[str, float] = {}
        for integ in ("euler", "verlet"):

            def f(integ=integ, h=h, errs=errs):
                r = ej.simulate(
                    p, T, x0, controller=c.controller, external=c.contacts, plant_step=h, integrator=integ
                )
                errs[f"project {integ}"] = float(np.abs(r.q - q_ref).max())
                return r.wall_time

            fns[f"project {integ}"] = f
        if MuJoCoElastic is not None:
            for integ in ("euler", "rk4"):
                mj = MuJoCoElastic(p, h, integ)

                def g(mj=mj, integ=integ, errs=errs):
                    _, q, wall = mj.run(T, x0, c.controller, c.contacts, substeps_inside=True)
                    errs[f"MuJoCo {integ}"] = float(np.abs(q - q_ref).max())
                    return wall

                fns[f"MuJoCo {integ}"] = g
        times = interleaved(fns, repeat)
        for k, t in times.items():
            curves.setdefault(k, []).append((h, t, errs[k]))
    names = {
        "project euler": "project, semi-implicit Euler (default)",
        "project verlet": "project, Störmer-Verlet (option)",
        "MuJoCo euler": "MuJoCo Euler, nstep = T_c/h",
        "MuJoCo rk4": "MuJoCo RK4, nstep = T_c/h",
    }
    rows = []
    for h in steps:
        row = [f"{h * 1e3:g}"]
        for k in names:
            if k in curves:
                _, t, e = next(x for x in curves[k] if x[0] == h)
                row.append(f"{e:.2e} / {t:.3f}")
        rows.append(row)
    sec.table(["h [ms]", *[f"{names[k]}: error [rad] / wall [s]" for k in names if k in curves]], rows)

    # equal accuracy: for each MuJoCo run, the cheapest project run at least as accurate
    eq_rows, ratios = [], []
    project_runs = [(t, e, k, h) for k in ("project euler", "project verlet") for h, t, e in curves[k]]
    for k in ("MuJoCo euler", "MuJoCo rk4"):
        for h, t, e in curves.get(k, []):
            ok = [r for r in project_runs if r[1] <= e]
            if not ok:
                eq_rows.append([names[k], f"{h * 1e3:g}", f"{e:.2e}", f"{t:.3f}", "none as accurate", ""])
                continue
            tp, ep, kp, hp = min(ok)
            ratios.append((tp / t, k, h))
            eq_rows.append(
                [
                    names[k],
                    f"{h * 1e3:g}",
                    f"{e:.2e}",
                    f"{t:.3f}",
                    f"{names[kp]}, h = {hp * 1e3:g} ms: {ep:.2e} in {tp:.3f} s",
                    f"{tp / t:.2f}",
                ]
            )
    if eq_rows:
        sec.text("**Equal accuracy.** For each MuJoCo run, the cheapest project run with an error no larger:")
        sec.table(
            [
                "MuJoCo",
                "h [ms]",
                "error [rad]",
                "wall [s]",
                "cheapest project run as accurate",
                "wall ratio project / MuJoCo",
            ],
            eq_rows,
        )
    used_well = next((r for r in ratios if r[1] == "MuJoCo euler" and r[2] == 1e-4), None)
    best_mj = min(ratios, key=lambda r: -r[0]) if ratios else None
    sec.numbers.update(reference_error=ref_err, reference_wall=w_ref, duration=T)
    if used_well:
        sec.numbers["ratio_equal_accuracy_used_well"] = used_well[0]
    if ratios:
        sec.numbers["ratio_equal_accuracy_worst"] = max(r[0] for r in ratios)
    e_eu = {h: e for h, _, e in curves["project euler"]}
    e_v = {h: e for h, _, e in curves["project verlet"]}
    order = lambda e, a, b: np.log(e[a] / e[b]) / np.log(a / b)  # noqa: E731
    sec.numbers["order_euler"] = float(order(e_eu, steps[0], steps[-1]))
    sec.numbers["order_verlet"] = float(order(e_v, steps[0], steps[-1]))
    sec.text(
        f"Simulated {T:g} s; the reference (RK4, 25 us, {w_ref:.0f} s) differs from RK4 at 100 us by "
        f"{ref_err:.1e} rad. Observed orders between h = {steps[0] * 1e3:g} ms and {steps[-1] * 1e3:g} ms: "
        f"semi-implicit Euler {sec.numbers['order_euler']:.2f}, Störmer-Verlet {sec.numbers['order_verlet']:.2f}. "
        "MuJoCo's Euler is the same first-order map as the project's (its errors are close: it "
        "holds each contact wrench at its value in the middle of the control period, which happens "
        "to suit the switch-on at 3 s); MuJoCo's RK4 levels off at the error of that zero-order "
        "hold of the wrench (the lever arm and the ramp frozen over 1 ms), whatever its step. The "
        "project's Störmer-Verlet evaluates the forcing at each step's midpoint, so it stays "
        "second order through the contact switching and reaches, at 1 ms (one step per control "
        "period), the accuracy MuJoCo's RK4 reaches at best."
    )
    if best_mj:
        sec.text(
            f"Across the MuJoCo runs above, the project's cheapest run of equal or better accuracy takes "
            f"between {min(r[0] for r in ratios):.2f} and {max(r[0] for r in ratios):.2f} of MuJoCo's wall time"
            + (f"; against MuJoCo used well (Euler, 0.1 ms) **{used_well[0]:.2f}**." if used_well else ".")
        )
    out = png or str(ROOT / "docs" / "work_precision.png")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7.5, 5.0))
        marks = {"project euler": "o-", "project verlet": "s-", "MuJoCo euler": "^--", "MuJoCo rk4": "v--"}
        for k, pts in curves.items():
            ax.loglog([t for _, t, _ in pts], [e for _, _, e in pts], marks[k], label=names[k])
            for h, t, e in pts:
                ax.annotate(f"{h * 1e3:g}", (t, e), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ax.axhline(ref_err, color="grey", lw=0.8, ls=":", label="reference's own error")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("max |q(t) - q_ref(t)| [rad]")
        ax.set_title(f"Ideal case, first {T:g} s (labels: plant step in ms)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out, dpi=120)
        plt.close(fig)
        sec.figures.append(out)
        sec.lines.append("![work against precision](work_precision.png)")
        sec.lines.append("")
    except ImportError:
        sec.text("(matplotlib is missing: no plot.)")
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
