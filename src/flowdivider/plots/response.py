"""Response plots: flows and pressures versus time (paper Figs. 5, 9, 10, 13)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flowdivider.units import BAR, LPM, MM


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (7.0, 4.0)):
    """A matplotlib Figure (no pyplot state, Agg canvas) and its axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def save(fig: Any, path: str | Path) -> Path:
    """Save as PNG or SVG by the suffix of ``path``."""
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_response(res: Any, path: str | Path, title: str | None = None) -> Path:
    """Load flows, pressures and spool position of a :class:`SimulationResult`.

    Flows in L/min, pressures in bar, position in mm (engineering units for reading;
    the data stay SI).  The disturbance time is marked.
    """
    fig, ax = new_figure(3, 1, (7.5, 8.0))
    t = res.t
    ts = getattr(res.scenario, "step_time", None)
    a = ax[0, 0]
    a.plot(t, res.QL1 / LPM, label="$Q_{L1}$")
    a.plot(t, res.QL2 / LPM, label="$Q_{L2}$")
    a.set_ylabel("load flow [L/min]")
    a.legend(loc="best")
    a = ax[1, 0]
    for name, lab in (("Ps", "$P_s$"), ("Pa1", "$P_{a1}$"), ("Pa2", "$P_{a2}$"),
                      ("PL1", "$P_{L1}$"), ("PL2", "$P_{L2}$")):
        a.plot(t, getattr(res, name) / BAR, label=lab)
    a.set_ylabel("pressure [bar]")
    a.legend(loc="best", ncol=3, fontsize="small")
    a = ax[2, 0]
    a.plot(t, res.x / MM, color="k")
    a.set_ylabel("spool position x [mm]")
    a.set_xlabel("time [s]")
    for row in ax[:, 0]:
        row.grid(True, alpha=0.3)
        if ts is not None:
            row.axvline(ts, color="0.5", ls=":", lw=1)
    fig.suptitle(title or f"{res.scenario.name} scenario ({res.backend} backend)")
    return save(fig, path)
