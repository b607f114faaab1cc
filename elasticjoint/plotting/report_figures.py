"""Figures of the report's section 5 (Figs. 5-18) from :class:`~elasticjoint.experiments.ScenarioRun` objects.

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot (no display or backend needed; ``fig.savefig`` renders with Agg).
matplotlib is imported only when a function is called. :data:`FIGURES` maps
the report's figure numbers to the cases they need and :func:`write_figures`
writes them as PNG files.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..simulation.sensors import OriginalModelNoise
from .figure import DPI, figure_grid

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..experiments.scenario_run import ScenarioRun

__all__ = [
    "plot_overview",
    "plot_tool_tip",
    "plot_elastic_torque",
    "plot_friction_compare",
    "plot_friction_zoom",
    "measurements",
    "FIGURES",
    "FIGURE_FILES",
    "write_figures",
    "ZOOM_WINDOWS",
]

#: Fig. 18's windows around the ends of the four contacts [s].
ZOOM_WINDOWS: tuple[tuple[float, float], ...] = ((5.9, 6.4), (15.9, 16.4), (22.9, 23.4), (28.9, 29.4))
_SWEEP = ("friction-sweep-0.8", "friction-sweep-2", "friction-sweep-5", "friction-sweep-10")
_REPORT_LABEL = "report's friction sign"
_DETECTED = {
    "ls": "none",
    "marker": "|",
    "ms": 7,
    "mew": 0.5,
    "alpha": 0.4,
    "color": "tab:red",
    "gid": "detections",
}
_NOTE = {
    "ha": "left",
    "va": "top",
    "fontsize": 8,
    "color": "0.3",
    "bbox": {"fc": "white", "ec": "none", "pad": 1},
}


def _title(fig: Figure, run: ScenarioRun | None, number: int | None, what: str) -> None:
    head = f"Fig. {number}: " if number is not None else ""
    case = f" - {run.scenario.title} ({run.name})" if run is not None else ""
    fig.suptitle(f"{head}{what}{case}", fontsize=11)


def _phases(ax: Axes, run: ScenarioRun, letters: bool = True) -> None:
    """Light separators at the phase boundaries and the phase letters above their intervals."""
    t = run.result.t
    t0, t1 = float(t[0]), float(t[-1])
    for ph in run.scenario.phases:
        if ph.start >= t1 or ph.end <= t0:
            continue  # phase outside the data
        if ph.start > t0:
            ax.axvline(ph.start, color="0.8", lw=0.8, zorder=0)
        if letters:
            mid = 0.5 * (max(ph.start, t0) + min(ph.end, t1))
            ours = ph.named_by != "report"  # this project's labels in grey italics
            style = {"fontstyle": "italic" if ours else "normal", "color": "0.5" if ours else "0.2"}
            style.update(transform=ax.get_xaxis_transform(), ha="center", va="bottom")
            ax.text(mid, 1.01, ph.letter, **style)


def _eps_band(ax: Axes, eps: float) -> None:
    ax.axhspan(-eps, eps, color="tab:green", alpha=0.12, lw=0, gid="eps_band", label=f"±ε_σ = ±{eps:g} W")
    for y in (-eps, eps):
        ax.axhline(y, color="darkgreen", lw=1.0, ls=":", zorder=4, gid="eps")


def _sigma(
    ax: Axes, run: ScenarioRun, mask: np.ndarray | None = None, detections: bool = True, report: bool = True
) -> None:
    """sigma [W] (and sigma_report dashed), the eps band and the samples above it."""
    res, eps = run.result, run.scenario.monitor.threshold
    m = slice(None) if mask is None else mask
    t, sigma = res.t[m], np.asarray(res.signals["sigma"])[m]
    has_report = report and "sigma_report" in res.signals
    _eps_band(ax, eps)
    label = "σ (physical friction sign)" if has_report else "σ"
    ax.plot(t, sigma, color="tab:blue", lw=1.0, gid="sigma", label=label)
    if has_report:
        rep = np.asarray(res.signals["sigma_report"])[m]
        ax.plot(t, rep, color="tab:orange", lw=1.0, ls="--", gid="sigma_report", label=_REPORT_LABEL)
    if detections:
        hit = t[np.abs(sigma) > eps]  # markers keep a pixel size: lone samples stay visible
        y = np.full(hit.size, 0.025)
        ax.plot(hit, y, transform=ax.get_xaxis_transform(), label="detected (|σ| > ε_σ)", **_DETECTED)
    ax.set_ylabel("σ [W]")


def _legend(ax: Axes, title: str | None = None) -> None:
    """The legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title=title, title_fontsize=8)


def _number(run: ScenarioRun, number: int | None, which: int) -> int | None:
    figs = run.scenario.figures
    return number if number is not None else (figs[which] if figs else None)


