"""The figure factory every plot module uses, and the one rule for saving.

matplotlib's object interface with the Agg canvas and no pyplot state, so plots are
safe in worker processes, tests and headless machines.  Figures are saved by
:func:`flowdivider.files.save_figure`: PNG or SVG by the suffix, one resolution
(:data:`flowdivider.files.FIGURE_DPI`), the directory created if needed, and a
:class:`~flowdivider.errors.ParameterError` naming the path for any other suffix.
"""

from __future__ import annotations

from typing import Any

from flowdivider.files import FIGURE_DPI, FIGURE_FORMATS, save_figure


def figure(size: tuple[float, float] = (7.0, 4.0)) -> Any:
    """A matplotlib ``Figure`` of ``size`` [inch] on an Agg canvas, constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (7.0, 4.0)):
    """A :func:`figure` and its ``rows x cols`` axes (always a 2-D array)."""
    fig = figure(size)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


__all__ = ["FIGURE_DPI", "FIGURE_FORMATS", "figure", "new_figure", "save_figure"]
