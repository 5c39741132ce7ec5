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


def design_label(design: Any, base: Any = None) -> str:
    """A short name for a design in a figure title: ``"Table 3 design"`` for the paper's
    (or ``base``'s values), else the parameters that differ from it, in SI with their
    units (``"Table 3 with r = 0.012 m"``; more than three: their names only)."""
    from flowdivider.design import ValveDesign

    if design is None:
        return "Table 3 design"
    ref = base if base is not None else ValveDesign()
    info = design.field_info()
    changed = [n for n, v in design.to_dict().items() if v != getattr(ref, n)]
    if not changed:
        return "Table 3 design"
    if len(changed) > 3:
        return f"Table 3 with {len(changed)} changes ({', '.join(changed)})"
    parts = []
    for n in changed:
        unit = info[n]["unit"]
        parts.append(f"{n} = {getattr(design, n):.4g}" + ("" if unit == "-" else f" {unit}"))
    return "Table 3 with " + ", ".join(parts)


def spool_angle_label(scenario: Any) -> str:
    """``"phi/phi0 = 0.5"`` of a scenario (``"0.5 -> 0.35"`` when it rotates the spool)."""
    after = getattr(scenario, "phi_frac_after", None)
    text = f"phi/phi0 = {scenario.phi_frac:g}"
    return text + (f" -> {after:g}" if after is not None else "")


def plot_response(res: Any, path: str | Path, title: str | None = None, *,
                  design_name: str | None = None) -> Path:
    """Load flows, pressures and spool position of a :class:`SimulationResult`.

    Flows in L/min, pressures in bar, position in mm (engineering units for reading;
    the data stay SI).  The disturbance time is marked.  The default title names the
    design (``design_name``, e.g. its file's stem, else :func:`design_label`), the
    scenario, the spool angle (:func:`spool_angle_label`) and the backend.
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
    if title is None:
        name = design_name or design_label(getattr(res, "design", None),
                                           _scenario_base(res.scenario))
        title = (f"{name}: {res.scenario.name} scenario, {spool_angle_label(res.scenario)} "
                 f"({res.backend} backend)")
    fig.suptitle(title, fontsize="medium")
    return save(fig, path)


def _scenario_base(scenario: Any) -> Any:
    """Table 3 as the scenario runs it (the rig scales the plumbing volumes and sets
    the pilot line: :meth:`Scenario.hardware`), so that a title names only the user's
    changes; None (plain Table 3) for a scenario without hardware."""
    from flowdivider.design import ValveDesign

    hardware = getattr(scenario, "hardware", None)
    return hardware(ValveDesign()) if callable(hardware) else None


def plot_load_flows(results: Sequence[Any], labels: Sequence[str], path: str | Path,
                    size: tuple[float, float] = (7.0, 4.0), title: str | None = None) -> Path:
    """Load flows ``Q_L1`` (solid) and ``Q_L2`` (dashed) of several results on one axis.

    Parameters
    ----------
    results : sequence of SimulationResult
    labels : sequence of str
        One legend label per result (each result keeps one colour for both flows).
    path : str or Path
        ``.png`` or ``.svg``.
    title : str, optional
        Figure title (none by default).
    """
    fig, ax = new_figure(1, 1, size)
    a = ax[0, 0]
    for i, (res, lab) in enumerate(zip(results, labels, strict=True)):
        c = f"C{i % 10}"
        a.plot(res.t, res.QL1 / LPM, color=c, label=f"Q_L1, {lab}")
        a.plot(res.t, res.QL2 / LPM, "--", color=c, label=f"Q_L2, {lab}")
    a.set_xlabel("time [s]")
    a.set_ylabel("load flow [L/min]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize="small")
    if title:
        a.set_title(title, fontsize="medium")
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


__all__ = ["design_label", "new_figure", "plot_load_flows", "plot_ratio_curve", "plot_response",
           "save", "spool_angle_label"]
