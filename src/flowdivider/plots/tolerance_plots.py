"""Histograms of a manufacturing-tolerance study (``flowdivider tolerance --out``).

Four panels: the standard test's ``%E_ss`` against the nominal split, the friction-free
static error (signed), ``|E_CUDY|`` and the pressure loss, each with the nominal design's
value (dashed) and, where the metric has one, its goal (red).  matplotlib's object
interface with the Agg canvas (:mod:`flowdivider.plots.figure`); PNG or SVG by the
suffix.  Volumes in mL and pressures in MPa (labels are an edge; the data stay SI).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.plots.figure import new_figure, save_figure
from flowdivider.units import LITRE, MPA

#: metric -> (label, shown unit, factor SI -> shown, goal objective or None)
PANELS: tuple[tuple[str, str, str, float, str | None], ...] = (
    ("ess_percent", "%E_ss after the step (Eq. 8, nominal split)", "%", 1.0,
     "steady_state_error"),
    ("error_static_percent", "friction-free static error, signed", "%", 1.0, None),
    ("dynamic_error", "|E_CUDY| (Eq. 12)", "mL", LITRE / 1000.0, "dynamic_error"),
    ("pressure_loss", "pressure loss", "MPa", MPA, "pressure_loss"),
)
#: a goal farther than this many data spreads from every part is named, not drawn
GOAL_SPANS = 3.0


def plot_tolerance(study: Any, path: str | Path) -> Path:
    """The histograms of :data:`PANELS` for a
    :class:`~flowdivider.studies.tolerance.ToleranceStudy`; returns the path written.

    A goal far from every part (more than :data:`GOAL_SPANS` spreads of the data away)
    is named in the panel instead of drawn, so that it does not squeeze the histogram."""
    from matplotlib.ticker import MaxNLocator

    fig, axes = new_figure(2, 2, (9.0, 6.5))
    for ax, (key, label, unit, f, goal) in zip(axes.ravel(), PANELS, strict=True):
        v = np.asarray(study.values[key], dtype=float)
        v = v[np.isfinite(v)] / f
        lo, hi = (float(v.min()), float(v.max())) if v.size else (np.nan, np.nan)
        if v.size:
            pad = 0.5 * abs(lo) + 1e-12 if hi == lo else 0.0
            ax.hist(v, bins=30 if hi > lo else 1, range=(lo - pad, hi + pad), color="C0",
                    alpha=0.8)
        else:
            ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center")
        nominal = study.nominal_metrics.get(key)
        if nominal is not None and np.isfinite(nominal):
            ax.axvline(nominal / f, color="k", ls="--", lw=1.2, label="nominal design")
        if goal is not None and goal in study.goals:
            g = study.goals[goal] / f
            spread = max(hi - lo, abs(hi) * 1e-3, 1e-300) if v.size else np.inf
            if v.size and (g < lo - GOAL_SPANS * spread or g > hi + GOAL_SPANS * spread):
                side = "below" if g < lo else "above"
                ax.text(0.02, 0.95, f"goal {g:g} {unit}: far {side} every part", va="top",
                        transform=ax.transAxes, color="C3", fontsize=8)
            else:
                ax.axvline(g, color="C3", lw=1.5, label="goal")
        ax.set_xlabel(f"{label} [{unit}]")
        ax.set_ylabel("parts")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"{study.samples} parts ({study.distribution}), yield "
                 f"{study.yield_percent:.1f} % against the goals, {study.failed} failed")
    return save_figure(fig, path)
