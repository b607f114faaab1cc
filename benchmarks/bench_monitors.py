"""(a) The monitors' cost per update against the bare Pinocchio calls they need.

For each robot (the report's 3R elbow and the 7-joint Panda) and monitor, a
recorded sequence of measurements is fed to ``update`` sample by sample; the
"bare" loop makes only the Pinocchio calls that update needs on the same
samples (kinetic and potential energy for the energy residual; CRBA, the
Coriolis matrix and gravity for the momentum residual), in the same kind of
Python loop. The overhead ratio is update time / bare time. The last rows
do the same for the energy residual vectorised over 64 variants
(:mod:`elasticjoint.batch`): per variant and sample, against the same bare
Pinocchio calls per variant.

Run: ``python benchmarks/bench_monitors.py``
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
from _common import Section, per_call, us

import elasticjoint as ej
from elasticjoint.monitors import EnergyResidual
from elasticjoint.sensors import Measurement


def _samples(robot: ej.ElasticRobot, count: int) -> list[tuple[float, Measurement, np.ndarray]]:
    """A recorded run: (t, measurement, held torque) at 1 kHz, the arm swinging under a PD law."""
    q0 = pin.neutral(robot.model) + 0.3
    state = robot.equilibrium_state(q0)
    g = robot.gravity(q0)

    def pd(t: float, m: Measurement) -> np.ndarray:
        return g + 50.0 * (state.theta + 0.2 * np.sin(3.0 * t) - m.theta) - 5.0 * m.dtheta

    res = ej.simulate(robot, (count - 1) * 1e-3, state, controller=pd)
    out, prev = [], np.zeros(robot.n)
    for k in range(count):
        m = Measurement(
            float(res.t[k]),
            res.q[k].copy(),
            res.dq[k].copy(),
            res.theta[k].copy(),
            res.dtheta[k].copy(),
            res.tau_J[k].copy(),
        )
        out.append((float(res.t[k]), m, prev.copy()))
        prev = res.tau_m[k].copy()
    return out


def _time_updates(make, samples, repeat: int) -> float:
    def run() -> None:
        mon = make()
        for t, m, tau in samples:
            mon.update(t, m, tau)

    return per_call(run, len(samples), repeat)


def _energy_bare(robot, samples, repeat: int) -> float:
    model, data = robot.model, robot.model.createData()
    kinetic, potential = pin.computeKineticEnergy, pin.computePotentialEnergy

    def run() -> None:
        for _, m, _ in samples:
            kinetic(model, data, m.q, m.dq)
            potential(model, data, m.q)

    return per_call(run, len(samples), repeat)


def _momentum_bare(robot, samples, repeat: int) -> float:
    model, data = robot.model, robot.model.createData()
    crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity

    def run() -> None:
        for _, m, _ in samples:
            crba(model, data, m.q)
            coriolis(model, data, m.q, m.dq)
            gravity(model, data, m.q)

    return per_call(run, len(samples), repeat)


def _batch_energy(robot, samples, variants: int, repeat: int) -> tuple[float, float]:
    """Per variant and sample: the vectorised energy residual, and its bare Pinocchio calls."""
    from elasticjoint.batch import _BatchEnergyResidual, _Energies

    rows = list(range(variants))
    keys = ("q", "dq", "theta", "dtheta", "tau_J")
    stacked = [
        (t, {k: np.tile(getattr(m, k), (variants, 1)) for k in keys}, np.tile(tau, (variants, 1)))
        for t, m, tau in samples
    ]
    exact = np.zeros(variants, dtype=bool)  # measured positions: computed, as with noisy sensors

    monitors = [EnergyResidual(robot, 900.0, 0.8) for _ in rows]

    def run() -> None:
        group = _BatchEnergyResidual(rows, monitors)
        group.all_rows = True
        energies = _Energies(robot.model, exact | True)
        for t, meas, tau in stacked:
            energies.sample(meas, meas)
            group.update(t, meas, tau, energies)

    update = per_call(run, len(samples) * variants, repeat)
    model, data = robot.model, robot.model.createData()

    def bare() -> None:
        for _, meas, _ in stacked:
            for a, b in zip(meas["q"], meas["dq"], strict=True):
                pin.computeKineticEnergy(model, data, a, b)
            for a in meas["q"]:
                pin.computePotentialEnergy(model, data, a)

    return update, per_call(bare, len(samples) * variants, repeat)


def run(quick: bool = False) -> Section:
    sec = Section("monitors", "(a) Monitor cost per update against the bare Pinocchio calls")
    count, repeat = (300, 3) if quick else (2000, 5)
    try:
        from elasticjoint.monitors.momentum import MomentumResidual
    except ImportError:
        MomentumResidual = None
    rows = []
    for name in ("elbow3r", "panda"):
        robot = ej.load_robot(name)
        samples = _samples(robot, count)
        bare_e = _energy_bare(robot, samples, repeat)
        t_e = _time_updates(lambda r=robot: EnergyResidual(r, 900.0, 0.8), samples, repeat)
        rows.append(
            [name, robot.n, "EnergyResidual (sigma)", "KE + PE", us(t_e), us(bare_e), f"{t_e / bare_e:.2f}"]
        )
        sec.numbers[f"energy_update_{name}"] = t_e
        sec.numbers[f"energy_overhead_{name}"] = t_e / bare_e
        if MomentumResidual is not None:
            bare_m = _momentum_bare(robot, samples, repeat)
            for variant in ("link", "total"):
                t_m = _time_updates(
                    lambda r=robot, v=variant: MomentumResidual(r, 50.0, v, 0.8), samples, repeat
                )
                rows.append(
                    [
                        name,
                        robot.n,
                        f"MomentumResidual ({variant})",
                        "CRBA + C + g",
                        us(t_m),
                        us(bare_m),
                        f"{t_m / bare_m:.2f}",
                    ]
                )
                sec.numbers[f"momentum_{variant}_overhead_{name}"] = t_m / bare_m
                sec.numbers[f"momentum_{variant}_update_{name}"] = t_m
        t_b, bare_b = _batch_energy(robot, samples[: max(100, count // 4)], 64, max(3, repeat - 2))
        rows.append(
            [
                name,
                robot.n,
                "EnergyResidual x64, batch (per variant)",
                "KE + PE",
                us(t_b),
                us(bare_b),
                f"{t_b / bare_b:.2f}",
            ]
        )
        sec.numbers[f"batch_energy_overhead_{name}"] = t_b / bare_b
    sec.table(
        ["robot", "n", "monitor", "bare Pinocchio calls", "update", "bare calls", "overhead ratio"], rows
    )
    if MomentumResidual is None:
        sec.text("(elasticjoint.monitors.momentum is not present: the momentum residual is skipped.)")
    sec.text(
        "What an update costs besides Pinocchio, for the energy residual (3R): the sample check "
        "(six arrays of shape (n,), finite: one Python sum over their entries), eight small numpy "
        "operations (each about 0.3 us: theta - q, K/2 d, its dot product, B/2 dtheta, its dot, "
        "the work tau_m . (theta - theta_prev), the friction power, the copy of theta) and the "
        "method call itself. Those stay whatever Pinocchio costs, so the ratio is largest on the "
        "3R, whose Pinocchio calls are cheapest; vectorised over variants they are shared and "
        "the ratio falls towards 1."
    )
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