def plot_overview(run: ScenarioRun, number: int | None = None) -> Figure:
    """The case's summary (Figs. 5, 7, 9, 11, 13-16): contact forces and the energy residual.

    Args:
        run: a scenario run.
        number: the report's figure number for the title (default: the case's first figure).

    Returns:
        A Figure with two axes: |F_ext| per contact [N]; sigma [W] with the
        +-eps band, the phases and the detections (sigma_report dashed if logged).
    """
    fig, axes = figure_grid(2, 1, sharex=True)
    ax_f, ax_s = axes[:, 0]
    res = run.result
    for c in run.scenario.contacts:
        f = np.stack([res.columns[f"contact_{c.label}_f{a}"] for a in "xyz"], axis=1)
        ax_f.plot(res.t, np.linalg.norm(f, axis=1), lw=1.2, label=f"{c.label}: {c.link}")
    ax_f.set_ylabel("|F_ext| [N]")
    _legend(ax_f, title="contacts")
    _phases(ax_f, run)
    _sigma(ax_s, run)
    _phases(ax_s, run, letters=False)
    _legend(ax_s)
    ax_s.set_xlabel("t [s]")
    ax_s.set_xlim(res.t[0], res.t[-1])
    _title(fig, run, _number(run, number, 0), "external forces and energy residual")
    return fig


def measurements(run: ScenarioRun) -> dict[str, np.ndarray]:
    """What the sensors reported at each logged sample: q, dq, theta, dtheta, tau_J (N, n).

    The run's :class:`~elasticjoint.simulation.sensors.SensorModel` is replayed on the
    logged true states with a fresh reader; since ``simulate`` reads the
    sensors once per logged sample in order, this gives the same noise draws.
    """
    res = run.result
    reader = run.scenario.sensors.reader()
    rows = [
        reader.measure(float(res.t[k]), res.q[k], res.dq[k], res.theta[k], res.dtheta[k], res.tau_J[k])
        for k in range(res.t.size)
    ]
    return {k: np.array([getattr(m, k) for m in rows]) for k in ("q", "dq", "theta", "dtheta", "tau_J")}


def _stiffness(run: ScenarioRun) -> np.ndarray:
    """The plant's joint stiffness K_J [Nm/rad] (n,)."""
    from ..model.loading import load_robot
    from ..model.robot import ElasticRobot

    robot = run.scenario.robot
    return (robot if isinstance(robot, ElasticRobot) else load_robot(robot)).joint_stiffness


def _measured_tip(run: ScenarioRun) -> tuple[np.ndarray, np.ndarray]:
    from ..model.loading import load_robot

    robot = load_robot(run.result.robot_name)
    meas = measurements(run)
    pos = np.array([robot.point_position(q) for q in meas["q"]])
    vel = np.array([robot.point_jacobian(q) @ dq for q, dq in zip(meas["q"], meas["dq"], strict=True)])
    return pos, vel


def plot_tool_tip(run: ScenarioRun, number: int | None = None, measured: bool | None = None) -> Figure:
    """Tool-tip position and velocity, actual vs desired (Figs. 6, 8), a 2x3 grid.

    Args:
        run: a scenario run.
        number: the report's figure number (default: the case's last figure).
        measured: also draw the tip as the noisy encoders see it (default: when
            the run's sensors are noisy; needs the robot, loaded by name).

    Returns:
        A Figure with six axes: x, y, z [m] (top) and v_x, v_y, v_z [m/s] (bottom).
    """
    fig, axes = figure_grid(2, 3, sharex=True)
    res, cols = run.result, run.result.columns
    if measured is None:
        measured = not run.scenario.sensors.is_ideal
    seen = _measured_tip(run) if measured else None
    for i, a in enumerate("xyz"):
        for row, (act, des, unit, name) in enumerate(
            ((f"tip_{a}", f"tip_d_{a}", "m", a), (f"tip_v_{a}", f"tip_vd_{a}", "m/s", f"v_{a}"))
        ):
            ax = axes[row, i]
            if seen is not None:
                style = {"color": "tab:orange", "lw": 0.5, "alpha": 0.8, "zorder": 3}
                ax.plot(res.t, seen[row][:, i], label="measured (encoders)", **style)
            ax.plot(res.t, cols[act], color="tab:blue", lw=1.2, label="actual")
            ax.plot(res.t, cols[des], color="k", lw=1.0, ls="--", label="desired")
            ax.set_ylabel(f"{name} [{unit}]")
            _phases(ax, run, letters=row == 0)
            if row == 1:
                ax.set_xlabel("t [s]")
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[0, 0].set_xlim(res.t[0], res.t[-1])
    _title(fig, run, _number(run, number, -1), "tool-tip position and velocity")
    return fig


