"""(a) The monitors' cost per update against the bare Pinocchio calls they need.

For each robot (the report's 3R elbow and the 7-joint Panda) and monitor, a
recorded sequence of measurements is fed to ``update`` sample by sample; the
"bare" loop makes only the Pinocchio calls that update needs on the same
samples (kinetic and potential energy for the energy residual; CRBA, the
Coriolis matrix and gravity for the momentum residual), in the same kind of
Python loop. The overhead ratio is update time / bare time. The last rows
do the same for the energy residuals of 64 variants stacked into one
(``EnergyResidual.stack(monitors)``, each update fed one ``Measurement`` of
(64, n) arrays, as the engine does in a batch): per variant and sample,
against the same bare Pinocchio calls per variant.

Run: ``python benchmarks/bench_monitors.py``
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
from _common import FRICTIONS, Section, per_call, us

import elasticjoint as ej
from elasticjoint.measurement import Measurement
from elasticjoint.monitors import EnergyResidual, MomentumResidual
from elasticjoint.monitors.base import check_sample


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


def _stacked_samples(samples, variants: int) -> list[tuple[float, Measurement, np.ndarray]]:
    """The samples with every field tiled to (variants, n): one batch sample each."""
    keys = ("q", "dq", "theta", "dtheta", "tau_J")
    return [
        (
            t,
            Measurement(t, *(np.tile(getattr(m, k), (variants, 1)) for k in keys)),
            np.tile(tau, (variants, 1)),
        )
        for t, m, tau in samples
    ]


def _batch(monitors, stacked, repeat: int) -> float:
    """Per variant and sample: ``type(monitors[0]).stack(monitors)`` fed the (V, n) samples."""
    kind = type(monitors[0])

    def run() -> None:
        group = kind.stack(monitors)
        for t, meas, tau in stacked:
            group.update(t, meas, tau)

    return per_call(run, len(stacked) * len(monitors), repeat)


def _batch_bare(robot, stacked, calls: str, repeat: int) -> float:
    """Per variant and sample: the bare Pinocchio calls of ``calls`` ("energy" or "momentum"), row by row."""
    model, data = robot.model, robot.model.createData()

    def energy() -> None:
        for _, meas, _ in stacked:
            for a, b in zip(meas.q, meas.dq, strict=True):
                pin.computeKineticEnergy(model, data, a, b)
                pin.computePotentialEnergy(model, data, a)

    def momentum() -> None:
        for _, meas, _ in stacked:
            for a, b in zip(meas.q, meas.dq, strict=True):
                pin.crba(model, data, a)
                pin.computeCoriolisMatrix(model, data, a, b)
                pin.computeGeneralizedGravity(model, data, a)

    return per_call(
        energy if calls == "energy" else momentum, len(stacked) * stacked[0][1].q.shape[0], repeat
    )


def _pieces(samples, n: int, repeat: int) -> dict[str, float]:
    """What an energy update costs besides Pinocchio, piece by piece: the sample check, one
    numpy operation on n-vectors, one dot product, a method call."""
    t, m, tau = samples[1]
    calls = 20000

    class _Empty:
        def update(self, t, m, tau) -> float:  # noqa: ANN001
            return 0.0

    empty = _Empty()

    def check() -> None:
        for _ in range(calls):
            check_sample(t, m, tau, n, None)

    def subtract() -> None:
        a, b = m.theta, m.q
        for _ in range(calls):
            a - b  # noqa: B018

    def dot() -> None:
        a, b = m.theta, m.q
        for _ in range(calls):
            a.dot(b)

    def call() -> None:
        update = empty.update
        for _ in range(calls):
            update(t, m, tau)

    return {
        k: per_call(f, calls, repeat)
        for k, f in {"check": check, "op": subtract, "dot": dot, "call": call}.items()
    }


def run(quick: bool = False) -> Section:
    sec = Section("monitors", "(a) Monitor cost per update against the bare Pinocchio calls")
    count, repeat = (300, 5) if quick else (2000, 9)
    variants = 64
    rows = []
    for name in ("elbow3r", "panda"):
        robot = ej.load_robot(name)
        samples = _samples(robot, count)
        bare_e = _energy_bare(robot, samples, repeat)
        bare_m = _momentum_bare(robot, samples, repeat)
        # the single-update rows, interleaved: each pass runs every monitor once
        makers = {
            "energy": lambda r=robot: EnergyResidual(r, 900.0, 0.8),
            "link": lambda r=robot: MomentumResidual(r, 50.0, "link", 0.8),
            "total": lambda r=robot: MomentumResidual(r, 50.0, "total", 0.8),
        }
        best = dict.fromkeys(makers, float("inf"))
        for _ in range(repeat):
            for k, make in makers.items():
                best[k] = min(best[k], _time_updates(make, samples, 1))
        t_e = best["energy"]
        rows.append(
            [name, robot.n, "EnergyResidual (sigma)", "KE + PE", us(t_e), us(bare_e), f"{t_e / bare_e:.2f}"]
        )
        sec.numbers[f"energy_update_{name}"] = t_e
        sec.numbers[f"energy_bare_{name}"] = bare_e
        sec.numbers[f"energy_overhead_{name}"] = t_e / bare_e
        for variant in ("link", "total"):
            t_m = best[variant]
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
        few = samples[: max(100, count // 4)]
        stacked = _stacked_samples(few, variants)
        r = max(3, repeat - 2)
        t_b = _batch([EnergyResidual(robot, 900.0, FRICTIONS[v % 4]) for v in range(variants)], stacked, r)
        bare_b = _batch_bare(robot, stacked, "energy", r)
        rows.append(
            [
                name,
                robot.n,
                f"EnergyResidual.stack of {variants}, (V, n) samples (per variant)",
                "KE + PE",
                us(t_b),
                us(bare_b),
                f"{t_b / bare_b:.2f}",
            ]
        )
        sec.numbers[f"batch_energy_update_{name}"] = t_b
        sec.numbers[f"batch_energy_overhead_{name}"] = t_b / bare_b
        t_bm = _batch(
            [MomentumResidual(robot, 50.0, "link", FRICTIONS[v % 4]) for v in range(variants)], stacked, r
        )
        bare_bm = _batch_bare(robot, stacked, "momentum", r)
        rows.append(
            [
                name,
                robot.n,
                f"MomentumResidual.stack (link) of {variants} (per variant)",
                "CRBA + C + g",
                us(t_bm),
                us(bare_bm),
                f"{t_bm / bare_bm:.2f}",
            ]
        )
        sec.numbers[f"batch_momentum_update_{name}"] = t_bm
        sec.numbers[f"batch_momentum_overhead_{name}"] = t_bm / bare_bm
        if name == "elbow3r":
            pieces = _pieces(samples, robot.n, repeat)
            sec.numbers.update({f"piece_{k}": v for k, v in pieces.items()})
    sec.table(
        ["robot", "n", "monitor", "bare Pinocchio calls", "update", "bare calls", "overhead ratio"], rows
    )
    p = {k: sec.numbers[f"piece_{k}"] for k in ("check", "op", "dot", "call")}
    sec.text(
        "Each update is timed over a recorded run (the three single-sample monitors interleaved, "
        "fastest of the passes); the bare loop makes only the Pinocchio calls on the same samples. "
        f"What an energy update costs besides Pinocchio on the 3R, measured apart: the sample check "
        f"(`check_sample`) {us(p['check'])}, a numpy operation on n-vectors (`theta - q`) {us(p['op'])}, "
        f"a dot product {us(p['dot'])}, a Python method call {us(p['call'])}. The update makes the "
        "check, some ten such operations and the two Pinocchio calls, so the ratio is largest on the "
        "3R, whose Pinocchio calls are cheapest; stacked over the variants of a batch those costs "
        "are shared and the ratio falls towards 1."
    )
    return sec


if __name__ == "__main__":
    run(quick="--quick" in sys.argv).print()
