"""House of Quality figure: the computed 0-4 matrix beside the paper's Table 1.

Two heat maps on one discrete 0-4 colour scale with the score written in each cell;
cells the paper has no score for are left grey and marked "-".  matplotlib with the
Agg canvas and no pyplot state; PNG or SVG by the file suffix.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.plots.figure import new_figure, save_figure

#: mathtext labels of the paper's parameters
LABELS = {"r": "$r$", "b": "$b$", "delta": r"$\delta$", "dPt": r"$\Delta P_t$",
          "PoPt": "$P_o/P_t$", "Fo": "$F_o$", "trim": r"$t_{rim}$"}


def _row_label(name: str, weight: Any) -> str:
    return f"{name.replace('_', ' ')} ({'-' if weight is None else weight})"


def _panel(ax, cmap, norm, M: np.ndarray, rows: list[str], cols: list[str], title: str):
    masked = np.ma.masked_invalid(M)
    im = ax.imshow(masked, cmap=cmap, norm=norm, aspect="auto")
    ax.set_facecolor("0.88")
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_title(title, fontsize="medium")
    ax.set_xticks(np.arange(-0.5, len(cols)), minor=True)
    ax.set_yticks(np.arange(-0.5, len(rows)), minor=True)
    ax.grid(which="minor", color="white", lw=1.5)
    ax.tick_params(which="minor", length=0)
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            v = M[i, j]
            if np.isfinite(v):
                ax.text(j, i, f"{int(v)}", ha="center", va="center", fontsize="large",
                        color="white" if v >= 3 else "black")
            else:
                ax.text(j, i, "-", ha="center", va="center", color="0.4")
    return im


def plot_hoq(hoq: Any, path: str | Path, title: str | None = None) -> Path:
    """Computed House of Quality beside the paper's Table 1 (two panels, 0-4 scale).

    Parameters
    ----------
    hoq : HouseOfQuality
        From :func:`flowdivider.studies.sensitivity.house_of_quality`.
    path : path
        ``.png`` or ``.svg``.
    title : str, optional
        Figure title (default: the method and the agreement figures).
    """
    from matplotlib import colormaps
    from matplotlib.colors import BoundaryNorm, ListedColormap

    computed = np.asarray(hoq.scores, float)
    paper = np.array([[np.nan if v is None else float(v) for v in row]
                      for row in hoq.paper_table1], float)
    weights = hoq.weights
    rows = [_row_label(o, weights.get(o)) for o in hoq.objectives]
    cols = [LABELS.get(c, c) for c in hoq.parameters]
    cmap = ListedColormap(colormaps["YlOrRd"](np.linspace(0.05, 0.95, 5)))
    norm = BoundaryNorm(np.arange(-0.5, 5.0, 1.0), cmap.N)
    width = 3.2 + 1.1 * len(cols)
    fig, ax = new_figure(1, 2, (width, 0.6 * len(rows) + 2.2))
    _panel(ax[0, 0], cmap, norm, computed, rows, cols,
           f"computed ({hoq.method}, +-{100 * hoq.settings.get('rel_step', 0):g} %, "
           f"{hoq.rule} rule)")
    im = _panel(ax[0, 1], cmap, norm, paper, rows, cols, "paper, Table 1")
    ax[0, 1].tick_params(labelleft=False)
    cb = fig.colorbar(im, ax=ax[0, :].tolist(), ticks=range(5), shrink=0.9)
    cb.set_label("score (4: strong effect)")
    if title is None:
        ag = hoq.agreement
        if ag is None:
            title = "House of Quality"
        else:
            rho = "undefined" if ag.spearman is None else f"{ag.spearman:+.2f}"
            title = (f"House of Quality: Spearman rho = {rho}, within +-1: "
                     f"{ag.within_one:.0%} of {ag.n_cells} cells  (weight in brackets, "
                     "D = demand)")
    fig.suptitle(title, fontsize="medium")
    return save_figure(fig, path)
