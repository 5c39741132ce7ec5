"""The figure factory every plot module uses, and the one rule for saving.

matplotlib's object interface with the Agg canvas and no pyplot state, so plots are
safe in worker processes, tests and headless machines.  Figures are saved by
:func:`save_figure`: :func:`flowdivider.files.save_figure` (PNG or SVG by the suffix,
one resolution, :data:`flowdivider.files.FIGURE_DPI`, the directory created if needed,
and a :class:`~flowdivider.errors.ParameterError` naming the path for any other
suffix) after :func:`plain_log_axes`: every logarithmic axis still on matplotlib's
default labels is ticked with plain numbers (``0.25, 0.5, 1, 2, 4``, never
``3x10^0``), see :func:`log_ticks`.
"""

from __future__ import annotations

import math
from typing import Any

from flowdivider import files
from flowdivider.files import FIGURE_DPI, FIGURE_FORMATS

#: most labelled ticks on a log axis before powers of two give way to decades
MAX_LOG_TICKS = 9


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


def log_ticks(lo: float, hi: float) -> list[float]:
    """Labelled ticks of a log axis spanning ``[lo, hi]`` (``0 < lo < hi``), plain numbers.

    * Powers of two (``..., 0.25, 0.5, 1, 2, 4, ...``) when 3 to :data:`MAX_LOG_TICKS`
      of them fall in the span: evenly spaced on the log axis and symmetric about 1, so
      a ratio and its inverse (1:2 and 2:1) sit at the same distance from 1.
    * Decades (``0.01, 0.1, 1, 10``, every other one and so on if many) for wider spans.
    * For a span narrower than a factor of four, linear steps of 1, 2 or 5 (5 to 9 of
      them), since fewer than three powers of two would fall in it.
    """
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"log axis span [{lo}, {hi}] must satisfy 0 < lo < hi < inf")
    eps = 1e-9

    def powers(base: float) -> list[float]:
        k0 = math.ceil(math.log(lo, base) - eps)
        k1 = math.floor(math.log(hi, base) + eps)
        return [base**k for k in range(k0, k1 + 1)]

    two = powers(2.0)
    if 3 <= len(two) <= MAX_LOG_TICKS:
        return two
    if len(two) > MAX_LOG_TICKS:
        ten = powers(10.0)
        stride = max(1, math.ceil(len(ten) / MAX_LOG_TICKS))
        return ten[::stride]
    step = 10.0 ** math.floor(math.log10((hi - lo) / 4.0))
    for m in (1.0, 2.0, 5.0, 10.0):
        if (hi - lo) / (m * step) <= 9.0:
            step *= m
            break
    k0, k1 = math.ceil(lo / step - eps), math.floor(hi / step + eps)
    return [round(k * step, 12) for k in range(k0, k1 + 1)]


def plain(v: float, _pos: Any = None) -> str:
    """A tick label: the number in its shortest plain form (``0.25``, ``4``, ``1e-05``)."""
    return f"{v:g}"


def plain_log_axis(axis: Any) -> None:
    """Tick one logarithmic matplotlib ``axis`` (``ax.xaxis``/``ax.yaxis``) at
    :func:`log_ticks` of its view limits, labelled plainly; minor ticks stay, unlabelled."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0.0 and math.isfinite(hi) and hi > lo):
        return
    axis.set_major_locator(FixedLocator(log_ticks(lo, hi)))
    axis.set_major_formatter(FuncFormatter(plain))
    axis.set_minor_formatter(NullFormatter())


def plain_log_axes(fig: Any) -> None:
    """:func:`plain_log_axis` on every log axis of ``fig`` whose labels are still
    matplotlib's default (an axis a plot module formatted itself is left alone)."""
    from matplotlib.ticker import LogFormatterSciNotation

    for ax in fig.axes:
        ax.get_xlim(), ax.get_ylim()  # settle autoscaling before reading the limits
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log" and \
                    type(axis.get_major_formatter()) is LogFormatterSciNotation:
                plain_log_axis(axis)


def save_figure(fig: Any, path: Any, *, dpi: int = FIGURE_DPI):
    """:func:`plain_log_axes`, then :func:`flowdivider.files.save_figure` (returns the
    path written)."""
    plain_log_axes(fig)
    return files.save_figure(fig, path, dpi=dpi)


__all__ = ["FIGURE_DPI", "FIGURE_FORMATS", "MAX_LOG_TICKS", "figure", "log_ticks",
           "new_figure", "plain", "plain_log_axes", "plain_log_axis", "save_figure"]
