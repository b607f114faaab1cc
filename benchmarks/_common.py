"""What the benchmark scripts share: the ideal case's pieces, the batch variants, timing, profiles, tables.

Timing: a time alone means little on a shared machine, so every script
measures the things it compares in the same run, interleaved, and keeps the
fastest of a few repetitions of each (the run least disturbed by the rest of
the machine); ratios are ratios of those minima. :class:`Stopwatch` times the
pieces of one call (the time spent inside chosen functions while it runs);
:func:`profile` and :func:`profile_time` attribute a run's time to the
functions of the package with :mod:`cProfile`.
"""

from __future__ import annotations

import cProfile
import functools
import inspect
import os
import platform
import pstats
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))

import elasticjoint as ej  # noqa: E402
from elasticjoint.experiments import SCENARIOS, Phase, Scenario  # noqa: E402
from elasticjoint.simulation.control import MotorPDController  # noqa: E402
from elasticjoint.simulation.point_forces import ContactSchedule, PointForce  # noqa: E402
from elasticjoint.simulation.sensors import SensorModel  # noqa: E402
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


#: The plant and monitor viscous frictions the batch variants cycle through [Nms/rad] (section 5.2.4).
FRICTIONS = (0.8, 2.0, 5.0, 10.0)


def short_contacts(duration: float) -> tuple[ContactSchedule, tuple[Phase, ...]]:
    """Three of the report's contacts (B, F, G) moved inside ``duration``, and the phases around them.

    B (constant, tool tip) acts over 0.1-0.3 of the duration, F (the ramp at
    the tool tip) over 0.4-0.6, G (constant, on link 2) over 0.7-0.9; the
    phases are the quiet intervals and the contacts in turn.
    """
    f = float(duration)
    b, fr, g = (0.1 * f, 0.3 * f), (0.4 * f, 0.6 * f), (0.7 * f, 0.9 * f)
    contacts = ContactSchedule(
        [
            PointForce("tool_tip", (-30.0, -20.0, 0.0), *b, label="B"),
            PointForce("tool_tip", (25.0, -50.0, 0.0), *fr, profile="ramp", label="F"),
            PointForce("link2", (0.0, 0.0, -35.0), *g, offset=(0.35, 0.0, 0.0), label="G"),
        ]
    )
    phases = (
        Phase("A", 0.0, b[0]),
        Phase("B", *b, "B"),
        Phase("C", b[1], fr[0]),
        Phase("F", *fr, "F"),
        Phase("FG", fr[1], g[0], named_by="elasticjoint"),
        Phase("G", *g, "G"),
        Phase("H", g[1], f, named_by="elasticjoint"),
    )
    return contacts, phases


def batch_variants(count: int, duration: float) -> list[Scenario]:
    """``count`` variants of the encoder-noise case: a seed each, plant friction cycling through :data:`FRICTIONS`.

    Each is ``SCENARIOS["encoder-noise"].with_(sensors=SensorModel(..., seed=i),
    plant_friction=dv)`` (the monitors' friction follows the plant's), with
    the duration, contacts and phases of :func:`short_contacts`. Every monitor
    of the case runs (sigma, r, r_total).
    """
    base = SCENARIOS["encoder-noise"]
    contacts, phases = short_contacts(duration)
    g = base.sensors
    return [
        base.with_(
            name=f"encoder-noise-{i}",
            duration=float(duration),
            contacts=contacts,
            phases=phases,
            plant_friction=FRICTIONS[i % len(FRICTIONS)],
            sensors=SensorModel(
                link_encoder=g.link_encoder,
                motor_encoder=g.motor_encoder,
                link_velocity=g.link_velocity,
                motor_velocity=g.motor_velocity,
                seed=i,
            ),
        )
        for i in range(count)
    ]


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


