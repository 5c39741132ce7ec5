"""Two cylinders in step: both travels and their difference versus time (the ``sync``
scenario), for the valve, a conventional divider, the ideal valve and the perfect
divider on the same loads (:class:`flowdivider.analysis.sync.SyncComparison`).

Travels and errors in mm for reading; the data stay SI.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

from flowdivider.plots.figure import new_figure, save_figure
from flowdivider.units import MM

#: how each row of a comparison is drawn: (label, colour, line style)
_STYLE = {
    "variable": ("variable-ratio valve", "C0", "-"),
    "conventional": ("conventional divider (Fig. 1)", "C3", "--"),
    "ideal": ("valve, Effects.ideal()", "C2", "-."),
    "analytic": ("perfect divider (Eq. 6)", "0.4", ":"),
}


def plot_sync(comparison: Any, path: str | Path, title: str | None = None) -> Path:
    """Travels ``y1`` (thick) and ``y2`` (thin) of each divider, and ``e = y1 - y2``.

    Parameters
    ----------
    comparison : SyncComparison
        From :func:`flowdivider.analysis.sync.compare_dividers`.
    path : str or Path
        ``.png`` or ``.svg``.
    title : str, optional
        Default: the scenario's description.

    The start and end of branch 2's load ramp are marked (dotted), and each divider's
    end of the stroke (a cross; "stop" where a piston reached its rod-end stop first:
    the error after it is not the divider's, the other piston takes the whole flow).
    """
    fig, ax = new_figure(2, 1, (7.5, 7.0))
    top, bottom = ax[0, 0], ax[1, 0]
    for key, (t, y1, y2) in comparison.series.items():
        label, colour, style = _STYLE[key]
        top.plot(t, y1 / MM, style, color=colour, lw=1.8, label=f"{label}: y1")
        top.plot(t, y2 / MM, style, color=colour, lw=0.9, label=f"{label}: y2")
        row = comparison.rows[key]
        e = row.sync_error_end
        stop = getattr(row, "at_stop", False)
        bottom.plot(t, (y1 - y2) / MM, style, color=colour,
                    label=f"{label} (end {e / MM:+.3g} mm{', at a stop' if stop else ''})")
        t_end = getattr(row, "time_of_end", t[-1])
        bottom.plot([t_end], [e / MM], "x", color=colour, ms=8, mew=2)
        if stop:
            bottom.annotate("stop", (t_end, e / MM), textcoords="offset points",
                            xytext=(6, -10), color=colour, fontsize="small")
    top.set_ylabel("cylinder travel [mm]")
    top.legend(loc="upper left", fontsize="x-small", ncol=2)
    bottom.set_ylabel("position difference y1 - y2 [mm]")
    bottom.set_xlabel("time [s]")
    bottom.legend(loc="best", fontsize="small")
    sc = comparison.scenario
    marks = [sc.step_time]
    if sc.cylinders is not None:
        marks.append(sc.step_time + sc.cylinders.ramp_time)
    for a in (top, bottom):
        a.grid(True, alpha=0.3)
        for k, tm in enumerate(marks):
            a.axvline(tm, color="0.5", ls=":", lw=1,
                      label=("branch 2 load ramp" if k == 0 and a is bottom else None))
    bottom.legend(loc="best", fontsize="small")
    fig.suptitle(textwrap.fill(title or sc.description, 110), fontsize="small")
    return save_figure(fig, path)


__all__ = ["plot_sync"]
