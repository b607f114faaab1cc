"""The figure of an any-robot study: tool tip, energy residual against the true power, contact forces."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .figure import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..experiments.scenario_run import ScenarioRun

__all__ = ["plot_study"]


def plot_study(run: ScenarioRun, *, threshold: float | None = None, title: str | None = None) -> Figure:
    """A :class:`matplotlib.figure.Figure` of a run (e.g. of :func:`~elasticjoint.experiments.run_study`), no pyplot state.

    Three panels over time: the tool tip (desired dashed, actual solid); the
    energy residual ``sigma`` with the true external power ``dq^T tau_ext``
    it estimates, the threshold and the first detections; the contact forces.
    Contact intervals are shaded. Save it with ``fig.savefig(path)``.

    Args:
        run: the run (its log, scenario and contact summaries).
        threshold: the band drawn [W] (default: the scenario's threshold).
        title: the figure's title.
    """
    result = run.result
    eps = float(run.scenario.monitor.threshold if threshold is None else threshold)
    t = result.t
    cols = result.columns
    fig = new_figure((10, 8))
    ax_tip, ax_sig, ax_f = fig.subplots(3, 1, sharex=True, height_ratios=(1.0, 1.4, 0.8))
    for ax_name, color in zip("xyz", ("C0", "C1", "C2"), strict=True):
        if f"tip_{ax_name}" in cols:
            ax_tip.plot(t, cols[f"tip_d_{ax_name}"], "--", color=color, lw=1.0)
            ax_tip.plot(t, cols[f"tip_{ax_name}"], color=color, lw=1.2, label=ax_name)
    ax_tip.set_ylabel("tool tip [m]")
    ax_tip.legend(loc="best", ncols=3, fontsize=8, title="actual (solid), desired (dashed)", title_fontsize=8)
    power = np.einsum("ij,ij->i", result.dq, result.tau_ext)
    sigma = result.signals["sigma"]
    ax_sig.plot(t, power, color="0.6", lw=2.5, label=r"true $\dot q^T \tau_{ext}$")
    ax_sig.plot(t, sigma, color="C0", lw=1.0, label=r"energy residual $\sigma$ (eq. 13)")
    for level in (eps, -eps):
        ax_sig.axhline(level, color="C3", ls=":", lw=1.0)
    ax_sig.text(t[0], eps, f" threshold ±{eps:g} W", color="C3", va="bottom", fontsize=8)
    above = np.abs(sigma) > eps
    if above.any():
        ax_sig.fill_between(t, 0, 0.04, where=above, transform=ax_sig.get_xaxis_transform(),
                            color="C3", alpha=0.7, lw=0, label="|σ| > threshold: collision")
    ax_sig.set_ylabel("power [W]")
    for c in run.contacts:
        f = np.linalg.norm(np.stack([cols[f"contact_{c.label}_f{a}"] for a in "xyz"], axis=1), axis=1)
        ax_f.plot(t, f, lw=1.2, label=f"{c.label} ({c.link})")
        for ax in (ax_tip, ax_sig, ax_f):
            ax.axvspan(c.start, c.end, color="0.85", alpha=0.5, lw=0)
        ax_sig.text(0.5 * (c.start + c.end), 0.97, c.label, transform=ax_sig.get_xaxis_transform(),
                    ha="center", va="top", fontsize=8)
    first = [(c.first_detection, sigma[int(round((c.first_detection - t[0]) / result.control_period))])
             for c in run.contacts if c.detected]
    if first:
        ax_sig.plot(*zip(*first, strict=True), "v", color="C3", ms=6, ls="none", label="first detection")
    ax_sig.legend(loc="lower left", fontsize=8)
    ax_f.set_ylabel("|F_ext| [N]")
    ax_f.set_xlabel("t [s]")
    if run.contacts:
        ax_f.legend(loc="upper right", fontsize=8)
    for ax in (ax_tip, ax_sig, ax_f):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or f"{result.robot_name}: energy-residual collision detection")
    return fig