def plot_elastic_torque(run: ScenarioRun, number: int | None = None) -> Figure:
    """Elastic joint torques and the energy residual (Figs. 10, 12).

    With noisy torque sensors the sensors' reading is drawn (what the residual
    sees), with the true torque as a thin black line.

    Returns:
        A Figure with two axes: tau_J per joint [Nm]; sigma [W].
    """
    fig, axes = figure_grid(2, 1, sharex=True)
    ax_j, ax_s = axes[:, 0]
    res = run.result
    gamma = run.scenario.sensors.torque
    in_plant = isinstance(run.scenario.sensors, OriginalModelNoise)
    if in_plant:  # the noise is in the plant's torque itself: draw it against K_J (theta - q)
        shown = res.tau_J
        reference, ref_label = np.asarray(res.theta - res.q) * _stiffness(run), "K_J (θ - q), no noise"
    else:
        shown = measurements(run)["tau_J"] if gamma > 0 else res.tau_J
        reference, ref_label = res.tau_J, "true τ_J"
    for j, name in enumerate(res.joint_names):
        ax_j.plot(res.t, shown[:, j], lw=0.8, label=f"τ_J,{j + 1} ({name})")
    if gamma > 0:
        for j in range(res.n):
            ax_j.plot(res.t, reference[:, j], color="k", lw=0.5, label=ref_label if j == 0 else None)
    ax_j.set_ylabel("τ_J [Nm]")
    where = "in the plant (report's model)" if in_plant else "torque sensors"
    _legend(ax_j, title=f"{where},\nγ = {gamma:g}" if gamma > 0 else None)
    _phases(ax_j, run)
    _sigma(ax_s, run)
    _phases(ax_s, run, letters=False)
    _legend(ax_s)
    ax_s.set_xlabel("t [s]")
    ax_s.set_xlim(res.t[0], res.t[-1])
    _title(fig, run, _number(run, number, -1), "elastic joint torque and energy residual")
    return fig


def plot_friction_compare(runs: Sequence[ScenarioRun], number: int | None = 17) -> Figure:
    """sigma of the friction-sweep runs side by side, same y scale (Fig. 17), a 2x2 grid.

    Args:
        runs: up to four runs (the four values of D_v).
        number: the report's figure number.
    """
    if not 1 <= len(runs) <= 4:
        raise ParameterError("runs", len(runs), "plot_friction_compare takes 1 to 4 runs")
    fig, axes = figure_grid(2, 2, sharex=True, sharey=True)
    for ax, run in zip(axes.flat, runs, strict=False):
        _sigma(ax, run)
        _phases(ax, run)
        ax.set_title(f"D_v = {run.scenario.plant_friction:g} Nms/rad", fontsize=10, pad=14)
        ax.set_xlim(run.result.t[0], run.result.t[-1])
    for ax in axes.flat[len(runs) :]:
        ax.set_visible(False)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(loc="upper right", fontsize=7)
    _title(fig, None, number, "energy residual for four viscous friction coefficients (same scale)")
    return fig


def plot_friction_zoom(
    run_low: ScenarioRun,
    run_high: ScenarioRun,
    number: int | None = 18,
    windows: Iterable[tuple[float, float]] = ZOOM_WINDOWS,
) -> Figure:
    """sigma around the ends of the contacts for a low and a high D_v (Fig. 18).

    Rows are the windows, columns the two runs (left low, right high, as in the
    report); each axis shows the physical residual and the report's sign, so
    that one sees the fluctuation after a contact grow with D_v only in the latter.

    Returns:
        A Figure with ``len(windows) x 2`` axes; rows share their y scale.
    """
    windows = tuple(windows)
    fig, axes = figure_grid(len(windows), 2, sharey="row")
    for col, run in enumerate((run_low, run_high)):
        t = run.result.t
        for row, (a, b) in enumerate(windows):
            ax = axes[row, col]
            m = (t >= a) & (t <= b)
            if not m.any():
                ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", color="0.5")
                continue
            _sigma(ax, run, mask=m, detections=False)
            for c in run.scenario.contacts:
                if a <= c.end <= b:
                    ax.axvline(c.end, color="0.6", lw=0.8, zorder=0)
                    ax.text(c.end, 1.0, f" end of {c.label}", transform=ax.get_xaxis_transform(), **_NOTE)
            ax.set_xlim(a, b)
            ax.set_ylabel("σ [W]", fontsize=8)
            if row == 0:
                ax.set_title(f"D_v = {run.scenario.plant_friction:g} Nms/rad", fontsize=10)
        axes[-1, col].set_xlabel("t [s]")
    handles, labels = axes[0, 1].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=8)
    _title(fig, None, number, "residual after the contacts end, low vs high viscous friction")
    return fig


