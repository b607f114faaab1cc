"""Peak memory of long runs, with and without streaming the log to Parquet (and of writing the CSV).

Each configuration runs in a fresh Python process, so that its peak resident
memory (``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``) is its own: the 3R
follows a joint trajectory of waypoints (sampled where needed,
``joint_trajectory(..., tabulate=False)``) under the PD law of eq. 22 with
torque-sensor noise and all three monitors (sigma, r, r_total), 1 kHz control,
10 kHz plant.

Run: ``python benchmarks/bench_memory.py [--minutes 10 60]``; prints a table.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
import numpy as np
import elasticjoint as ej
from elasticjoint.trajectories import joint_trajectory
minutes, mode, out = float(sys.argv[1]), sys.argv[2], sys.argv[3]
duration = 60.0 * minutes
robot = ej.load_robot("elbow3r")
q0 = np.array([1.57, -0.82, 1.98])
legs = int(duration / 1.5) + 2
points = [q0 if i % 2 == 0 else q0 + np.array([0.4, 0.3, -0.3]) for i in range(legs)]
traj = joint_trajectory(points, np.arange(legs) * 1.5, tabulate=False, duration=duration)
monitors = [ej.EnergyResidual(robot, 900.0, robot.motor_friction), ej.MomentumResidual(robot),
            ej.MomentumResidual(robot, variant="total", friction=robot.motor_friction, name="r_total")]
start = time.perf_counter()
res = ej.simulate(robot, duration, robot.equilibrium_state(q0), controller=ej.MotorPDController(robot, traj),
                  sensors=ej.SensorModel(torque=0.01, seed=1), monitors=monitors,
                  log=(out + ".parquet") if mode == "stream" else None)
wall = time.perf_counter() - start
before_csv = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
res.to_csv(out + ".csv")
after_csv = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"wall": wall, "peak_run_kib": before_csv, "peak_csv_kib": after_csv,
                  "max_abs_sigma": float(np.abs(res.signals["sigma"][100:]).max())}))
"""


def measure(minutes: float, mode: str, tmp: Path) -> dict:
    out = tmp / f"run_{minutes:g}_{mode}"
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(minutes), mode, str(out)], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[10.0, 60.0])
    parser.add_argument("--modes", nargs="+", default=["stream", "memory"], choices=["stream", "memory"])
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for mode in args.modes:
            for minutes in args.minutes:
                t0 = time.perf_counter()
                r = measure(minutes, mode, Path(d))
                rows.append((mode, minutes, r))
                print(
                    f"{mode:<7} {minutes:>5g} min: run {r['wall']:.0f} s, peak {r['peak_run_kib'] / 2**20:.2f} GiB; "
                    f"with the CSV written {r['peak_csv_kib'] / 2**20:.2f} GiB; max |sigma| {r['max_abs_sigma']:.3g} W "
                    f"({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    for mode in args.modes:
        peaks = {m: r["peak_run_kib"] for md, m, r in rows if md == mode}
        if len(peaks) >= 2:
            lo, hi = min(peaks), max(peaks)
            print(f"{mode}: peak at {hi:g} min / peak at {lo:g} min = {peaks[hi] / peaks[lo]:.2f}")
    print(f"peak resident memory of this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
