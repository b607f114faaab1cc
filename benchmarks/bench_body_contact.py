"""Wall time of a 30 s body-contact run against the prescribed-force ideal case, measured in the same run."""

from __future__ import annotations

import math
import time

import numpy as np

from elasticjoint import run_scenario
from elasticjoint.bodies import Capsule, Obstacle
from elasticjoint.bodies.scenarios import body_scenario, run_body_scenarios
from elasticjoint.trajectories import ReportPath


def main() -> None:
    path = ReportPath()
    p, v = path.evaluate(2.0, 1)
    arm = Obstacle("forearm", Capsule(0.04, 0.25), tuple(p + 0.045 * v / np.linalg.norm(v)), (math.pi / 2, 0, 0),
                   region="forearm", kind="transient")
    body = body_scenario("forearm-30s", "3R, report path, free forearm, 30 s", "elbow3r", 30.0, arm)
    t0 = time.perf_counter()
    ideal = run_scenario("ideal")
    t_ideal = time.perf_counter() - t0
    t0 = time.perf_counter()
    runs = run_body_scenarios(reactions=("stop",), scenarios=[body])
    t_body = time.perf_counter() - t0
    print(f"ideal case (prescribed forces, 30 s): {t_ideal:.2f} s wall (simulate {ideal.result.wall_time:.2f} s)")
    print(f"body contact (free forearm, stop, 30 s): {t_body:.2f} s wall (simulate {runs[0].result.wall_time:.2f} s)")
    print(f"ratio body / ideal: {t_body / t_ideal:.2f} (simulate only: {runs[0].result.wall_time / ideal.result.wall_time:.2f})")


if __name__ == "__main__":
    main()
