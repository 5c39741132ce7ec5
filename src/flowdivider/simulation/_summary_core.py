r"""The arithmetic of the runs' summaries, compiled: one call for rows of runs at once.

:func:`flowdivider.simulation.postprocess.summaries` (and the record-continuation check
:func:`~flowdivider.simulation.postprocess.verdicts`) read a few numbers off each run's
history: the means over the two settled windows, the steady check's drift and spool
speed over the final window, and the two shortcuts of the oscillation check.  In numpy
that was about a hundred small calls a run, longer than the run's compiled integration;
:func:`summary_core` does it in one pass.  The rules are those of the modules that own
them (the windows: ``postprocess.settled_windows`` and ``steadiness.final_window``; the
drift: :func:`flowdivider.simulation.steadiness.projected_drift`, the same least-squares
formula; the shortcuts: ``postprocess.oscillation``); the Python side turns the rows into
the summary's dicts and :class:`~flowdivider.simulation.steadiness.Steadiness` records.

Units: times [s], flows [m^3/s], pressures [Pa], position [m], speed [m/s], Eq. 8 error
[points of %].
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from flowdivider.jitable import jitable
from flowdivider.simulation._jit import source_key, stamp, tag, tagged

__all__ = ["COLUMNS", "MEANS", "N_COLUMNS", "STATE_COLUMNS", "drift_rows", "readonly_c",
           "summary_core"]

#: the quantities averaged over a settled window, in the order of the result's columns:
#: the two load flows, the states of :data:`STATE_COLUMNS` and ``Q_s``
MEANS = ("QL1", "QL2", "PL1", "PL2", "Ps", "Pa1", "Pa2", "x", "Qs")
#: the states the core averages (it reads the spool speed too, over the final window)
STATE_COLUMNS = ("PL1", "PL2", "Ps", "Pa1", "Pa2", "x")
_NM = len(MEANS)
#: columns of :func:`summary_core`'s result: the means over the window before the
#: disturbance, then over the end window (``pre_*``, ``end_*``); whether every sample
#: read is finite (1/0); the steady check's projected drift of the Eq. 8 error and its
#: standard error [points], the largest ``|v|`` over the final window [m/s]; the
#: peak-to-peak of ``Q_L1 - Q_L2`` over the oscillation check's tail and whether the
#: tail is monotone (1/0); the smallest ``Q_s`` from the step on
COLUMNS = (*(f"pre_{k}" for k in MEANS), *(f"end_{k}" for k in MEANS), "finite",
           "ess_drift", "ess_drift_stderr", "v_max", "tail_ptp", "tail_monotone",
           "qs_min_after")
N_COLUMNS = len(COLUMNS)
C_FINITE, C_DRIFT, C_SE, C_VMAX, C_PTP, C_MONO, C_QSMIN = range(2 * _NM, N_COLUMNS)


@jitable
def _drift_se(t, e, lo, hi, horizon):
    """``projected_drift`` of one row: ``(|s| horizon, SE(s) horizon)`` of the
    least-squares slope ``s`` of ``e[lo:hi]`` over ``t[lo:hi]`` (ordinary least squares,
    Montgomery & Runger, *Applied Statistics and Probability for Engineers*, Sec. 11-4)."""
    k = hi - lo
    tm = 0.0
    em = 0.0
    for i in range(lo, hi):
        tm += t[i]
        em += e[i - lo]
    tm /= k
    em /= k
    sxx = 0.0
    sxy = 0.0
    for i in range(lo, hi):
        sxx += (t[i] - tm) ** 2
        sxy += (t[i] - tm) * (e[i - lo] - em)
    slope = sxy / sxx
    ss = 0.0
    for i in range(lo, hi):
        r = (e[i - lo] - em) - slope * (t[i] - tm)
        ss += r * r
    se = math.sqrt(max(ss, 0.0) / max(k - 2, 1) / sxx)
    return abs(slope) * horizon, se * horizon


def readonly_c(a: np.ndarray) -> np.ndarray:
    """``a`` as a read-only C-contiguous float64 array (a copy only if it is not C
    float64): the one argument type of :func:`summary_core`'s histories, so that one
    compiled (and cached) specialisation serves every caller."""
    if not (a.dtype == np.float64 and a.flags.c_contiguous):
        a = np.ascontiguousarray(a, dtype=np.float64)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


def _build(key: float):
    @tagged(tag("summary", key), njit(cache=True, nogil=True, error_model="numpy"))
    def summary_core(t, OUT, UU, Y, cols, s1, s2, windows, horizon, states,
                     res):  # pragma: no cover - compiled
        """Fill ``res`` (m, N_COLUMNS) for the runs whose load flows are the columns
        ``cols[0], cols[1]`` of ``OUT`` (m, n, k), whose ``Q_s`` is column ``cols[2]`` of
        ``UU`` (m, n, k'), and whose spool speed and :data:`STATE_COLUMNS` are the
        columns ``cols[3]`` and ``cols[4:10]`` of ``Y`` (m, n, k''), on the times ``t``
        (n,).  The histories are read where they lie (no column is copied out first:
        that had been a fifth of a batch's time).  ``states`` False skips the states
        (their means are NaN: a continuation check reads none).

        ``windows`` (int, 6): the settled windows ``pre0, pre1, end0`` (the end window
        runs to the last sample), the final window's start ``fw0``, the oscillation
        tail's start ``tail0`` and the first sample at or after the step ``k_step``;
        ``s1``, ``s2`` (m,) the desired shares of ``Q_s`` (Eq. 6); ``horizon`` the
        post-disturbance record length [s] the drift is projected over."""
        stamp(key)
        n = t.size
        pre0, pre1, end0, fw0, tail0, k_step = (windows[0], windows[1], windows[2],
                                                windows[3], windows[4], windows[5])
        c1, c2, cs, cv = cols[0], cols[1], cols[2], cols[3]
        e8 = np.empty(n - fw0)
        for r in range(OUT.shape[0]):
            q1, q2, qs, y = OUT[r, :, c1], OUT[r, :, c2], UU[r, :, cs], Y[r]
            finite = True
            for i in range(n):
                if not (math.isfinite(q1[i]) and math.isfinite(q2[i])
                        and math.isfinite(qs[i]) and math.isfinite(y[i, cv])):
                    finite = False
            if states:
                for i in range(n):
                    for j in range(6):
                        if not math.isfinite(y[i, cols[4 + j]]):
                            finite = False
            for c in range(2):
                lo, hi = (pre0, pre1) if c == 0 else (end0, n)
                acc = np.zeros(_NM)
                for i in range(lo, hi):
                    acc[0] += q1[i]
                    acc[1] += q2[i]
                    acc[8] += qs[i]
                if states:
                    for i in range(lo, hi):
                        for j in range(6):
                            acc[2 + j] += y[i, cols[4 + j]]
                else:
                    for j in range(6):
                        acc[2 + j] = np.nan
                for j in range(_NM):
                    res[r, c * _NM + j] = acc[j] / (hi - lo)
            vmax = 0.0
            for i in range(fw0, n):  # the steady check over the final window
                e8[i - fw0] = (abs(q1[i] - s1[r] * qs[i])
                               + abs(q2[i] - s2[r] * qs[i])) / qs[i] * 100.0
                a = abs(y[i, cv])
                vmax = a if (a > vmax or a != a) else vmax  # NaN propagates
            drift, se = _drift_se(t, e8, fw0, n, horizon)
            lo_e = math.inf
            hi_e = -math.inf
            up = True
            down = True
            for i in range(tail0, n):  # the oscillation check's shortcuts
                d = q1[i] - q2[i]
                lo_e = min(lo_e, d)
                hi_e = max(hi_e, d)
                if i > tail0:
                    step = d - (q1[i - 1] - q2[i - 1])
                    up = up and step >= 0.0
                    down = down and step <= 0.0
            qs_min = math.inf
            for i in range(k_step, n):
                qs_min = min(qs_min, qs[i])
            res[r, C_FINITE] = 1.0 if finite else 0.0
            res[r, C_DRIFT] = drift
            res[r, C_SE] = se
            res[r, C_VMAX] = vmax
            res[r, C_PTP] = hi_e - lo_e if n - tail0 > 0 else np.nan
            res[r, C_MONO] = 1.0 if (n - tail0 > 1 and (up or down)) else 0.0
            res[r, C_QSMIN] = qs_min

    @tagged(tag("drift", key), njit(cache=True, nogil=True, error_model="numpy"))
    def drift_rows(t, E, horizon, out):  # pragma: no cover - compiled
        """``out[r] = (drift, stderr)`` of each row of ``E`` (m, n) over ``t`` (n,)."""
        stamp(key)
        for r in range(E.shape[0]):
            out[r, 0], out[r, 1] = _drift_se(t, E[r], 0, t.size, horizon)

    return summary_core, drift_rows


def _sources() -> list[Path]:
    """The files this module's kernels inline (their cache stamp): itself, the cache
    guards and the decorator's module."""
    here = Path(__file__).resolve()
    return [here, here.parent / "_jit.py", here.parents[1] / "jitable.py"]


#: ``summary_core(t, OUT, UU, Y, cols, s1, s2, windows, horizon, states, res)`` and
#: ``drift_rows(t, E, horizon, out)``, compiled
summary_core, drift_rows = _build(source_key(_sources()))
