r"""The paper's step-test error metrics (Eqs. 7-14), settling time and pressure loss.

A step test (paper Sec. 4): the valve divides a source flow ``Q_s`` at a steady state,
one load pressure is stepped at ``step_time``, and the two load flows ``Q_L1(t)``,
``Q_L2(t)`` are recorded until they are steady again.  The time origin of every
integral below is the step (``t = 0`` in the paper is ``step_time`` here).

Desired flows ``Q_L1d``, ``Q_L2d`` come from the ideal ratio of Eq. 6 (or a given
ratio) applied to ``Q_s``: ``Q_L1d = Q_s k/(1+k)``, ``Q_L2d = Q_s/(1+k)``.

Steady-state values ``Q_L1ss``, ``Q_L2ss`` (``Q_Lss`` in the paper) are the
time-weighted means over a window at the end of the record (see
:func:`step_metrics`), and the response is checked to really be steady there.

Sign convention.  Eqs. 10-13 are implemented exactly as written: the integrand is
``(Q_L1 - Q_L1d) - (Q_L2 - Q_L2d)`` (Eq. 10) or ``(Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss)``
(Eqs. 12-13), so an error that sends more flow to branch 1 is positive.  The paper's
Tables 4-5 list negative ``E_CUDY`` for tests in which the load pressure of branch 1
*dropped* (which transiently sends more flow to branch 1 and gives a positive value
with Eq. 12 as written); they appear to follow Guo's Eq. 9 sign ``Q_L2 - Q_L1``.
Compare magnitudes with the tables, or negate.

References
----------
Wiens, T., Burton, R., Schoenau, G., Ruan, J. "Optimization and Experimental
Verification of a Variable Ratio Flow Divider Valve", Sec. 4, Eqs. 7-14 and Fig. 6.
Guo (1988) for the cumulative error, paper Eq. 9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.steady import desired_flows
from flowdivider.validate import finite, finite_array, in_range, positive

#: keys of :meth:`StepMetrics.to_dict` promised by the public interface
METRIC_KEYS: tuple[str, ...] = (
    "ess_percent",
    "ess_conventional_percent",
    "ecu",
    "ecuss",
    "ecudy",
    "ecudy_percent",
    "ecuss_percent",
    "settling_time",
    "t_cum",
)

#: default cap on the steady-state window [s]
SS_WINDOW_MAX = 0.05
#: default steady-state window as a fraction of the post-step record [-]
SS_WINDOW_FRACTION = 0.10


@dataclass(frozen=True)
class StepMetrics:
    """Error metrics of one step response (paper Eqs. 7-14), SI units.

    Attributes
    ----------
    ess_percent : float
        Steady-state division error of the variable-ratio valve, Eq. 8 [%] (>= 0).
    ess_conventional_percent : float
        Conventional (50:50) steady-state error, Eq. 7, signed ``(Q_L1ss - Q_L2ss)/Q_s``
        [%].
    ecu : float
        Cumulative error, Eq. 10, over ``[0, t_cum]`` after the step [m^3].
    ecuss : float
        Cumulative steady-state error, Eq. 11 [m^3].
    ecudy : float
        Cumulative dynamic error, Eq. 12, over ``[0, settling_time]`` [m^3]; see the
        module docstring for the sign (the paper's tables are negative).
    ecudy_percent : float
        Eq. 13: ``ecudy`` over the source volume in ``t_cum`` [%], signed.
    ecuss_percent : float
        Eq. 14 [%] (>= 0).
    settling_time : float
        Time after the step [s] of the last instant at which
        ``|(Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss)| > band * Q_s`` (0 if never).
    t_cum : float
        Test time of Eqs. 10-11 and 13 [s].
    q_l1ss, q_l2ss : float
        Steady-state load flows (window means) [m^3/s].
    q_l1d, q_l2d : float
        Desired load flows at steady state (Eq. 6) [m^3/s].
    qs_ss : float
        Source flow at steady state (window mean) [m^3/s]; denominator of Eqs. 7, 8, 14.
    qs_mean : float
        Mean source flow over ``[0, t_cum]`` [m^3/s]; ``qs_mean * t_cum`` is the
        denominator of Eq. 13.
    flow_ratio : float
        Desired ratio ``Q_L1d/Q_L2d`` [-] (``inf`` if all flow is wanted in branch 1).
    step_time : float
        Time of the load step in the record's clock [s].
    band : float
        Settling band as a fraction of ``Q_s`` [-].
    ss_window : float
        Length of the steady-state window at the end of the record [s].
    record_end : float
        Time after the step at which the record ends [s].
    steady : bool
        True if the error stayed inside the band over the whole steady-state window
        (the settling time falls before the window starts) and drifted there by at
        most half the band.
    ss_drift : float
        Change of the Eq. 12 error over the steady-state window from a least-squares
        straight line [m^3/s].
    """

    ess_percent: float
    ess_conventional_percent: float
    ecu: float
    ecuss: float
    ecudy: float
    ecudy_percent: float
    ecuss_percent: float
    settling_time: float
    t_cum: float
    q_l1ss: float
    q_l2ss: float
    q_l1d: float
    q_l2d: float
    qs_ss: float
    qs_mean: float
    flow_ratio: float
    step_time: float
    band: float
    ss_window: float
    record_end: float
    steady: bool
    ss_drift: float

    def to_dict(self, full: bool = False) -> dict:
        """The metric keys of the public interface (SI; percentages as ``0.87``).

        ``full=True`` adds every other field (steady-state flows, window, ...).
        """
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        if full:
            return d
        return {k: d[k] for k in METRIC_KEYS}


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def integrate(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    r"""Trapezoid-rule integral of the samples ``y(t)`` over ``[a, b]``.

    The integrand at ``a`` and ``b`` is linearly interpolated between the neighbouring
    samples, so the end points need not be sample times:

    .. math:: \int_a^b y\,dt \approx \sum_i \tfrac12 (y_i + y_{i+1})(t_{i+1} - t_i)

    over the samples strictly inside ``(a, b)`` plus the two interpolated end points.

    Parameters
    ----------
    t : array
        Strictly increasing times [s] covering ``[a, b]``.
    y : array
        Samples (same length).
    a, b : float
        Limits [s], ``t[0] <= a <= b <= t[-1]``.
    """
    if b <= a:
        return 0.0
    inside = (t > a) & (t < b)
    tt = np.concatenate(([a], t[inside], [b]))
    yy = np.concatenate(([np.interp(a, t, y)], y[inside], [np.interp(b, t, y)]))
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)))


def _strictly_increasing(name: str, t: np.ndarray) -> None:
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ParameterError(
            f"{name} must be strictly increasing: {name}[{i}] = {t[i]:g} s is not greater "
            f"than {name}[{i - 1}] = {t[i - 1]:g} s (row {i})"
        )


def _settling(t: np.ndarray, e: np.ndarray, thr: float, t0: float) -> float:
    """Last time after ``t0`` at which ``|e| > thr``, linearly interpolated [s after t0].

    ``t``/``e`` start at ``t0`` (the first sample is the interpolated value at the step).
    """
    outside = np.flatnonzero(np.abs(e) > thr)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    if i == e.size - 1:
        return float(t[-1] - t0)
    e0, e1 = e[i], e[i + 1]
    level = thr if e0 > 0 else -thr
    frac = (e0 - level) / (e0 - e1)
    return float(t[i] + frac * (t[i + 1] - t[i]) - t0)


def _drift(t: np.ndarray, e: np.ndarray, ws: float, t_end: float) -> float:
    """Change of ``e`` over ``[ws, t_end]`` from a least-squares straight line [same unit]."""
    tw = np.concatenate(([ws], t[t > ws]))
    ew = np.concatenate(([np.interp(ws, t, e)], e[t > ws]))
    if tw.size < 3:
        return float(abs(ew[-1] - ew[0]))
    slope = np.polyfit(tw - tw[0], ew, 1)[0]
    return float(abs(slope) * (t_end - ws))


# --------------------------------------------------------------------------------------
# public functions
# --------------------------------------------------------------------------------------


def step_metrics(t, q_l1, q_l2, step_time: float, t_cum: float = 0.2, qs=None,
                 phi_frac: float = 0.5, *, flow_ratio: float | None = None,
                 cda_ratio: float = 1.0, band: float = 0.005,
                 ss_window: float | None = None,
                 require_steady: bool = True) -> StepMetrics:
    r"""The paper's step-test error metrics, Eqs. 7-14, and the settling time.

    With ``tau = t - step_time`` (the paper's time origin at the load step):

    .. math::
        \%E_{ss}^{conv} &= \frac{Q_{L1ss} - Q_{L2ss}}{Q_s} 100\%            && (7)\\
        \%E_{ss} &= \frac{|Q_{L1ss} - Q_{L1d}| + |Q_{L2ss} - Q_{L2d}|}{Q_s} 100\%
                                                                             && (8)\\
        E_{CU} &= \int_0^{t_{cum}} [(Q_{L1} - Q_{L1d}) - (Q_{L2} - Q_{L2d})]\,d\tau
                                                                             && (10)\\
        E_{CUSS} &= [(Q_{L1ss} - Q_{L1d}) - (Q_{L2ss} - Q_{L2d})]\, t_{cum} && (11)\\
        E_{CUDY} &= \int_0^{t_s} [(Q_{L1} - Q_{L1ss}) - (Q_{L2} - Q_{L2ss})]\,d\tau
                                                                             && (12)\\
        \%E_{CUDY} &= \frac{E_{CUDY}}{Q_s t_{cum}} 100\%                      && (13)\\
        \%E_{CUSS} &= \frac{|(Q_{L1ss} - Q_{L1d}) - (Q_{L2ss} - Q_{L2d})|}{Q_s} 100\%
                                                                             && (14)

    (paper Sec. 4).  Eqs. 7, 8 are evaluated with the steady-state flows.  The
    integrals use the trapezoid rule on the given samples, with the integrand at the
    end points linearly interpolated.  Eq. 12 is implemented as written: positive
    when the transient sends extra flow to branch 1.  The paper's Tables 4-5 give
    negative ``E_CUDY`` for a drop of load pressure 1, i.e. they use the opposite
    sign (Guo's ``Q_L2 - Q_L1``, Eq. 9); compare magnitudes.  Eq. 12 integrates to
    the settling time, which may exceed ``t_cum``.  ``E_CU ~ E_CUSS + E_CUDY`` when
    ``t_s <= t_cum``, short by the part of the transient after ``t_s`` (at most about
    ``band * Q_s`` times its decay time).

    Steady state: ``Q_L1ss``, ``Q_L2ss`` (and ``Q_s``, ``Q_L1d``, ``Q_L2d`` when ``qs`` is
    an array) are the time-weighted means (trapezoid rule) over the last ``ss_window``
    seconds of the record; by default the smaller of 10 % of the post-step record and
    0.05 s.  The response counts as steady if (1) the error of Eq. 12 stays inside the
    settling band over that whole window, i.e. ``step_time + settling_time`` is not
    later than the window start, and (2) its least-squares straight-line trend over
    the window changes it by at most half the band, ``0.5 * band * Q_s`` (a slow
    drift that (1) alone would miss).

    Settling time ``t_s``: the last time after the step at which
    ``|(Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss)| > band * Q_s`` (``Q_s`` its steady value),
    interpolated linearly between samples; 0 if the error is never outside the band.

    Parameters
    ----------
    t : array
        Sample times [s], strictly increasing.
    q_l1, q_l2 : array
        Load flows ``Q_L1``, ``Q_L2`` [m^3/s], same length as ``t``.
    step_time : float
        Time of the load step [s]; the record must extend at least ``t_cum`` beyond it.
    t_cum : float
        Test time of Eqs. 10, 11, 13 [s], > 0 (paper: 0.2 s).
    qs : float, array or None
        Source flow ``Q_s`` [m^3/s] (> 0): a constant, samples at ``t``, or None for
        ``Q_L1 + Q_L2``.
    phi_frac : float
        Spool angle ``phi/phi0`` [-] in [0, 1] for the desired ratio of Eq. 6.
    flow_ratio : float, optional
        Desired ``Q_L1/Q_L2`` [-] (> 0); overrides ``phi_frac`` and ``cda_ratio``.
    cda_ratio : float
        ``Cd1 A_o1/(Cd2 A_o2)`` [-] in Eq. 6.
    band : float
        Settling band as a fraction of ``Q_s`` [-], in (0, 1); default 0.005 (0.5 %).
    ss_window : float, optional
        Steady-state window at the end of the record [s], in
        ``(0, t[-1] - step_time]``.
    require_steady : bool
        If True (default) a response that is not steady over the window raises
        :class:`ParameterError`; if False the metrics are returned with
        ``steady=False``.

    Returns
    -------
    StepMetrics

    Raises
    ------
    ParameterError
        For arrays of different length, non-finite or non-increasing samples, a step
        time without ``t_cum`` of record after it, out-of-range options, a non-positive
        source flow, or (with ``require_steady``) a response that is not steady.
    """
    t = finite_array("t", t)
    q1 = finite_array("q_l1", q_l1)
    q2 = finite_array("q_l2", q_l2)
    if t.size < 3:
        raise ParameterError(f"t has {t.size} samples; at least 3 are needed")
    for name, a in (("q_l1", q1), ("q_l2", q2)):
        if a.size != t.size:
            raise ParameterError(f"{name} has {a.size} samples but t has {t.size}; "
                                 "they must have the same length")
    _strictly_increasing("t", t)
    t_cum = positive("t_cum", t_cum, "s")
    band = in_range("band", band, 0.0, 1.0, low_open=True, high_open=True)
    t0, t_end = float(t[0]), float(t[-1])
    latest = t_end - t_cum
    if latest < t0:
        raise ParameterError(
            f"t_cum = {t_cum:g} s is longer than the record ({t_end - t0:g} s, "
            f"t from {t0:g} to {t_end:g} s); the step needs t_cum of record after it")
    step_time = finite("step_time", step_time)
    if not t0 <= step_time <= latest:
        raise ParameterError(
            f"step_time = {step_time:g} s is outside the accepted range [{t0:g}, {latest:g}] s"
            f" (the record runs from {t0:g} to {t_end:g} s and t_cum = {t_cum:g} s of it "
            "must follow the step)")

    if qs is None:
        qs_arr = q1 + q2
        qs_name = "Qs = QL1 + QL2"
    elif np.ndim(qs) == 0:
        qs_arr = np.full(t.size, positive("qs", qs, "m^3/s"))
        qs_name = "qs"
    else:
        qs_arr = finite_array("qs", qs)
        if qs_arr.size != t.size:
            raise ParameterError(f"qs has {qs_arr.size} samples but t has {t.size}; "
                                 "they must have the same length")
        qs_name = "qs"
    post = t >= step_time
    if np.any(qs_arr[post] <= 0):
        i = int(np.flatnonzero(post & (qs_arr <= 0))[0])
        raise ParameterError(f"{qs_name} = {qs_arr[i]:g} m^3/s at row {i} (t = {t[i]:g} s) "
                             "must be > 0 after the step")
    if flow_ratio is not None:
        k = positive("flow_ratio", flow_ratio)
        q1d_arr, q2d_arr = desired_flows(qs_arr, flow_ratio=k)
    else:
        phi_frac = in_range("phi_frac", phi_frac, 0.0, 1.0)
        cda_ratio = positive("cda_ratio", cda_ratio)
        q1d_arr, q2d_arr = desired_flows(qs_arr, phi_frac, cda_ratio)
    q1d_arr = np.asarray(q1d_arr, dtype=float)
    q2d_arr = np.asarray(q2d_arr, dtype=float)

    # steady-state window at the end of the record
    post_len = t_end - step_time
    if ss_window is None:
        win = min(SS_WINDOW_FRACTION * post_len, SS_WINDOW_MAX)
        if win <= 0:
            raise ParameterError("the record ends at the step; no steady state after it")
    else:
        win = in_range("ss_window", ss_window, 0.0, post_len, low_open=True, unit="s")
    ws = t_end - win

    def wmean(y: np.ndarray) -> float:
        return integrate(t, y, ws, t_end) / win

    q1ss, q2ss, qss = wmean(q1), wmean(q2), wmean(qs_arr)
    q1d, q2d = wmean(q1d_arr), wmean(q2d_arr)
    if not qss > 0:
        raise ParameterError(f"{qs_name} = {qss:g} m^3/s at steady state must be > 0")

    # Eqs. 7, 8, 14 (steady state)
    ess_conv = (q1ss - q2ss) / qss * 100.0
    ess = (abs(q1ss - q1d) + abs(q2ss - q2d)) / qss * 100.0
    dss = (q1ss - q1d) - (q2ss - q2d)
    ecuss_pct = abs(dss) / qss * 100.0
    # Eq. 11
    ecuss = dss * t_cum
    # Eq. 10
    t1 = step_time + t_cum
    ecu = integrate(t, (q1 - q1d_arr) - (q2 - q2d_arr), step_time, t1)
    vs = integrate(t, qs_arr, step_time, t1)  # source volume in t_cum (Q_s t_cum)
    # settling time and Eqs. 12-13
    e = (q1 - q1ss) - (q2 - q2ss)
    tp = np.concatenate(([step_time], t[t > step_time]))
    ep = np.concatenate(([np.interp(step_time, t, e)], e[t > step_time]))
    ts = _settling(tp, ep, band * qss, step_time)
    ecudy = integrate(t, e, step_time, step_time + ts)
    ecudy_pct = ecudy / vs * 100.0
    drift = _drift(t, e, ws, t_end)
    settled_early = step_time + ts <= ws
    steady = bool(settled_early and drift <= 0.5 * band * qss)
    if require_steady and not steady:
        window = f"[{ws - step_time:g}, {post_len:g}] s after the step"
        if not settled_early:
            why = (f"the error (QL1 - QL1ss) - (QL2 - QL2ss) leaves the band +-{band:g}*Qs "
                   f"(+-{band * qss:.3g} m^3/s) {ts:g} s after the step, inside the "
                   f"steady-state window {window}")
        else:
            why = (f"the error (QL1 - QL1ss) - (QL2 - QL2ss) drifts by {drift:.3g} m^3/s over "
                   f"the steady-state window {window}, more than half the band "
                   f"({0.5 * band * qss:.3g} m^3/s)")
        raise ParameterError(
            f"the response is not steady at the end of the record: {why}; give a longer "
            "record, a wider band or another ss_window (or require_steady=False)")
    out = (ess, ess_conv, ecu, ecuss, ecudy, ecudy_pct, ecuss_pct, ts)
    if not all(math.isfinite(v) for v in out):  # defensive: never NaN silently
        raise ParameterError("the metrics are not finite for these inputs")
    return StepMetrics(
        ess_percent=float(ess), ess_conventional_percent=float(ess_conv), ecu=float(ecu),
        ecuss=float(ecuss), ecudy=float(ecudy), ecudy_percent=float(ecudy_pct),
        ecuss_percent=float(ecuss_pct), settling_time=float(ts), t_cum=float(t_cum),
        q_l1ss=float(q1ss), q_l2ss=float(q2ss), q_l1d=float(q1d), q_l2d=float(q2d),
        qs_ss=float(qss), qs_mean=float(vs / t_cum),
        flow_ratio=float(q1d / q2d) if q2d > 0 else math.inf,
        step_time=float(step_time), band=float(band), ss_window=float(win),
        record_end=float(post_len), steady=steady, ss_drift=float(drift),
    )


def pressure_loss(Ps, PL1, PL2):
    r"""Pressure loss of the divider: the drop in the branch with the greater load.

    .. math:: \Delta P_{loss} = P_s - \max(P_{L1}, P_{L2})

    (paper Sec. 4: "the lowest pressure drop in the branch with the greatest load
    pressure"; the other branch must drop at least the load difference more).

    Parameters
    ----------
    Ps : float or array
        Inlet (source) pressure [Pa].
    PL1, PL2 : float or array
        Load pressures [Pa] (broadcast against ``Ps``).

    Returns
    -------
    float or array
        ``Ps - max(PL1, PL2)`` [Pa]; a float for scalar inputs.
    """
    arrs = []
    for name, v in (("Ps", Ps), ("PL1", PL1), ("PL2", PL2)):
        if np.ndim(v) == 0:
            arrs.append(np.asarray(finite(name, v)))
        else:
            arrs.append(finite_array(name, v))
    try:
        out = arrs[0] - np.maximum(arrs[1], arrs[2])
    except ValueError:
        raise ParameterError(
            f"Ps, PL1, PL2 have incompatible shapes {[a.shape for a in arrs]}; "
            "give scalars or arrays of the same length") from None
    return float(out) if out.ndim == 0 else out


__all__ = ["METRIC_KEYS", "StepMetrics", "integrate", "pressure_loss", "step_metrics"]


# --------------------------------------------------------------------------------------
# many responses on one time grid (simulate_batch)
# --------------------------------------------------------------------------------------


def _interp_rows(t: np.ndarray, Y: np.ndarray, x: float) -> np.ndarray:
    """``np.interp(x, t, Y[i])`` for every row (``t[0] <= x <= t[-1]``)."""
    j = min(max(int(np.searchsorted(t, x, side="right")) - 1, 0), t.size - 2)
    w = (x - t[j]) / (t[j + 1] - t[j])
    return Y[:, j] + w * (Y[:, j + 1] - Y[:, j])


def _integrate_rows(t: np.ndarray, Y: np.ndarray, a: float, b: float) -> np.ndarray:
    """:func:`integrate` of every row of ``Y`` over the same ``[a, b]``."""
    if b <= a:
        return np.zeros(Y.shape[0])
    inside = (t > a) & (t < b)
    tt = np.concatenate(([a], t[inside], [b]))
    YY = np.column_stack([_interp_rows(t, Y, a), Y[:, inside], _interp_rows(t, Y, b)])
    return (0.5 * (YY[:, 1:] + YY[:, :-1])) @ np.diff(tt)


def step_metrics_rows(t, Q1, Q2, step_time: float, qs: np.ndarray, *, t_cum: float = 0.2,
                      phi_frac: float = 0.5, cda_ratio=1.0, band: float = 0.005
                      ) -> list[dict]:
    """:func:`step_metrics` for many responses sampled on one time grid, vectorised.

    For batches of simulated responses (``simulate_batch``): rows of ``Q1``, ``Q2``
    (m, n) [m^3/s] on the times ``t`` (n,), a constant source flow per row ``qs``
    (m,) [m^3/s] and a ``cda_ratio`` per row (or one).  The same equations, windows and
    settling rule as :func:`step_metrics` with the default ``ss_window`` and
    ``require_steady=False`` (``tests/test_metrics_rows.py`` checks them equal row by
    row); the inputs are trusted, so only shapes are checked.  Returns one
    ``StepMetrics.to_dict()``-style dict per row, plus ``steady``.
    """
    t = np.asarray(t, dtype=float)
    Q1 = np.atleast_2d(np.asarray(Q1, dtype=float))
    Q2 = np.atleast_2d(np.asarray(Q2, dtype=float))
    m = Q1.shape[0]
    if Q2.shape != Q1.shape or Q1.shape[1] != t.size:
        raise ParameterError(f"Q1, Q2 must both be (m, {t.size}); got {Q1.shape}, {Q2.shape}")
    qs = np.broadcast_to(np.asarray(qs, dtype=float), (m,))
    k = np.broadcast_to(np.asarray(cda_ratio, dtype=float), (m,))
    t_end = float(t[-1])
    # desired flows, Eq. 6: Q_L1d/Q_L2d = k sqrt((1-F)/F), Q_L1d + Q_L2d = Q_s
    q1d = np.empty(m)
    q2d = np.empty(m)
    for i in range(m):
        q1d[i], q2d[i] = desired_flows(qs[i], phi_frac, float(k[i]))
    win = min(SS_WINDOW_FRACTION * (t_end - step_time), SS_WINDOW_MAX)
    ws = t_end - win
    q1ss = _integrate_rows(t, Q1, ws, t_end) / win
    q2ss = _integrate_rows(t, Q2, ws, t_end) / win
    qss = qs  # constant source flow: its window mean is itself
    ess_conv = (q1ss - q2ss) / qss * 100.0
    ess = (np.abs(q1ss - q1d) + np.abs(q2ss - q2d)) / qss * 100.0
    dss = (q1ss - q1d) - (q2ss - q2d)
    ecuss_pct = np.abs(dss) / qss * 100.0
    ecuss = dss * t_cum
    t1 = step_time + t_cum
    ecu = _integrate_rows(t, (Q1 - q1d[:, None]) - (Q2 - q2d[:, None]), step_time, t1)
    vs = qs * t_cum
    E = (Q1 - q1ss[:, None]) - (Q2 - q2ss[:, None])
    after = t > step_time
    tp = np.concatenate(([step_time], t[after]))
    Ep = np.column_stack([_interp_rows(t, E, step_time), E[:, after]])
    thr = band * qss
    out = []
    # cumulative trapezoid of Ep on tp, for the integral up to each row's settling time
    cum = np.concatenate([np.zeros((m, 1)),
                          np.cumsum(0.5 * (Ep[:, 1:] + Ep[:, :-1]) * np.diff(tp), axis=1)],
                         axis=1)
    # drift: least-squares slope of E over the steady window [ws, t_end]
    tw = np.concatenate(([ws], t[t > ws]))
    Ew = np.column_stack([_interp_rows(t, E, ws), E[:, t > ws]])
    x = tw - tw[0]
    xc = x - x.mean()
    slope = ((Ew - Ew.mean(axis=1, keepdims=True)) @ xc) / (xc @ xc)
    drift = np.abs(slope) * (t_end - ws)
    for i in range(m):
        outside = np.flatnonzero(np.abs(Ep[i]) > thr[i])
        if outside.size == 0:
            ts, ecudy = 0.0, 0.0
        else:
            j = int(outside[-1])
            if j == Ep.shape[1] - 1:
                ts = float(tp[-1] - step_time)
                ecudy = float(cum[i, -1])
            else:
                e0, e1 = Ep[i, j], Ep[i, j + 1]
                level = thr[i] if e0 > 0 else -thr[i]
                frac = (e0 - level) / (e0 - e1)
                tb = tp[j] + frac * (tp[j + 1] - tp[j])
                ts = float(tb - step_time)
                eb = e0 + frac * (e1 - e0)
                ecudy = float(cum[i, j] + 0.5 * (e0 + eb) * (tb - tp[j]))
        steady = bool(step_time + ts <= ws and drift[i] <= 0.5 * band * qss[i])
        out.append({
            "ess_percent": float(ess[i]), "ess_conventional_percent": float(ess_conv[i]),
            "ecu": float(ecu[i]), "ecuss": float(ecuss[i]), "ecudy": ecudy,
            "ecudy_percent": ecudy / float(vs[i]) * 100.0,
            "ecuss_percent": float(ecuss_pct[i]), "settling_time": ts, "t_cum": float(t_cum),
            "steady": steady,
        })
    return out
