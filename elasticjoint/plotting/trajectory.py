"""The desired tool-tip path of eqs. 15-17 (the report's Fig. 4).

The path is sampled from :class:`~elasticjoint.trajectories.ReportPath`: the
arc of eq. 15 (gid ``"arc"``), the rest of eq. 16 at the stop point and the
line of eq. 17 (gid ``"line"``) are drawn in 3-D, with markers at the start,
stop and end points (gids ``"start"``, ``"stop"``, ``"end"``); a second panel
gives x, y, z against time (gids ``"x"``, ``"y"``, ``"z"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from .figure import figure_grid

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..trajectories.report_path import ReportPath

__all__ = ["plot_ideal_trajectory"]


def plot_ideal_trajectory(path: ReportPath | None = None, *, dt: float = 0.01) -> Figure:
    """Draw the tool-tip path of eqs. 15-17 in 3-D and its coordinates against time.

    Args:
        path: the path (default: the report's, :class:`~elasticjoint.trajectories.ReportPath`).
        dt: sampling step [s], > 0.

    Returns:
        The figure (built without pyplot): a 3-D axes and a time axes.

    Raises:
        ParameterError: ``dt`` is not a positive number smaller than the path's pieces.
    """
    from ..trajectories.report_path import ReportPath

    path = ReportPath() if path is None else path
    if not (np.isfinite(dt) and 0.0 < dt <= min(path.t1, path.t3 - path.t2) / 10.0):
        raise ParameterError("dt", dt, "must be a positive step [s], at most a tenth of the arc's and the line's durations")
    fig = figure_grid(1, 1)[0]
    fig.clear()
    grid = fig.add_gridspec(1, 2, width_ratios=(1.4, 1.0))
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    axt = fig.add_subplot(grid[0, 1])
    arc_t = np.append(np.arange(0.0, path.t1, dt), path.t1)
    line_t = np.append(np.arange(path.t2, path.t3, dt), path.t3)
    arc = path.evaluate(arc_t, order=0)[0]  # the position is continuous: arc[-1] is the stop point
    line = path.evaluate(line_t, order=0)[0]
    ax3.plot(*arc.T, color="tab:orange", lw=2, gid="arc", label=f"arc, eq. 15 (0-{path.t1:g} s)")
    ax3.plot(*line.T, color="tab:blue", lw=2, gid="line", label=f"line, eq. 17 ({path.t2:g}-{path.t3:g} s)")
    for gid, point, marker, text in (
        ("start", path.start_point, "o", "start"),
        ("stop", path.stop_point, "s", f"rest, eq. 16 ({path.t1:g}-{path.t2:g} s)"),
        ("end", path.end_point, "^", "end"),
    ):
        ax3.plot(*([c] for c in point), ls="none", marker=marker, ms=7, color="k", gid=gid,
                 label=f"{text} ({point[0]:.3f}, {point[1]:.3f}, {point[2]:.3f}) m")
    points = np.vstack([arc, line])
    ax3.set_box_aspect(tuple(np.maximum(np.ptp(points, axis=0), 0.05)))  # metres alike on the three axes
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(loc="upper left", fontsize=7)
    t = np.append(np.arange(0.0, path.t3 + 2.0, dt), path.t3 + 2.0)
    p = path.evaluate(t, order=0)[0]
    for i, axis in enumerate("xyz"):
        axt.plot(t, p[:, i], gid=axis, label=axis)
    for tb in (path.t1, path.t2, path.t3):
        axt.axvline(tb, color="0.7", lw=0.8, ls="--")
    axt.set_xlabel("t [s]")
    axt.set_ylabel("tool-tip position [m]")
    axt.yaxis.set_label_position("right")  # clear of the 3-D axes' z label
    axt.yaxis.tick_right()
    axt.legend(fontsize=8)
    fig.suptitle("Fig. 4: ideal tool-tip trajectory (eqs. 15-17)", fontsize=11)
    return fig
