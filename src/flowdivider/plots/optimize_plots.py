"""Optimisation pictures: convergence, parameter trajectories, Pareto front.

Every line is labelled with the algorithm it belongs to (:data:`ALGORITHM_LABELS`), so
a legend never leaves the reader to guess which run is the GA.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.plots.figure import new_figure, save_figure

#: how figures and the report name the optimisers (keys as in ``OptimizeResult.algorithm``)
ALGORITHM_LABELS = {"complex": "Complex-RF", "ga": "GA"}
#: line style of each run in the parameter panel, in the order of ``runs``, and its name
_STYLES = ("-", "--", ":", "-.")
_STYLE_NAMES = {"-": "solid", "--": "dashed", ":": "dotted", "-.": "dash-dot"}


def algorithm_label(name: str) -> str:
    """The printed name of an optimiser (``"ga"`` -> ``"GA"``); unknown names unchanged."""
    return ALGORITHM_LABELS.get(name, name)


def plot_convergence(runs: dict[str, Any], path: str | Path, names: tuple[str, ...],
                     bounds: list[tuple[float, float]] | None = None) -> Path:
    """Best ``max |lambda|`` versus evaluations for each optimiser, and the best point's
    parameters (normalised to their bounds) versus evaluations.

    Every line is labelled: ``"Complex-RF (best 0.0953)"`` in the upper panel,
    ``"r, GA"`` in the lower one (colour: parameter, line style: algorithm).
    """
    fig, ax = new_figure(2, 1, (7.5, 7.5))
    a = ax[0, 0]
    for name, r in runs.items():
        h = np.asarray(r.history, dtype=float)
        a.semilogy(np.arange(1, h.size + 1), h,
                   label=f"{algorithm_label(name)} (best {r.fun:.3g})")
    a.set_xlabel("evaluations")
    a.set_ylabel("best max |lambda| (Eq. 15)")
    a.grid(True, which="both", alpha=0.3)
    a.legend(title="algorithm")
    a = ax[1, 0]
    for j, n in enumerate(names):  # parameter by parameter: one legend column each
        for k, (name, r) in enumerate(runs.items()):
            T = np.asarray(r.trajectory, dtype=float)
            if T.ndim != 2 or T.shape[0] == 0:
                continue
            lo, hi = bounds[j] if bounds else (T[:, j].min(), T[:, j].max() or 1.0)
            a.plot(np.arange(1, T.shape[0] + 1), (T[:, j] - lo) / (hi - lo),
                   _STYLES[k % len(_STYLES)], color=f"C{j}",
                   label=f"{n}, {algorithm_label(name)}")
    a.set_xlabel("evaluations")
    a.set_ylabel("best point, normalised to bounds [-]")
    a.set_ylim(-0.05, 1.05)
    a.grid(True, alpha=0.3)
    styles = ", ".join(f"{_STYLE_NAMES[_STYLES[k % len(_STYLES)]]}: {algorithm_label(name)}"
                       for k, name in enumerate(runs))
    a.legend(ncol=max(len(names), 1), fontsize="x-small", title=styles,
             title_fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.14))
    return save_figure(fig, path)


def plot_pareto(pareto: Any, path: str | Path, mark: np.ndarray | None = None,
                labels: tuple[str, str, str] = ("%E_ss / goal", "|E_CUDY| / goal",
                                                "pressure loss / goal")) -> Path:
    """NSGA-II front: first two objectives, coloured by the third; ``mark`` (same
    normalisation) is the goal-attainment optimum."""
    fig, ax = new_figure(1, 1, (7.0, 5.0))
    a = ax[0, 0]
    F = np.asarray(pareto.F, dtype=float)
    sc = a.scatter(F[:, 0], F[:, 1], c=F[:, 2], cmap="viridis", s=28)
    fig.colorbar(sc, ax=a, label=labels[2])
    if mark is not None:
        a.plot(mark[0], mark[1], "r*", ms=16, label="goal-attainment optimum")
        a.legend()
    a.set_xlabel(labels[0])
    a.set_ylabel(labels[1])
    a.grid(True, alpha=0.3)
    a.set_title(f"NSGA-II Pareto front ({pareto.evaluations} evaluations)")
    return save_figure(fig, path)
