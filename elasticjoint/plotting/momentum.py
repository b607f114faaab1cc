"""The energy residual beside the momentum residual, phase by phase (a figure beyond the report).

:func:`plot_sigma_and_momentum` draws, for each phase with a contact (B, D,
F, G), the energy residual ``sigma`` with its band ``+-eps_sigma`` (top row),
the components ``r_1 .. r_n`` with their thresholds ``+-eps_j`` (middle row)
and the isolated link (bottom row), over the phase plus a margin on each
side; the samples where each detector fires are shaded. The figure is a
:class:`matplotlib.figure.Figure` built without pyplot (``fig.savefig``
renders with Agg); matplotlib is imported when the function is called.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..detection.events import mask_runs
from ..errors import ParameterError
from .figure import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..experiments.scenario_run import ScenarioRun

__all__ = ["plot_sigma_and_momentum", "write_momentum_figure"]

#: Time shown before and after each contact phase [s].
MARGIN = 0.5
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")


def _shade(ax: Any, t: np.ndarray, mask: np.ndarray, color: str) -> None:
    for i0, i1 in mask_runs(mask):
        ax.axvspan(t[i0], t[i1], color=color, alpha=0.15, lw=0, zorder=0)


def plot_sigma_and_momentum(run: ScenarioRun, margin: float = MARGIN) -> Figure:
    """sigma and the components of r side by side for each contact phase of a run.

    Args:
        run: a :class:`~elasticjoint.experiments.ScenarioRun` that logged ``sigma`` and ``r``.
        margin: time shown before and after each phase [s].

    Raises:
        ParameterError: the run has no momentum residual ``r``.
    """
    from ..detection.isolation import isolate_series

    res = run.result
    if "r" not in res.signals:
        raise ParameterError("run", run.name, "has no momentum residual 'r' (monitor.momentum.enabled)")
    s = run.scenario
    t = res.t
    sigma = np.asarray(res.signals["sigma"])
    r = np.asarray(res.signals["r"])
    n = r.shape[1]
    eps_sigma = s.monitor.threshold
    eps = s.monitor.momentum.threshold_array(n)
    iso = isolate_series(r, eps)
    above_r = (np.abs(r) > eps).any(axis=1)
    above_s = np.abs(sigma) > eps_sigma
    phases = [p for p in s.phases if p.contact and p.start < t[-1]]
    if not phases:
        phases = list(s.phases)[:1]
    fig = new_figure((max(6.0, 3.2 * len(phases)), 7.5))
    axes = fig.subplots(3, len(phases), squeeze=False, sharex="col", gridspec_kw={"height_ratios": [3, 3, 1.2]})
    contacts = run.momentum.contacts if run.momentum is not None else {}
    for col, ph in enumerate(phases):
        lo, hi = max(float(t[0]), ph.start - margin), min(float(t[-1]), ph.end + margin)
        m = (t >= lo) & (t <= hi)
        tt = t[m]
        ax_s, ax_r, ax_i = axes[0, col], axes[1, col], axes[2, col]
        for ax in (ax_s, ax_r, ax_i):
            ax.axvline(ph.start, color="0.6", lw=0.8, ls=":")
            ax.axvline(ph.end, color="0.6", lw=0.8, ls=":")
            ax.grid(True, lw=0.3, alpha=0.5)
        _shade(ax_s, tt, above_s[m], "tab:red")
        ax_s.plot(tt, sigma[m], color="k", lw=1.0, label="sigma")
        ax_s.axhline(eps_sigma, color="tab:red", lw=0.8, ls="--")
        ax_s.axhline(-eps_sigma, color="tab:red", lw=0.8, ls="--", label=f"+-eps = {eps_sigma:g} W")
        _shade(ax_r, tt, above_r[m], "tab:green")
        for j in range(n):
            c = _COLORS[j % len(_COLORS)]
            ax_r.plot(tt, r[m, j], color=c, lw=1.0, label=f"r_{j + 1}")
            ax_r.axhline(eps[j], color=c, lw=0.6, ls="--")
            ax_r.axhline(-eps[j], color=c, lw=0.6, ls="--")
        ax_i.step(tt, iso[m], where="post", color="k", lw=1.0)
        ax_i.set_ylim(-0.3, n + 0.3)
        ax_i.set_yticks(range(n + 1))
        info = contacts.get(ph.contact, {})
        energy_hit = ph.letter in run.phases and run.phases[ph.letter].detected
        head = f"{ph.letter}: sigma {'detects' if energy_hit else 'misses'}, r {'detects' if info.get('detected') else 'misses'}"
        if info.get("isolated_link"):
            head += f"\nisolated link {info['isolated_link']} (struck: {info.get('expected_link')})"
        ax_s.set_title(head, fontsize=9)
        ax_i.set_xlabel("t [s]")
        if col == 0:
            ax_s.set_ylabel("sigma [W]")
            ax_r.set_ylabel("r [Nm]")
            ax_i.set_ylabel("isolated link")
            ax_s.legend(fontsize=7, loc="upper left")
            ax_r.legend(fontsize=7, loc="upper left", ncol=min(n, 4))
    fig.suptitle(
        f"Energy residual and momentum residual, phase by phase - {s.title} ({run.name}); "
        f"K_I = {', '.join(f'{g:g}' for g in np.atleast_1d(np.asarray(s.monitor.momentum.gain, dtype=float)))} 1/s",
        fontsize=10,
    )
    return fig


def write_momentum_figure(run: ScenarioRun, out_dir: str | Path, dpi: int = 110) -> Path:
    """Write :func:`plot_sigma_and_momentum` of ``run`` as ``momentum-<case>.png`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"momentum-{run.name}.png"
    plot_sigma_and_momentum(run).savefig(path, dpi=dpi)
    return path
