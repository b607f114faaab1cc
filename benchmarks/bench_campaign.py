"""(f) Campaign throughput: simulated seconds per wall second with one and two local Dask workers.

The same collision-free campaign (the 3R with torque-sensor noise, all
monitors, the report's path) runs on a LocalCluster of one worker, then of
two, then again of one (the machine is shared: the ratio is taken against the
better of the two single-worker runs). Prints the throughputs and their ratio.

Run: ``python benchmarks/bench_campaign.py [--runs 40] [--duration 10]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from elasticjoint.campaigns import CampaignConfig, run_campaign


def measure(runs: int, duration: float, workers: int, chunk: int) -> tuple[float, float]:
    cfg = CampaignConfig(runs=runs, duration=duration, seed=workers, contacts="none", chunk=chunk,
                         target_false_alarms_per_hour=10.0)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = run_campaign(cfg, d, workers=workers, progress=False, outputs=False)
        return res.throughput, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--chunk", type=int, default=10)
    args = parser.parse_args()
    print(f"cpus {os.cpu_count()}, load average {os.getloadavg()}")
    results = {}
    for label, w in (("1 worker", 1), ("2 workers", 2), ("1 worker again", 1)):
        thr, wall = measure(args.runs, args.duration, w, args.chunk)
        results[label] = thr
        print(f"{label:<15} {thr:6.1f} simulated s per wall s (simulation phases), {wall:6.1f} s end to end")
    one = max(results["1 worker"], results["1 worker again"])
    print(f"2 workers / 1 worker: {results['2 workers'] / one:.2f}x (target >= 1.7x)")


if __name__ == "__main__":
    main()
