"""Figures through matplotlib's object API: no pyplot, no global backend, nothing left registered.

A :class:`matplotlib.figure.Figure` built directly renders with Agg when it is
saved (``fig.savefig("x.png")``), on any machine, with or without a display.
Every figure of the package starts here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["new_figure", "figure_grid"]

FIGSIZE = (10.0, 7.0)  #: the report's figures' size [in]
DPI = 110  #: resolution of the written PNGs


def new_figure(figsize: tuple[float, float] = FIGSIZE, *, layout: str | None = "constrained") -> Figure:
    """A new :class:`~matplotlib.figure.Figure` of ``figsize`` [in] (``layout``: matplotlib's layout engine).

    Raises:
        ImportError: matplotlib is not installed (the message says what to install).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("elasticjoint's figures need matplotlib: pip install matplotlib") from exc
    return Figure(figsize=figsize, layout=layout)


def figure_grid(nrows: int, ncols: int, *, figsize: tuple[float, float] = FIGSIZE, layout: str | None = "constrained",
                **subplot_kw: Any) -> tuple[Figure, np.ndarray]:
    """A figure and its ``(nrows, ncols)`` array of axes (``subplot_kw`` as for ``Figure.subplots``)."""
    fig = new_figure(figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, squeeze=False, **subplot_kw)
