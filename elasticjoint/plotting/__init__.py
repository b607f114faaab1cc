"""Figures from runs, built without pyplot; matplotlib is imported only when a figure is drawn.

* :mod:`~elasticjoint.plotting.robot`: the robot's URDF geometry at one configuration (Fig. 3).
* :mod:`~elasticjoint.plotting.trajectory`: the desired tool-tip path of eqs. 15-17 (Fig. 4).
* :mod:`~elasticjoint.plotting.report`: the report's Figs. 5-18 (:func:`write_figures`).
* :mod:`~elasticjoint.plotting.momentum`: the energy residual beside the momentum residual.
* :mod:`~elasticjoint.plotting.study`: the figure of an any-robot study.
"""

from __future__ import annotations

from .momentum import MARGIN, plot_sigma_and_momentum, write_momentum_figure
from .report import (
    DPI,
    FIGSIZE,
    FIGURE_FILES,
    FIGURES,
    ZOOM_WINDOWS,
    measurements,
    plot_elastic_torque,
    plot_friction_compare,
    plot_friction_zoom,
    plot_overview,
    plot_tool_tip,
    write_figures,
)
from .robot import GEOMETRY_KINDS, plot_robot, robot_geometry
from .study import plot_study
from .trajectory import plot_ideal_trajectory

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
    "FIGSIZE",
    "DPI",
    "plot_sigma_and_momentum",
    "write_momentum_figure",
    "MARGIN",
    "plot_study",
    "plot_robot",
    "robot_geometry",
    "GEOMETRY_KINDS",
    "plot_ideal_trajectory",
]
