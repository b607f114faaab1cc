"""What the benchmark scripts share: the ideal case's pieces, timing on a shared machine, tables.

Timing: a time alone means little on a shared machine, so every script
measures the things it compares in the same run, interleaved, and keeps the
fastest of a few repetitions of each (the run least disturbed by the rest of
the machine); ratios are ratios of those minima.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))

import elasticjoint as ej  # noqa: E402
from elasticjoint.control import MotorPDController  # noqa: E402
from elasticjoint.experiments import SCENARIOS  # noqa: E402
from elasticjoint.trajectories import report_joint_trajectory  # noqa: E402


@dataclass
class Case:
    """The report's ideal case (section 5.1) without the scenario wrapper: plant, controller, contacts."""

    duration: float
    plant: ej.ElasticRobot
    trajectory: Any
    controller: MotorPDController
    contacts: Any
    state: ej.State
    scenario: Any


def ideal_case(duration: float = 30.0, friction: float = 0.0) -> Case:
    """The ideal case's plant (viscous motor friction ``friction``), controller (eq. 22) and contacts."""
    s = SCENARIOS["ideal"]
    plant = ej.load_robot("elbow3r").with_parameters(motor_friction=friction if friction > 0 else None)
    traj = report_joint_trajectory(np.arange(int(round(duration / s.control_period)) + 1) * s.control_period)
    controller = MotorPDController(plant, traj, s.gains, s.feedforward)
    return Case(duration, plant, traj, controller, s.contacts, plant.equilibrium_state(traj.q[0]), s)


def best_of(fn: Callable[[], float | None], repeat: int) -> float:
    """The smallest of ``repeat`` timings; ``fn`` returns its own time or None (then it is timed here)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        own = fn()
        best = min(best, own if own is not None else time.perf_counter() - t0)
    return best


def interleaved(fns: dict[str, Callable[[], float | None]], repeat: int) -> dict[str, float]:
    """Fastest time of each function, the functions run in turn ``repeat`` times (shared-machine noise hits all)."""
    best = {k: float("inf") for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            own = fn()
            best[k] = min(best[k], own if own is not None else time.perf_counter() - t0)
    return best


def per_call(fn: Callable[[], None], calls: int, repeat: int = 5) -> float:
    """Seconds per call of ``fn`` (which makes ``calls`` calls), fastest of ``repeat``."""
    return best_of(fn, repeat) / calls


@dataclass
class Section:
    """One benchmark's results: markdown lines for the document, and the numbers the targets use."""

    key: str
    title: str
    lines: list[str] = field(default_factory=list)
    numbers: dict[str, float] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        self.lines.append("| " + " | ".join(header) + " |")
        self.lines.append("|" + "|".join("---" for _ in header) + "|")
        for row in rows:
            self.lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
        self.lines.append("")

    def text(self, *paragraphs: str) -> None:
        for p in paragraphs:
            self.lines.append(p)
            self.lines.append("")

    def print(self) -> None:
        print(f"\n## {self.title}\n")
        print("\n".join(self.lines))


def _cell(c: Any) -> str:
    if isinstance(c, float):
        if c == 0.0:
            return "0"
        if abs(c) >= 100 or abs(c) < 1e-2:
            return f"{c:.3g}"
        return f"{c:.3g}"
    return str(c)


def us(seconds: float) -> str:
    return f"{seconds * 1e6:.2f} us"


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    import pinocchio

    info = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "cpus": str(os.cpu_count()),
        "platform": platform.platform(),
    }
    try:
        import mujoco

        info["mujoco"] = mujoco.__version__
    except ImportError:
        info["mujoco"] = "not installed"
    try:
        info["load average at start"] = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        pass
    return info
