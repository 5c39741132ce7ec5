"""Pictures of the step-test metrics: the paper's Fig. 6 and Figs. 11-12.

matplotlib's object interface with the Agg canvas (no display, no global state,
:mod:`flowdivider.plots.figure`); the output format follows the file suffix (``.png``
or ``.svg``) and a missing directory is created.  Flows are shown in
L/min and volumes in L (plot labels are an edge of the package; data stay SI).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flowdivider.plots.figure import new_figure, save_figure
from flowdivider.units import LITRE, LPM
from flowdivider.validate import finite_array


def _figure(nrows: int = 1, height: float = 4.5):
    fig, axes = new_figure(nrows, 1, (7.5, height))
    return fig, axes[:, 0]


def plot_error_shading(t, q_l1, q_l2, metrics, path) -> Path:
    """The paper's Fig. 6: load flows after a step, with the error areas shaded.

    Both load flows are drawn with their desired flows ``Q_Ld`` (Eq. 6) and steady
    flows ``Q_Lss``; the cumulative steady-state error (Eq. 11, between ``Q_Lss`` and
    ``Q_Ld`` over ``[0, t_cum]``) and the cumulative dynamic error (Eq. 12, between
    ``Q_L`` and ``Q_Lss`` over ``[0, t_s]``) are shaded in different colours.

    Parameters
    ----------
    t, q_l1, q_l2 : array
        Times [s] and load flows [m^3/s] of the record.
    metrics : StepMetrics
        From :func:`flowdivider.analysis.metrics.step_metrics` on the same record.
    path : str or Path
        Output file, ``.png`` or ``.svg``.

    Returns
    -------
    Path
    """
    t = finite_array("t", t)
    q1 = finite_array("q_l1", q_l1)
    q2 = finite_array("q_l2", q_l2)
    m = metrics
    ts0 = m.step_time
    span = max(m.t_cum, m.settling_time) * 1.25
    pre = 0.1 * span
    sel = (t >= ts0 - pre) & (t <= ts0 + span)
    tau = t[sel] - ts0
    fig, (ax,) = _figure()
    in_dy = (tau >= 0) & (tau <= m.settling_time)
    colours = (("C0", q1[sel], m.q_l1ss, m.q_l1d, "1"), ("C1", q2[sel], m.q_l2ss, m.q_l2d, "2"))
    for k, (c, q, qss, qd, b) in enumerate(colours):
        ax.plot(tau, q / LPM, color=c, lw=1.5, label=f"$Q_{{L{b}}}$")
        ax.axhline(qd / LPM, color=c, ls="--", lw=1, label=f"$Q_{{L{b}d}}$ (Eq. 6)")
        ax.axhline(qss / LPM, color=c, ls=":", lw=1, label=f"$Q_{{L{b}ss}}$")
        ax.fill_between([0.0, m.t_cum], qd / LPM, qss / LPM, color="0.6", alpha=0.45,
                        lw=0, label="$E_{CUSS}$ area (Eq. 11)" if k == 0 else None)
        ax.fill_between(tau, qss / LPM, q / LPM, where=in_dy, color="C3", alpha=0.35,
                        lw=0, interpolate=True,
                        label="$E_{CUDY}$ area (Eq. 12)" if k == 0 else None)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axvline(m.t_cum, color="0.3", lw=0.8, ls="-.")
    if m.settling_time > 0:
        ax.axvline(m.settling_time, color="C3", lw=0.8, ls="-.")
    ax.set_xlabel("time after the load step [s]")
    ax.set_ylabel("load flow [L/min]")
    ax.set_title(
        f"%E_ss = {m.ess_percent:.3g} %   E_CUSS = {m.ecuss / LITRE:.3g} L   "
        f"E_CUDY = {m.ecudy / LITRE:.3g} L   t_s = {m.settling_time:.3g} s", fontsize=9)
    ax.legend(fontsize=7, ncol=3, loc="best")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def recording_labels(sources) -> list[str]:
    """One legend label per recording: its file name, or the path as given where two
    recordings share a file name (``a/run.csv``, ``b/run.csv``)."""
    names = [Path(str(src)).name or str(src) for src in sources]
    labels = [str(src) if names.count(n) > 1 else n
              for n, src in zip(names, sources, strict=True)]
    # matplotlib hides a legend label that starts with "_"
    return [" " + lab if lab.startswith("_") else lab for lab in labels]


def plot_repeatability(rep, path) -> Path:
    """The paper's Figs. 11-12: superimposed recordings and their spread.

    Top: every recording's ``Q_L1`` (solid) and ``Q_L2`` (dashed), one colour per
    recording labelled by its file name (:func:`recording_labels`), with the pointwise
    mean (thin black, on top) and a mean +- one standard deviation band.  Bottom: the
    standard deviation against time.

    Parameters
    ----------
    rep : Repeatability
        From :func:`flowdivider.analysis.measured.repeatability`.
    path : str or Path
        Output file, ``.png`` or ``.svg``.

    Returns
    -------
    Path
    """
    fig, (ax, ax2) = _figure(2, 6.5)
    t = rep.t
    labels = recording_labels(rep.sources)
    q1, q2 = np.atleast_2d(rep.QL1), np.atleast_2d(rep.QL2)
    for i, lab in enumerate(labels):
        c = f"C{i % 10}"
        ax.plot(t, q1[i] / LPM, color=c, lw=1.4, alpha=0.85, label=lab)
        ax.plot(t, q2[i] / LPM, color=c, lw=1.4, alpha=0.85, ls="--")
    for mean, std, ls, b in ((rep.QL1_mean, rep.QL1_std, "-", "1"),
                             (rep.QL2_mean, rep.QL2_std, "--", "2")):
        ax.plot(t, mean / LPM, color="k", lw=1.0, ls=ls, label=f"mean $Q_{{L{b}}}$")
        ax.fill_between(t, (mean - std) / LPM, (mean + std) / LPM, color="0.5", alpha=0.3,
                        lw=0, label="mean $\\pm$ std" if b == "1" else None)
        ax2.plot(t, std / LPM, color="k", lw=1.2, ls=ls, label=f"std $Q_{{L{b}}}$")
    if rep.step_time is not None:
        for a in (ax, ax2):
            a.axvline(rep.step_time, color="k", lw=0.8, ls=":")
    ax.set_ylabel("load flow [L/min]")
    ax.set_title(f"{len(rep.sources)} recordings superimposed ($Q_{{L1}}$ solid, "
                 "$Q_{L2}$ dashed)", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("standard deviation [L/min]")
    ax2.legend(fontsize=7)
    for a in (ax, ax2):
        a.grid(alpha=0.3)
    return save_figure(fig, path)


__all__ = ["plot_error_shading", "plot_repeatability", "recording_labels"]
