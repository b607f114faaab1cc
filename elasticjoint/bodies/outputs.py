"""What the body-contact case writes: figures, replays, the table of peak forces and verdicts."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..experiments.scenario_run import ScenarioRun
from .reactions import STATES

__all__ = ["write_body_figures", "write_body_replay", "body_contact_table"]

#: Contact force against time, one panel per scenario, one line per reaction.
FIGURE_FORCES = "body_contact_force.png"
#: Peak force against the permissible force, per scenario and reaction.
FIGURE_PEAKS = "body_contact_peaks.png"

_COLORS = {"none": "#444444", "stop": "#1f77b4", "reflex": "#2ca02c", "float": "#ff7f0e", "retract": "#9467bd"}


def write_body_figures(runs: Sequence[ScenarioRun], out: Path) -> list[Path]:
    """Write :data:`FIGURE_FORCES` and :data:`FIGURE_PEAKS` into ``out``; return their paths."""
    from ..plotting.figure import figure_grid

    out.mkdir(parents=True, exist_ok=True)
    names = list(dict.fromkeys(r.scenario.name for r in runs))
    fig, axes = figure_grid(len(names), 1, figsize=(8, 2.6 * len(names)), layout="tight")
    for ax, name in zip(axes[:, 0], names, strict=True):
        mine = [r for r in runs if r.scenario.name == name]
        starts = [r.body.contact.stats[0].first_contact for r in mine if r.body.contact.stats[0].first_contact is not None]
        t0 = min(starts) if starts else 0.0
        for r in mine:
            f = r.result.signals["body"][:, 0]
            ax.plot(r.result.t - t0, f, color=_COLORS.get(r.scenario.reaction), lw=1.2, label=r.scenario.reaction)
        limit = mine[0].scenario.body.permissible_force
        ax.axhline(limit, color="red", ls="--", lw=1, label=f"permissible {limit:g} N")
        ax.set_xlim(-0.05, 1.5)
        ax.set_title(mine[0].scenario.title, fontsize=9)
        ax.set_ylabel("contact force [N]")
        ax.legend(fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time after the first contact [s]")
    p1 = out / FIGURE_FORCES
    fig.savefig(p1, dpi=120)

    fig, grid = figure_grid(1, 1, figsize=(9, 3.6), layout="tight")
    ax = grid[0, 0]
    labels, x = [], 0.0
    for name in names:
        mine = [r for r in runs if r.scenario.name == name]
        limit = mine[0].scenario.body.permissible_force
        x0 = x
        for r in mine:
            peak = r.body.contact.stats[0].peak_force
            ax.bar(x, peak, color=_COLORS.get(r.scenario.reaction), width=0.8)
            labels.append((x, r.scenario.reaction))
            x += 1.0
        ax.hlines(limit, x0 - 0.4, x - 0.6, color="red", ls="--", lw=1.2)
        region = mine[0].scenario.body.region.name  # type: ignore[union-attr]
        ax.text(0.5 * (x0 + x - 1.0), limit, f"{name}\n{region} {mine[0].scenario.contact_kind}: {limit:g} N",
                ha="center", va="bottom", fontsize=7)
        x += 0.8
    ax.set_xticks([p for p, _ in labels], [lab for _, lab in labels], rotation=60, fontsize=7)
    ax.set_yscale("log")
    ax.set_ylabel("peak contact force [N]")
    ax.set_title("Peak force per reaction against the region's permissible force (ISO/TS 15066)", fontsize=9)
    p2 = out / FIGURE_PEAKS
    fig.savefig(p2, dpi=120)
    return [p1, p2]


def _body_poses(run: ScenarioRun) -> list[tuple[str, Any, int, np.ndarray]]:
    sig = run.result.signals["body"].reshape(run.result.t.size, len(run.scenario.bodies), -1)
    out = []
    for j, obs in enumerate(run.scenario.bodies):
        poses = np.tile(np.eye(4), (run.result.t.size, 1, 1))
        poses[:, :3, :3] = obs.rotation
        poses[:, :3, 3] = sig[:, j, 7:10]
        out.append((obs.name, obs.shape, obs.color, poses))
    return out


def write_body_replay(run: ScenarioRun, html_path: Path, fps: float = 30.0) -> Path:
    """A self-contained HTML replay: the robot, the bodies, the contact force and the reaction state."""
    from ..viz.data import ReplayData
    from ..viz.geometry import intervals
    from ..viz.replay import write_replay

    res = run.result
    sig = res.signals["body"].reshape(res.t.size, len(run.scenario.bodies), -1)
    contacts = {
        f"{obs.name}": (np.ascontiguousarray(sig[:, j, 4:7]), np.ascontiguousarray(-sig[:, j, 1:4]))
        for j, obs in enumerate(run.scenario.bodies)
    }
    reaction = res.signals["reaction"]
    state = reaction[:, 0].astype(int)
    labels = {
        f"{run.scenario.reaction}: {STATES[s]}": intervals(res.t, state == s) for s in range(len(STATES)) if np.any(state == s)
    }
    model, data = run.body.robot.model, run.body.robot.model.createData()
    fid = run.body.robot.frame_id(run.body.robot.tip_frame)
    tip = np.empty((res.t.size, 3))
    for k in range(res.t.size):
        pin.framesForwardKinematics(model, data, res.q[k])
        tip[k] = data.oMf[fid].translation
    rdata = ReplayData(
        t=res.t, q=res.q, detected=reaction[:, 1] > 0.5, tip=tip, contacts=contacts,
        robot_name=run.body.robot.name, title=f"{run.scenario.name} / {run.scenario.reaction}",
        bodies=_body_poses(run), labels=labels,
    )
    return write_replay(rdata, html_path, robot=run.body.robot, fps=fps)


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def body_contact_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The ``"body_contact"`` rows as a Markdown table: peak forces, delays and verdicts."""
    head = (
        "| scenario | reaction | region | kind | peak [N] | limit [N] | within | detection delay [ms] "
        "| reaction [ms] | duration [s] | energy [J] | impact bound [N] | classified as |\n"
        "|---|---|---|---|---:|---:|---|---:|---:|---:|---:|---:|---|\n"
    )
    lines = []
    for r in rows:
        delay = None if r["detection_time"] is None else 1e3 * r["detection_time"]
        react = None if r["reaction_time"] is None else 1e3 * r["reaction_time"]
        lines.append(
            f"| {r['scenario']} | {r['reaction']} | {r['body_region']} | {r['contact_kind']} "
            f"| {r['peak_force']:.1f} | {r['permissible_force']:.0f} | {'yes' if r['within_limit'] else 'no'} "
            f"| {_fmt(delay, '.1f')} | {_fmt(react, '.1f')} | {r['contact_duration']:.3f} "
            f"| {r['energy_transferred']:.4f} | {_fmt(r.get('impact_bound'), '.1f')} | {r['classified_as'] or '-'} |"
        )
    return head + "\n".join(lines) + "\n"
