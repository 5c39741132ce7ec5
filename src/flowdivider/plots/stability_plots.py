"""Stability figures: the eigenvalue map and the stability-map picture.

matplotlib with the Agg canvas and no pyplot state (safe in worker processes and
tests, :mod:`flowdivider.plots.figure`); the format follows the file suffix, ``.png``
or ``.svg``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.plots.figure import figure, save_figure

_COLOR_BY = {"phi_frac": ("phi_frac", "phi/phi0 [-]", 1.0),
             "Qs": ("Qs", "Q_s [L/min]", 6e4),
             "load_pressure": ("load_pressure", "load pressure [MPa]", 1e-6)}


def _figure(width: float = 7.0, height: float = 5.0):
    return figure((width, height))


def _points(results, color_by: str):
    """(eigenvalue arrays, colour values) from a StabilityMap or StabilityResult(s)."""
    from flowdivider.analysis.stability import StabilityMap, StabilityResult
    from flowdivider.model import S_PL1

    if color_by not in _COLOR_BY:
        raise ParameterError(f"color_by = {color_by!r}; use one of {', '.join(_COLOR_BY)}")
    attr, _, factor = _COLOR_BY[color_by]
    if isinstance(results, StabilityMap):
        eigs = list(results.eigenvalues)
        vals = [float(v) * factor for v in getattr(results, attr)]
        return eigs, vals
    if isinstance(results, StabilityResult):
        results = [results]
    eigs, vals = [], []
    for r in results:
        lin = r.linearization
        if attr == "phi_frac":
            v = lin.phi_frac
        elif attr == "Qs":
            v = lin.Qs
        else:  # load pressure of branch 1 at the equilibrium
            v = float(lin.y0[S_PL1])
        eigs.append(r.eigenvalues)
        vals.append(v * factor)
    return eigs, vals


def plot_eigenvalues(results, path: str | Path, *, color_by: str = "phi_frac",
                     title: str | None = None) -> Path:
    """Eigenvalues in the complex plane, one colour per operating point.

    Both axes are symmetric-logarithmic (linear within +-1 1/s): the valve's
    eigenvalues span six decades, from the slow pilot mode (~1 1/s) to the chamber
    modes (~1e5 1/s).  The imaginary axis (the stability boundary) is drawn.

    Parameters
    ----------
    results : StabilityResult, sequence of them, or StabilityMap
    path : str or Path
        ``.png`` or ``.svg``.
    color_by : {"phi_frac", "Qs", "load_pressure"}
    """
    eigs, vals = _points(results, color_by)
    fig = _figure()
    ax = fig.add_subplot()
    re = np.concatenate([np.real(e) for e in eigs]) if eigs else np.zeros(0)
    im = np.concatenate([np.imag(e) for e in eigs]) if eigs else np.zeros(0)
    cv = np.concatenate([np.full(len(e), v) for e, v in zip(eigs, vals, strict=True)]) \
        if eigs else np.zeros(0)
    if re.size:
        sc = ax.scatter(re, im, c=cv, cmap="viridis", s=18, marker="x")
        if len(set(vals)) > 1:
            fig.colorbar(sc, ax=ax, label=_COLOR_BY[color_by][1])
    ax.axvline(0.0, color="crimson", lw=1.0, label="stability boundary")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("symlog", linthresh=1.0)
    if re.size:
        # a decade of room on each side (symlog autoscaling clips the extreme points)
        ax.set_xlim(-3.0 * max(-float(np.min(re)), 10.0), 3.0 * max(float(np.max(re)), 10.0))
        ymax = 3.0 * max(float(np.max(np.abs(im))), 10.0)
        ax.set_ylim(-ymax, ymax)
    ax.set_xlabel("Re lambda [1/s]")
    ax.set_ylabel("Im lambda [rad/s]")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title(title or "Eigenvalues of the linearised valve")
    return save_figure(fig, path)


def plot_stability_map(smap, path: str | Path, *, title: str | None = None) -> Path:
    """The stability map: one panel per load pressure, ``phi/phi0`` against ``Q_s``.

    Colour: the spectral abscissa (largest real part, 1/s, symmetric-log colour
    scale; blue stable, red unstable).  Marker: circle stable, cross unstable by the
    eigenvalues; a black square around a point where the Routh-Hurwitz verdict
    disagrees; grey diamond where the point has no equilibrium.

    Parameters
    ----------
    smap : StabilityMap
    path : str or Path
        ``.png`` or ``.svg``.
    """
    from matplotlib.colors import SymLogNorm

    pls = sorted(set(smap.load_pressure))
    fig = _figure(width=max(4.0 * len(pls), 5.0), height=4.5)
    axes = fig.subplots(1, len(pls), squeeze=False, sharey=True)[0]
    sa = np.array([np.nan if v is None else v for v in smap.spectral_abscissa], dtype=float)
    finite = sa[np.isfinite(sa)]
    vmax = float(np.max(np.abs(finite))) if finite.size else 1.0
    norm = SymLogNorm(linthresh=1.0, vmin=-max(vmax, 1.0), vmax=max(vmax, 1.0))
    sc = None
    for ax, pl in zip(axes, pls, strict=True):
        idx = [i for i, v in enumerate(smap.load_pressure) if v == pl]
        for i in idx:
            x, y = smap.phi_frac[i], smap.Qs[i] * 6e4
            if smap.error[i] is not None:
                ax.scatter([x], [y], marker="D", color="0.6", s=40)
                continue
            marker = "o" if smap.stable[i] else "X"
            sc = ax.scatter([x], [y], c=[sa[i]], cmap="coolwarm", norm=norm, marker=marker,
                            s=90, edgecolors="k", linewidths=0.5)
            if not smap.agree[i]:
                ax.scatter([x], [y], marker="s", facecolors="none", edgecolors="k", s=220)
        ax.set_title(f"load pressure {pl / 1e6:g} MPa")
        ax.set_xlabel("phi/phi0 [-]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("Q_s [L/min]")
    if sc is not None:
        fig.colorbar(sc, ax=list(axes), label="max Re lambda [1/s]")
    n_unst = sum(1 for s, e in zip(smap.stable, smap.error, strict=True) if e is None and not s)
    agree = "agree everywhere" if smap.all_agree else "DISAGREE somewhere"
    fig.suptitle(title or f"Stability map: {n_unst} of {len(smap)} points unstable; "
                 f"eigenvalue and Routh-Hurwitz verdicts {agree}")
    return save_figure(fig, path)


__all__ = ["plot_eigenvalues", "plot_stability_map"]
