"""Figures from runs, through matplotlib's object API (no pyplot); matplotlib is imported only when a figure is drawn.

* :mod:`~elasticjoint.plotting.figure`: the one way a figure starts (no pyplot, no backend switch).
* :mod:`~elasticjoint.plotting.robot`: the robot's URDF geometry at one configuration (Fig. 3).
* :mod:`~elasticjoint.plotting.trajectory`: the desired tool-tip path of eqs. 15-17 (Fig. 4).
* :mod:`~elasticjoint.plotting.report_figures`: the report's Figs. 5-18 (:func:`write_figures`).
* :mod:`~elasticjoint.plotting.momentum`: the energy residual beside the momentum residual.
* :mod:`~elasticjoint.plotting.study`: the figure of an any-robot study.
"""

from __future__ import annotations

from .momentum import plot_sigma_and_momentum, write_momentum_figure
from .report_figures import (
    FIGURE_FILES,
    FIGURES,
    plot_elastic_torque,
    plot_friction_compare,
    plot_friction_zoom,
    plot_overview,
    plot_tool_tip,
    write_figures,
)
from .robot import plot_robot, robot_geometry
from .study import plot_study
from .trajectory import plot_ideal_trajectory

__all__ = [
    "plot_overview",
    "plot_tool_tip",
    "plot_elastic_torque",
    "plot_friction_compare",
    "plot_friction_zoom",
    "write_figures",
    "FIGURES",
    "FIGURE_FILES",
    "plot_sigma_and_momentum",
    "write_momentum_figure",
    "plot_study",
    "plot_robot",
    "robot_geometry",
    "plot_ideal_trajectory",
]