class Stopwatch:
    """The wall time spent inside chosen functions while a block runs.

    ``pieces`` maps a label to ``(owner, attribute)`` (a module's function or a
    class's method); inside the ``with`` block each is replaced by a wrapper
    that adds its inclusive time to ``seconds[label]`` (a recursive call is
    counted once), and everything is put back on exit. The wrappers cost a
    ``perf_counter`` pair per call.
    """

    def __init__(self, pieces: dict[str, tuple[Any, str]]) -> None:
        self.pieces = pieces
        self.seconds = {k: 0.0 for k in pieces}
        self.calls = {k: 0 for k in pieces}
        self._saved: list[tuple[Any, str, Any]] = []

    def _wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        depth = [0]

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if depth[0]:
                return fn(*args, **kwargs)
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] += time.perf_counter() - t0
                self.calls[label] += 1
                depth[0] -= 1

        return wrapper

    def __enter__(self) -> Stopwatch:
        for label, (owner, attr) in self.pieces.items():
            raw = inspect.getattr_static(owner, attr)
            if not inspect.isfunction(raw):
                raise TypeError(f"{label}: {owner!r}.{attr} is not a plain function")
            self._saved.append((owner, attr, raw))
            setattr(owner, attr, self._wrap(label, raw))
        return self

    def __exit__(self, *exc: Any) -> None:
        for owner, attr, raw in reversed(self._saved):
            setattr(owner, attr, raw)
        self._saved.clear()


def profile(fn: Callable[[], Any]) -> tuple[pstats.Stats, float]:
    """Run ``fn`` under :mod:`cProfile`; the statistics and the profiled wall time [s]."""
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    try:
        fn()
    finally:
        prof.disable()
    wall = time.perf_counter() - t0
    return pstats.Stats(prof), wall