def _one(plot: Callable[..., Figure], name: str, number: int) -> Callable[[Mapping[str, Any]], Figure]:
    return lambda runs: plot(runs[name], number=number)


_SINGLE = (  # number, file stem, plot function, case
    (5, "fig05_ideal", plot_overview, "ideal"),
    (6, "fig06_ideal_tool_tip", plot_tool_tip, "ideal"),
    (7, "fig07_encoder_noise", plot_overview, "encoder-noise"),
    (8, "fig08_encoder_noise_tool_tip", plot_tool_tip, "encoder-noise"),
    (9, "fig09_torque_noise", plot_overview, "torque-noise"),
    (10, "fig10_torque_noise_elastic_torque", plot_elastic_torque, "torque-noise"),
    (11, "fig11_no_friction_model", plot_overview, "no-friction-model"),
    (12, "fig12_no_friction_model_elastic_torque", plot_elastic_torque, "no-friction-model"),
    (13, "fig13_friction_0_8", plot_overview, _SWEEP[0]),
    (14, "fig14_friction_2", plot_overview, _SWEEP[1]),
    (15, "fig15_friction_5", plot_overview, _SWEEP[2]),
    (16, "fig16_friction_10", plot_overview, _SWEEP[3]),
)

#: The same figures for the cases that follow the report's own noise model, beside the report's:
#: (number, file stem, plot function, case).
_ORIGINAL = (
    (7, "fig07_encoder_noise_original", plot_overview, "encoder-noise-original"),
    (8, "fig08_encoder_noise_original_tool_tip", plot_tool_tip, "encoder-noise-original"),
    (9, "fig09_torque_noise_original", plot_overview, "torque-noise-original"),
    (10, "fig10_torque_noise_original_elastic_torque", plot_elastic_torque, "torque-noise-original"),
)

#: The report's figures: number -> (file stem, cases needed, runs_by_name -> Figure).
FIGURES: dict[int, tuple[str, tuple[str, ...], Callable[[Mapping[str, ScenarioRun]], Figure]]] = {
    **{n: (stem, (case,), _one(plot, case, n)) for n, stem, plot, case in _SINGLE},
    17: ("fig17_friction_compare", _SWEEP, lambda r: plot_friction_compare([r[n] for n in _SWEEP])),
    18: ("fig18_friction_compare", _SWEEP[::3], lambda r: plot_friction_zoom(*(r[n] for n in _SWEEP[::3]))),
}


#: Per figure number, the same figure for the cases of the report's own noise model.
ORIGINAL_FIGURES: dict[int, tuple[str, tuple[str, ...], Callable[[Mapping[str, ScenarioRun]], Figure]]] = {
    n: (stem, (case,), _one(plot, case, n)) for n, stem, plot, case in _ORIGINAL
}

#: The files :func:`write_figures` and ``reproduce`` write, in figure order (the momentum figure last).
FIGURE_FILES: tuple[str, ...] = (
    *(stem for n in sorted(FIGURES) for stem in (FIGURES[n][0], *([ORIGINAL_FIGURES[n][0]] if n in ORIGINAL_FIGURES else []))),
    "momentum-ideal",
)


def write_figures(
    runs_by_name: Mapping[str, ScenarioRun], out_dir: str | Path, numbers: Iterable[int] | None = None
) -> list[Path]:
    """Write as PNG every figure (of ``numbers``, default all) whose cases are all in ``runs_by_name``.

    A number also writes the same figure for the cases of the report's own
    noise model (:data:`ORIGINAL_FIGURES`) when their runs are given.
    Figures whose cases are missing are skipped. The figures are built without
    pyplot, so nothing stays registered after saving.

    Args:
        runs_by_name: runs keyed by case name.
        out_dir: the directory (created if needed).
        numbers: the report's figure numbers to write.

    Returns:
        The paths written, in figure order.

    Raises:
        ParameterError: a number is not one of :data:`FIGURES`.
    """
    wanted = sorted(FIGURES) if numbers is None else sorted(set(numbers))
    unknown = [n for n in wanted if n not in FIGURES]
    if unknown:
        raise ParameterError("numbers", unknown, f"no such figure; known: {sorted(FIGURES)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for n in wanted:
        for stem, names, build in (FIGURES[n], *([ORIGINAL_FIGURES[n]] if n in ORIGINAL_FIGURES else [])):
            if not all(name in runs_by_name for name in names):
                continue
            fig = build(runs_by_name)
            path = out / f"{stem}.png"
            fig.savefig(path, dpi=DPI)
            fig.clear()
            written.append(path)
    return written
