"""A campaign's figures and Markdown report: ROC curves, delay distributions, the tables.

:func:`write_outputs` writes, into the campaign's directory, ``roc.png``
(detection probability against false alarms per hour, every detector's
thresholds scaled together, the calibrated point marked), ``delays.png``
(the detection delays of each detector, by contact profile) and
``summary.md`` (:func:`campaign_markdown`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .evaluation import breakdown, roc, summarize

if TYPE_CHECKING:
    from .runner import CampaignResult

__all__ = ["write_outputs", "campaign_markdown", "plot_roc", "plot_delays"]


def magnitude_bins(low: float, high: float, count: int = 3) -> list[float]:
    """Equal bins of the contact magnitude range [N], rounded edges."""
    edges = np.linspace(low, high, count + 1)
    return [float(f"{e:.3g}") for e in edges]


def plot_roc(rows: pd.DataFrame, path: str | Path, title: str = "") -> None:
    """ROC curves of every detector to ``path`` (PNG)."""
    from ..plotting.figure import figure_grid

    curve = roc(rows)
    fig, grid = figure_grid(1, 1, figsize=(6.4, 4.4), layout="tight")
    ax = grid[0, 0]
    for det, g in curve.groupby("detector", sort=False):
        fa = g["false_alarms_per_hour"].to_numpy()
        floor = 0.5 / max(float(rows.loc[rows["detector"] == det, "quiet_time"].sum()) / 3600.0, 1e-9)
        line = ax.semilogx(np.maximum(fa, floor), g["detection_probability"], label=det)[0]
        at = g.iloc[int(np.argmin(np.abs(np.log(g["scale"]))))]
        ax.plot(max(at["false_alarms_per_hour"], floor), at["detection_probability"], "o", color=line.get_color())
    ax.set_xlabel("false alarms per hour (collision-free windows; zero drawn at half a count)")
    ax.set_ylabel("detection probability")
    ax.set_ylim(0.0, 1.02)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="detector (dot: calibrated)", fontsize=8)
    ax.set_title(title or "ROC: all thresholds scaled together", fontsize=10)
    fig.savefig(path, dpi=120)


def plot_delays(rows: pd.DataFrame, path: str | Path, title: str = "") -> None:
    """Detection delays [ms] per detector and profile to ``path`` (PNG)."""
    from ..plotting.figure import figure_grid

    contacts = rows[(rows["contact"] != "") & rows["detected"].fillna(False).astype(bool)]
    detectors = list(dict.fromkeys(rows["detector"]))
    profiles = [p for p in ("step", "ramp", "pulse") if p in set(contacts["profile"])]
    fig, grid = figure_grid(1, 1, figsize=(6.4, 4.4), layout="tight")
    ax = grid[0, 0]
    width = 0.8 / max(len(profiles), 1)
    for j, prof in enumerate(profiles):
        data = [1e3 * contacts.loc[(contacts["detector"] == d) & (contacts["profile"] == prof), "delay"].to_numpy()
                for d in detectors]
        pos = np.arange(len(detectors)) + (j - (len(profiles) - 1) / 2) * width
        keep = [i for i, x in enumerate(data) if x.size]
        if keep:
            bp = ax.boxplot([data[i] for i in keep], positions=pos[keep], widths=width * 0.9, whis=(5, 95),
                            showfliers=False, patch_artist=True)
            for box in bp["boxes"]:
                box.set_facecolor(f"C{j}")
                box.set_alpha(0.6)
            ax.plot([], [], "s", color=f"C{j}", alpha=0.6, label=prof)
    ax.set_xticks(np.arange(len(detectors)), detectors)
    ax.set_yscale("log")
    ax.set_ylabel("detection delay [ms] (box: quartiles, whiskers: 5-95 %)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(title="profile", fontsize=8)
    ax.set_title(title or "Detection delays at the calibrated thresholds", fontsize=10)
    fig.savefig(path, dpi=120)


def markdown_text(text: Any) -> str:
    """``text`` as literal Markdown text: a link name or a robot's name from a URDF (or a path given on
    the command line) can hold ``<``, ``&`` or ``|``, which a Markdown viewer would read as HTML or as a
    table's column break."""
    out = str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return out.replace("|", "\\|").replace("\n", " ").replace("\r", " ")


def _fmt(x: Any, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, (float, np.floating)):
        return format(float(x), spec)
    return markdown_text(x)


def _threshold_text(entry: Any) -> str:
    if isinstance(entry, dict):
        return "; ".join(f"{k}: {_threshold_text(v)}" for k, v in entry.items())
    if isinstance(entry, list):
        return "[" + ", ".join(_fmt(x) for x in entry) + "]"
    return _fmt(entry)


