"""Response plots: flows and pressures versus time (paper Figs. 5, 9, 10, 13), and the
steady flow-ratio curve (Eq. 6).

Flows in L/min, pressures in bar, positions in mm: plot labels are an edge of the
package; the data stay SI.  PNG or SVG by the file suffix (:func:`save`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flowdivider.plots.figure import new_figure, save_figure
from flowdivider.units import BAR, LPM, MM

#: the package's one figure-saving rule (:func:`flowdivider.files.save_figure`), under the
#: name the plot modules have always called
save = save_figure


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


def plot_load_flows(results: Sequence[Any], labels: Sequence[str], path: str | Path,
                    size: tuple[float, float] = (7.0, 4.0)) -> Path:
    """Load flows ``Q_L1`` (solid) and ``Q_L2`` (dashed) of several results on one axis.

    Parameters
    ----------
    results : sequence of SimulationResult
    labels : sequence of str
        One legend label per result.
    path : str or Path
        ``.png`` or ``.svg``.
    """
    fig, ax = new_figure(1, 1, size)
    a = ax[0, 0]
    for res, lab in zip(results, labels, strict=True):
        a.plot(res.t, res.QL1 / LPM, label=f"Q_L1, {lab}")
        a.plot(res.t, res.QL2 / LPM, "--", label=f"Q_L2, {lab}")
    a.set_xlabel("time [s]")
    a.set_ylabel("load flow [L/min]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize="small")
    return save(fig, path)


def plot_ratio_curve(phi_frac, curves: Sequence[tuple[Any, str, str]], path: str | Path,
                     size: tuple[float, float] = (7.0, 4.2)) -> Path:
    """Flow ratio ``Q_L1/Q_L2`` versus spool angle ``phi/phi0`` on a log axis.

    Parameters
    ----------
    phi_frac : array
        Spool angles ``phi/phi0`` [-].
    curves : sequence of (ratios, matplotlib format, label)
        One curve per entry, each with a ratio [-] per angle.
    path : str or Path
        ``.png`` or ``.svg``.
    """
    fig, ax = new_figure(1, 1, size)
    a = ax[0, 0]
    for ratios, style, label in curves:  # open markers: the curves overlap
        a.semilogy(phi_frac, ratios, style, mfc="none", label=label)
    a.set_xlabel("spool angle  phi/phi0 [-]")
    a.set_ylabel("flow ratio  Q_L1/Q_L2 [-]")
    a.grid(True, which="both", alpha=0.3)
    a.legend()
    return save(fig, path)


__all__ = ["new_figure", "plot_load_flows", "plot_ratio_curve", "plot_response", "save"]
