r"""The arithmetic of the step-test metrics (paper Eqs. 7-14), compiled, one record at a time.

:mod:`flowdivider.analysis.metrics` checks its inputs, then hands the records to
:func:`metric_core`; this module is its only implementation of the formulas (the
trapezoid rule with interpolated end points, the steady-state means, Eqs. 8, 10-14,
the settling time and the drift of the error), written as scalar loops so that one
record costs microseconds instead of a hundred numpy calls (the Python
post-processing of a run was longer than its compiled integration).

Every function is ``jitable``: compiled into :func:`metric_core` (and
:func:`trapezoid_integral`, ``metrics.integrate``), plain Python when called from
Python.  Units: times [s], flows [m^3/s], volumes [m^3].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flowdivider.jitable import jitable
from flowdivider.simulation._jit import source_key, stamp, tag, tagged

__all__ = ["COLUMNS", "interp_at", "metric_core", "trapezoid_integral", "trapezoid_weights"]

#: the columns of :func:`metric_core`'s result, in order: the integrals, means, settling
#: time and drift, then the paper's ratios formed from them (Eqs. 7, 8, 11, 13, 14), the
#: desired flows of Eq. 6, the mean source flow over ``t_cum`` and the steady tests as
#: 1/0 (``settled_early``: the error inside the band over the whole window; ``steady``:
#: that and a drift of at most half the band)
COLUMNS = ("q_l1ss", "q_l2ss", "qs_ss", "ecu", "vs", "settling_time", "ecudy", "ss_drift",
           "ess_percent", "ess_conventional_percent", "ecuss", "ecudy_percent",
           "ecuss_percent", "q_l1d", "q_l2d", "qs_mean", "flow_ratio", "settled_early",
           "steady")
N_COLUMNS = len(COLUMNS)


@jitable
def _first_after(t, x):
    """``np.searchsorted(t, x, side="right")``: the number of samples ``<= x``."""
    lo, hi = 0, t.size
    while lo < hi:
        mid = (lo + hi) // 2
        if t[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jitable
def _bracket(t, x):
    """The interval ``j`` (``t[j] <= x < t[j+1]``, clipped to ``0..n-2``) and the
    weight of ``t[j+1]`` in the linear interpolation at ``x``."""
    j = min(max(_first_after(t, x) - 1, 0), t.size - 2)
    return j, (x - t[j]) / (t[j + 1] - t[j])


@jitable
def interp_at(t, y, x):
    """``np.interp(x, t, y)`` for ``t[0] <= x <= t[-1]`` (linear between samples)."""
    j, f = _bracket(t, x)
    return y[j] + f * (y[j + 1] - y[j])


@jitable
def trapezoid_weights(t, a, b, w):
    """Fill ``w`` (n,) so that ``y @ w`` is the trapezoid integral of the samples
    ``y(t)`` over ``[a, b]`` with the integrand at ``a`` and ``b`` interpolated: each
    node (``a``, the samples strictly inside, ``b``) weighs half its two intervals, and
    the end nodes share theirs between the two samples around them.  Zero if
    ``b <= a``."""
    n = t.size
    for i in range(n):
        w[i] = 0.0
    if b <= a:
        return
    i0 = _first_after(t, a)  # t[i0:i1] in (a, b)
    i1 = _first_after(t, b)
    if i1 > 0 and t[i1 - 1] == b:
        i1 -= 1
    prev = a  # node weights of the samples inside: half of each neighbouring interval
    w_a = 0.0
    for i in range(i0, i1):
        dt = t[i] - prev
        if i == i0:
            w_a = 0.5 * dt
        else:
            w[i - 1] += 0.5 * dt
        w[i] += 0.5 * dt
        prev = t[i]
    dt = b - prev
    if i1 > i0:
        w[i1 - 1] += 0.5 * dt
    else:
        w_a = 0.5 * dt
    w_b = 0.5 * dt
    j, f = _bracket(t, a)
    w[j] += w_a * (1.0 - f)
    w[j + 1] += w_a * f
    j, f = _bracket(t, b)
    w[j] += w_b * (1.0 - f)
    w[j + 1] += w_b * f


@jitable
def _dot(a, b):
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@jitable
def _settling(tp, ep, thr):
    """Settling time [s after ``tp[0]``] and Eq. 12's integral up to it for the error
    ``ep`` at ``tp`` (from the step on): the last time ``|ep| > thr``, interpolated to
    the band edge (0 if never, the end if still out), and the trapezoid integral up to
    there, closed by the point on the band edge."""
    k = tp.size
    j = -1
    for i in range(k - 1, -1, -1):
        if abs(ep[i]) > thr:
            j = i
            break
    if j < 0:
        return 0.0, 0.0
    jj = min(j, k - 2)
    cum = 0.0  # trapezoid integral up to tp[jj]
    for i in range(jj):
        cum += 0.5 * (ep[i + 1] + ep[i]) * (tp[i + 1] - tp[i])
    if j == k - 1:  # still outside at the end
        cum += 0.5 * (ep[k - 1] + ep[k - 2]) * (tp[k - 1] - tp[k - 2])
        return tp[k - 1] - tp[0], cum
    e0, e1 = ep[jj], ep[jj + 1]
    level = thr if e0 > 0 else -thr
    frac = (e0 - level) / (e0 - e1)
    tb = tp[jj] + frac * (tp[jj + 1] - tp[jj])
    return tb - tp[0], cum + 0.5 * (e0 + e0 + frac * (e1 - e0)) * (tb - tp[jj])


@jitable
def _drift(tp, ep, ws, t_end):
    """Change of ``ep`` over ``[ws, t_end]`` from its least-squares straight line, the
    window opened by the point interpolated at ``ws`` [unit of ``ep``]."""
    k0 = _first_after(tp, ws)  # tp[k0:] > ws
    nw = 1 + tp.size - k0
    e_ws = interp_at(tp, ep, ws)
    if nw < 3:
        return abs(ep[tp.size - 1] - e_ws) if nw == 2 else 0.0
    tm = ws
    em = e_ws
    for i in range(k0, tp.size):
        tm += tp[i]
        em += ep[i]
    tm /= nw
    em /= nw
    sxy = (e_ws - em) * (ws - tm)
    sxx = (ws - tm) ** 2
    for i in range(k0, tp.size):
        sxy += (ep[i] - em) * (tp[i] - tm)
        sxx += (tp[i] - tm) ** 2
    return abs(sxy / sxx) * (t_end - ws)


def _build(key: float):
    @tagged(tag("metrics", key), njit(cache=True, nogil=True, error_model="numpy"))
    def metric_core(t, Q1, Q2, QS, s1, s2, step_time, t_cum, band, win, res):
        """Fill ``res`` (m, N_COLUMNS) with the :data:`COLUMNS` of every record (rows of
        ``Q1``, ``Q2``, ``QS`` on the times ``t``; desired shares ``s1``, ``s2``)."""
        stamp(key)
        n = t.size
        m = Q1.shape[0]
        t_end = t[n - 1]
        ws = t_end - win
        w_ss = np.empty(n)
        w_cu = np.empty(n)
        trapezoid_weights(t, ws, t_end, w_ss)
        trapezoid_weights(t, step_time, step_time + t_cum, w_cu)
        k0 = _first_after(t, step_time)  # the samples after the step
        tp = np.empty(1 + n - k0)
        tp[0] = step_time
        for i in range(k0, n):
            tp[1 + i - k0] = t[i]
        ep = np.empty(tp.size)
        for r in range(m):
            q1, q2, qs = Q1[r], Q2[r], QS[r]
            q1ss = _dot(q1, w_ss) / win
            q2ss = _dot(q2, w_ss) / win
            qss = _dot(qs, w_ss) / win
            vs = _dot(qs, w_cu)
            ecu = _dot(q1, w_cu) - _dot(q2, w_cu) - (s1[r] - s2[r]) * vs
            # the error from the steady state, from the step on
            ep[0] = interp_at(t, q1, step_time) - interp_at(t, q2, step_time) - (q1ss - q2ss)
            for i in range(k0, n):
                ep[1 + i - k0] = q1[i] - q2[i] - (q1ss - q2ss)
            ts, ecudy = _settling(tp, ep, band * qss)
            drift = _drift(tp, ep, ws, t_end)
            res[r, 0] = q1ss
            res[r, 1] = q2ss
            res[r, 2] = qss
            res[r, 3] = ecu
            res[r, 4] = vs
            res[r, 5] = ts
            res[r, 6] = ecudy
            res[r, 7] = drift
            # the paper's ratios (Sec. 4); Q_s at steady state > 0 is checked by the caller
            q1d = s1[r] * qss
            q2d = s2[r] * qss
            dss = (q1ss - q1d) - (q2ss - q2d)
            res[r, 8] = (abs(q1ss - q1d) + abs(q2ss - q2d)) / qss * 100.0  # Eq. 8
            res[r, 9] = (q1ss - q2ss) / qss * 100.0  # Eq. 7
            res[r, 10] = dss * t_cum  # Eq. 11
            res[r, 11] = ecudy / vs * 100.0  # Eq. 13
            res[r, 12] = abs(dss) / qss * 100.0  # Eq. 14
            res[r, 13] = q1d
            res[r, 14] = q2d
            res[r, 15] = vs / t_cum
            res[r, 16] = q1d / q2d if q2d > 0 else np.inf
            early = step_time + ts <= t_end - win
            res[r, 17] = 1.0 if early else 0.0
            res[r, 18] = 1.0 if (early and drift <= 0.5 * band * qss) else 0.0

    @tagged(tag("integral", key), njit(cache=True, nogil=True, error_model="numpy"))
    def trapezoid_integral(t, y, a, b):
        """The trapezoid integral of the samples ``y(t)`` over ``[a, b]``
        (:func:`trapezoid_weights`)."""
        stamp(key)
        w = np.empty(t.size)
        trapezoid_weights(t, a, b, w)
        return _dot(y, w)

    return metric_core, trapezoid_integral


def _sources() -> list:
    from pathlib import Path

    here = Path(__file__).resolve()
    return [here, here.parent.parent / "simulation" / "_jit.py",
            here.parent.parent / "jitable.py"]


#: ``metric_core(t, Q1, Q2, QS, s1, s2, step_time, t_cum, band, win, res)`` and
#: ``trapezoid_integral(t, y, a, b)``, compiled
metric_core, trapezoid_integral = _build(source_key(_sources()))