def table(df: pd.DataFrame, columns: list[tuple[str, str, str]]) -> str:
    """A Markdown table of ``df``'s columns (key, header, format)."""
    lines = ["| " + " | ".join(markdown_text(h) for _, h, _ in columns) + " |", "|" + "---|" * len(columns)]
    for _, row in df.iterrows():
        cells = []
        for key, _, spec in columns:
            v = row[key]
            if spec == "ms":
                cells.append(_fmt(1e3 * v if isinstance(v, (int, float, np.floating)) else v, ".1f"))
            elif spec == "%":
                cells.append("-" if pd.isna(v) else f"{100 * float(v):.1f} %")
            else:
                cells.append(_fmt(v, spec) if spec else _fmt(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


SUMMARY_COLUMNS = [
    ("detector", "detector", ""), ("contacts", "contacts", ""), ("detection_probability", "detected", "%"),
    ("delay_median", "delay median [ms]", "ms"), ("delay_p95", "delay p95 [ms]", "ms"),
    ("false_alarms", "false alarms", ""), ("quiet_hours", "quiet time [h]", ".3g"),
    ("false_alarms_per_hour", "false alarms / h", ".3g"), ("isolation_accuracy", "isolation correct", "%"),
    ("identification_error", "identification error (median)", "%"),
]


def calibration_table(cal: Any) -> str:
    d = cal.to_dict()
    from .threshold_calibration import METHODS

    lines = ["| detector | thresholds | 90 % interval | level from | windows per alarming run | "
             "fitted false alarms / h | windows above in calibration data |",
             "|---|---|---|---|---|---|---|"]
    for name, e in d["detectors"].items():
        lines.append(f"| {markdown_text(name)} | {_threshold_text(e['threshold'])} | {_threshold_text(e['ci'][0])} .. "
                     f"{_threshold_text(e['ci'][1])} | {METHODS.get(e['method'], e['method'])} | "
                     f"{e['cluster_size']:.2g} | {_fmt(e['false_alarms_per_hour'])} | {e['observed_false_alarms']} |")
    return "\n".join(lines)


def campaign_markdown(result: CampaignResult, heading: str = "#", figures: str = "") -> str:
    """The campaign's Markdown: settings, thresholds, results by detector, size, link and profile."""
    c, cal, rows = result.config, result.calibration, result.rows
    h = heading
    n_free = int(rows.loc[rows["twin"], "run"].nunique()) if len(rows) else 0
    parts = [
        f"{h} Campaign: {markdown_text(c.robot)}, case {markdown_text(c.case)}",
        "",
        f"{c.runs} motions of {c.duration:g} s (seed {c.seed}, motion: {c.motion_kind}); contacts: {c.contacts}"
        + (f", {c.contacts_per_run} per run, {c.magnitude[0]:g}-{c.magnitude[1]:g} N, profiles {', '.join(c.profiles)}"
           f" (pulses {1e3 * c.pulse_duration[0]:g}-{1e3 * c.pulse_duration[1]:g} ms, steps and ramps "
           f"{c.hold_duration[0]:g}-{c.hold_duration[1]:g} s), each with its collision-free twin" if c.contacts == "random" else "")
        + f". {n_free} collision-free runs; false alarms are counted in windows of {1e3 * c.window:g} ms outside "
        f"the contacts and {c.settle:g} s after each (a contact counts as detected by an alarm up to "
        f"{1e3 * c.detect_after:g} ms after its end).",
        "",
        f"Simulated {result.simulated_seconds:g} s in {result.sim_wall_time:.1f} s of wall time "
        f"({result.throughput:.1f} simulated seconds per wall second, {result.workers or 'no'} Dask workers); "
        f"the whole call took {result.wall_time:.1f} s." if result.simulated_seconds else
        "All chunks were already on disk (a resumed campaign): nothing simulated in this call.",
        "",
        f"{h}# Thresholds for {cal.target_false_alarms_per_hour:g} false alarm(s) per hour"
        + (f" (from {cal.source})" if cal.source and not cal.source.endswith("thresholds.json") else ""),
        "",
        f"From {cal.runs} collision-free runs of {cal.block:g} s ({cal.quiet_hours:.3g} h in {cal.windows} windows); "
        "each detector's level counts the windows an alarming run holds.",
        "",
        calibration_table(cal),
        "",
        f"{h}# Detectors side by side",
        "",
        table(summarize(rows), [col for col in SUMMARY_COLUMNS if c.contacts == "random" or col[0] in
                                ("detector", "false_alarms", "quiet_hours", "false_alarms_per_hour")]),
        "",
    ]
    if figures:
        parts += [f"![ROC]({figures}roc.png)", "", f"![delays]({figures}delays.png)", ""]
    if c.contacts == "random":
        bins = magnitude_bins(*c.magnitude)
        by = breakdown(rows, bins)
        cols = [x for x in SUMMARY_COLUMNS if x[0] not in ("false_alarms", "quiet_hours", "false_alarms_per_hour")]
        for key, title in (("size", "contact size"), ("link", "link"), ("profile", "profile")):
            parts += [f"{h}# By {title}", "", table(by[key], [cols[0], (key, title, ""), *cols[1:]]), ""]
    return "\n".join(parts)


def write_outputs(result: CampaignResult) -> None:
    """``roc.png``, ``delays.png`` and ``summary.md`` into the campaign's directory."""
    out = result.out
    title = f"{result.config.robot}, {result.config.case}"
    if result.config.contacts == "random":
        plot_roc(result.rows, out / "roc.png", f"ROC, {title}")
        plot_delays(result.rows, out / "delays.png", f"Delays at the calibrated thresholds, {title}")
    (out / "summary.md").write_text(campaign_markdown(result, figures="" if result.config.contacts == "random" else "") + "\n")