def profile_time(stats: pstats.Stats, match: str | Iterable[str], own: bool = False) -> float:
    """Cumulative (or, with ``own``, own) time [s] of the profiled functions named by ``match``.

    A key with a colon names ``file:function`` exactly (``"simulation.py:_simulate_lockstep"``);
    one without is matched inside the function's name (a built-in's, say). NaN when
    no profiled function matches (a function renamed in the package, say).
    """
    keys = [match] if isinstance(match, str) else list(match)
    total, found = 0.0, False
    for (filename, _, name), (_, _, tt, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
        where = f"{Path(filename).name}:{name}"
        if any(where == k if ":" in k else k in name for k in keys):
            total += tt if own else ct
            found = True
    return total if found else float("nan")


#: The stages of the engine's loop, as profiled functions (cumulative times).
_STAGES = {
    "advance": ["integrator.py:advance"],
    "aba": ["integrator.py:_batch_aba"],
    "contacts_step": [
        "contacts.py:evaluate_only",
        "contacts.py:evaluate",
        "contacts.py:constant",
        "contacts.py:ramped",
        "contacts.py:several",
    ],
    "contacts_other": ["contacts.py:period", "contacts.py:at_sample"],
    "energy": ["energy.py:update"],
    "momentum": ["momentum.py:update"],
    "monitor_stage": ["simulation.py:update"],
    "sensors": ["sensors.py:measure"],
    "control": ["control.py:command"],
    "joint_torque": ["integrator.py:joint_torque"],
    "loop": ["simulation.py:_simulate_lockstep"],
    "total_energy": ["energy.py:total_energy"],
    "prepare": ["run.py:prepare_run"],
    "finish": ["run.py:finish_run"],
    "log_columns": ["columns.py:add_log_columns"],
    "momentum_columns": ["columns.py:add_momentum_columns"],
    "momentum_summary": ["momentum_evaluation.py:summarize_momentum"],
    "locate": ["identification.py:locate_contact"],
}


def engine_breakdown(stats: pstats.Stats) -> list[tuple[str, float]]:
    """The profiled time [s] of a batch run, stage by stage (the parts of a stage indented).

    The plant's ABA is the engine's call of Pinocchio's parallel ABA (a batch;
    in one run the integrator calls ``pin.aba`` inline and the step is one
    row); the rest of the step is the integrator's work around it (link
    torques, the step products); contacts are the contact torques inside the steps and at the
    samples; the loop's remainder is what :func:`_simulate_lockstep` does
    besides its stages (the log, the results, the total energy).
    """
    c = {k: profile_time(stats, v) for k, v in _STAGES.items()}
    for k in ("contacts_step", "contacts_other", "energy", "momentum", "sensors", "locate"):
        if c[k] != c[k]:  # a stage the run does not have
            c[k] = 0.0
    monitors = c["monitor_stage"]
    stages = c["advance"] + c["contacts_other"] + monitors + c["sensors"] + c["control"] + c["joint_torque"]
    post = c["finish"]
    if c["aba"] == c["aba"]:
        plant = [
            ("plant: Pinocchio's parallel ABA", c["aba"]),
            (
                "plant: the rest of the step (link torques, step products)",
                c["advance"] - c["aba"] - c["contacts_step"],
            ),
        ]
    else:  # one run: the integrator calls pin.aba itself, which the profiler does not time apart
        plant = [("plant: the steps, Pinocchio's ABA included", c["advance"] - c["contacts_step"])]
    return [
        *plant,
        ("contact torques (in the steps and at the samples)", c["contacts_step"] + c["contacts_other"]),
        ("monitors", monitors),
        ("  energy residuals (sigma)", c["energy"]),
        ("  momentum residuals (r, r_total)", c["momentum"]),
        ("  the monitor stage's own work (row selection, logs)", monitors - c["energy"] - c["momentum"]),
        ("sensors (noise)", c["sensors"]),
        ("controller (eq. 22)", c["control"]),
        ("joint torques K (theta - q)", c["joint_torque"]),
        ("the loop's remainder (log rows, results, total energy)", c["loop"] - stages),
        ("  total energy of the log", c["total_energy"]),
        ("set-up (prepare_run)", c["prepare"]),
        ("post-processing (finish_run)", post),
        ("  log columns (add_log_columns)", c["log_columns"]),
        ("  momentum columns (add_momentum_columns)", c["momentum_columns"]),
        ("  momentum summary (summarize_momentum)", c["momentum_summary"]),
        ("    of it: contact location (identification.locate_contact)", c["locate"]),
        ("  the rest of finish_run", post - c["log_columns"] - c["momentum_columns"] - c["momentum_summary"]),
    ]


def breakdown_table(
    sec: Section, stages: list[tuple[str, float]], wall: float, variants: int, periods: int
) -> None:
    """Add :func:`engine_breakdown`'s stages to ``sec`` as a table: seconds, per variant, per
    variant and control period, share of the profiled wall time ``wall``."""
    per = 1e6 / (variants * periods)
    rows = []
    for k, v in stages:
        label = "&nbsp;&nbsp;" * ((len(k) - len(k.lstrip())) // 2) + k.strip()
        if v != v:
            rows.append([label, "n/a", "n/a", "n/a", "n/a"])
        else:
            rows.append([label, f"{v:.2f}", f"{v / variants * 1e3:.2f}", f"{v * per:.2f}", f"{v / wall:.0%}"])
    sec.table(
        ["stage", "profiled [s]", "per variant [ms]", "per variant and control period [us]", "share"], rows
    )


def top_table(sec: Section, stats: pstats.Stats, count: int = 10) -> None:
    """Add the profile's ``count`` functions with the most time of their own to ``sec`` as a table."""
    sec.table(
        ["function", "calls", "own [s]", "cumulative [s]"],
        [[f"`{w}`", nc, f"{tt:.2f}", f"{ct:.2f}"] for w, nc, tt, ct in top_functions(stats, count)],
    )


def top_functions(stats: pstats.Stats, count: int = 10) -> list[tuple[str, int, float, float]]:
    """The ``count`` functions with the most time of their own: (where, calls, own [s], cumulative [s])."""
    rows = []
    for (filename, line, name), (_, nc, tt, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
        if filename == "~":
            where = name
        else:
            parts = Path(filename).parts
            pkg = "elasticjoint" if "elasticjoint" in parts else None
            tail = "/".join(parts[parts.index(pkg) :]) if pkg else Path(filename).name
            where = f"{tail}:{line}({name})"
        rows.append((where, nc, tt, ct))
    rows.sort(key=lambda r: -r[2])
    return rows[:count]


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
    info["load average at start"] = load_average()
    return info


def load_average() -> str:
    """The 1, 5 and 15 minute load averages (the other work on the machine)."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"
