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
One vectorised core computes it all, :func:`step_metrics_batch`, over records that
share a time grid; :func:`step_metrics` is that core with one record.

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

from dataclasses import dataclass, fields

import numpy as np

from flowdivider.analysis._metrics_core import COLUMNS as METRIC_COLUMNS
from flowdivider.analysis._metrics_core import N_COLUMNS, metric_core, trapezoid_integral
from flowdivider.errors import ParameterError
from flowdivider.steady import desired_flows, desired_shares
from flowdivider.validate import finite, finite_array, in_range, positive

#: keys of :meth:`StepMetrics.to_dict` promised by the public interface
METRIC_KEYS: tuple[str, ...] = (
    "ess_percent", "ess_conventional_percent", "ecu", "ecuss", "ecudy", "ecudy_percent",
    "ecuss_percent", "settling_time", "t_cum",
)

#: the paper's test time of Eqs. 10, 11 and 13 [s] (Sec. 4: 0.2 s)
T_CUM = 0.2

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


# ---- integrals and interpolation on one time grid, row by row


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
    return float(trapezoid_integral(_plain(np.asarray(t)), _plain(np.asarray(y)), float(a),
                                    float(b)))


# ---- stage 1: the inputs, checked, as rows (m, n) on the times t (n,)


def _finite_rows(name: str, values, n: int) -> np.ndarray:
    """``values`` as finite rows (m, n): one record (1-D) or many (2-D)."""
    if np.ndim(values) != 2:  # one record
        a = finite_array(name, values)[None, :]
    else:
        a = np.ascontiguousarray(values, dtype=float)  # (a column of outputs is strided)
        if not np.isfinite(a).all():
            i, j = np.argwhere(~np.isfinite(a))[0].tolist()
            raise ParameterError(f"{name}[{i}, {j}] = {a[i, j]} must be finite")
    if a.shape[1] != n:
        raise ParameterError(f"{name} has {a.shape[1]} samples but t has {n}; "
                             "they must have the same length")
    return a


def _check_record(t, q_l1, q_l2, step_time, t_cum, band):
    """The record and its timing options checked: ``t`` (n,), ``Q1``, ``Q2`` (m, n)."""
    t = finite_array("t", t)
    if t.size < 3:
        raise ParameterError(f"t has {t.size} samples; at least 3 are needed")
    Q1 = _finite_rows("q_l1", q_l1, t.size)
    Q2 = _finite_rows("q_l2", q_l2, t.size)
    if Q1.shape != Q2.shape:
        raise ParameterError(f"q_l1 has {Q1.shape[0]} rows but q_l2 has {Q2.shape[0]}; "
                             "give one row of each per record")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ParameterError(f"t must be strictly increasing: t[{i}] = {t[i]:g} s is not "
                             f"greater than t[{i - 1}] = {t[i - 1]:g} s (row {i})")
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
    return t, Q1, Q2, step_time, t_cum, band


def _source_flow(qs, Q1: np.ndarray, Q2: np.ndarray, t: np.ndarray, step_time: float):
    """The source flow ``Q_s`` as rows like ``Q1`` [m^3/s], and its name for messages."""
    if qs is None:
        QS, name = Q1 + Q2, "Qs = QL1 + QL2"
    elif np.ndim(qs) == 0:
        QS, name = np.full(Q1.shape, positive("qs", qs, "m^3/s")), "qs"
    else:
        QS, name = _finite_rows("qs", qs, t.size), "qs"
        if QS.shape[0] not in (1, Q1.shape[0]):
            raise ParameterError(f"qs has {QS.shape[0]} rows for {Q1.shape[0]} records; "
                                 "give one row, or one per record")
        QS = np.broadcast_to(QS, Q1.shape)
    bad = (QS <= 0) & (t >= step_time)
    if bad.any():
        r, i = (int(v) for v in np.argwhere(bad)[0])
        row = f"row {i}" if QS.shape[0] == 1 else f"record {r}, row {i}"
        raise ParameterError(f"{name} = {QS[r, i]:g} m^3/s at {row} (t = {t[i]:g} s) "
                             "must be > 0 after the step")
    return QS, name


def _per_record(name: str, value, m: int, check) -> list[float]:
    """A number, or one per record, each value passed through ``check(name, v)``."""
    a = np.ravel(np.asarray(value, dtype=float)).tolist()
    if len(a) not in (1, m):
        raise ParameterError(f"{name} has {len(a)} values for {m} records; give one "
                             "number or one per record")
    for v in set(a):
        check(name, v)
    return a * m if len(a) == 1 else a


def _desired_shares(m: int, phi_frac, flow_ratio, cda_ratio) -> tuple[np.ndarray, ...]:
    """Shares of ``Q_s`` wanted in branch 1 and 2, Eq. 6 (or ``flow_ratio``); (m,) each:
    :func:`~flowdivider.steady.desired_flows` with ``Q_s = 1``, once per distinct key."""
    if flow_ratio is not None:
        keys = [(0.5, 1.0, r) for r in _per_record("flow_ratio", flow_ratio, m, positive)]
    else:
        keys = list(zip(
            _per_record("phi_frac", phi_frac, m, lambda n, v: in_range(n, v, 0.0, 1.0)),
            _per_record("cda_ratio", cda_ratio, m, positive), [None] * m, strict=True))
    shares: dict[tuple, tuple[float, float]] = {}
    for key in keys:
        if key not in shares:  # a batch has few distinct (phi_frac, cda_ratio)
            shares[key] = (desired_shares(key[0], key[1]) if key[2] is None
                           else desired_flows(1.0, *key))
    s = np.array([shares[key] for key in keys], dtype=float)
    return s[:, 0], s[:, 1]


# ---- stage 2: why a record is not steady


def _not_steady(a: dict, r: int, m: int, band: float, win: float, post_len: float) -> str:
    """Why record ``r`` of the metric arrays ``a`` is not steady, for the error message."""
    window = f"[{post_len - win:g}, {post_len:g}] s after the step"
    qss = a["qs_ss"][r]
    if not a["settled_early"][r]:
        why = (f"the error (QL1 - QL1ss) - (QL2 - QL2ss) leaves the band +-{band:g}*Qs "
               f"(+-{band * qss:.3g} m^3/s) {a['settling_time'][r]:g} s after the step, "
               f"inside the steady-state window {window}")
    else:
        why = (f"the error (QL1 - QL1ss) - (QL2 - QL2ss) drifts by {a['ss_drift'][r]:.3g} "
               f"m^3/s over the steady-state window {window}, more than half the band "
               f"({0.5 * band * qss:.3g} m^3/s)")
    which = f" (record {r})" if m > 1 else ""
    return (f"the response{which} is not steady at the end of the record: {why}; give a "
            "longer record, a wider band or another ss_window (or require_steady=False)")


# ---- stage 3: the formulas over rows, and the records


def _plain(a: np.ndarray) -> np.ndarray:
    """``a`` as a writable C-contiguous float64 array (a copy only if it is not one):
    one argument type for the compiled core, so that one compiled (and cached)
    specialisation serves every caller (a simulation's read-only grid, a user's record)."""
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=np.float64, order="C")


def _metric_arrays(t: np.ndarray, Q1: np.ndarray, Q2: np.ndarray, QS: np.ndarray,
                   s1: np.ndarray, s2: np.ndarray, step_time: float, t_cum: float,
                   band: float, win: float, qs_name: str) -> dict[str, np.ndarray]:
    """Eqs. 7-14, settling time and drift of every row, on checked input.

    ``s1``, ``s2`` (m,) are the desired shares of ``Q_s`` (Eq. 6); ``win`` the window.
    The compiled :func:`~flowdivider.analysis._metrics_core.metric_core` computes them
    all (its docstrings give the rules, its :data:`~flowdivider.analysis._metrics_core.
    COLUMNS` the order); here they are checked and named.
    """
    m = Q1.shape[0]
    res = np.empty((m, N_COLUMNS))
    metric_core(*(_plain(a) for a in (t, Q1, Q2, QS, s1, s2)), float(step_time),
                float(t_cum), float(band), float(win), res)
    qss = res[:, _QSS]
    if not np.all(qss > 0):
        r = int(np.flatnonzero(~(qss > 0))[0])
        raise ParameterError(f"{qs_name} = {qss[r]:g} m^3/s at steady state must be > 0")
    if not np.isfinite(res[:, :_N_SUMS]).all():  # the inputs are finite: an overflow
        raise FloatingPointError("overflow in the metrics' sums")
    a = dict(zip(METRIC_COLUMNS, res.T, strict=True))
    a["settled_early"] = a["settled_early"] > 0.5
    a["steady"] = a["steady"] > 0.5
    return a


def _records(a: dict[str, np.ndarray], m: int, **common: float) -> list[StepMetrics]:
    """One :class:`StepMetrics` per row of the arrays ``a``; ``common``: shared fields."""
    cols = {f.name: a[f.name].tolist() for f in fields(StepMetrics) if f.name not in common}
    return [StepMetrics(**{k: v[r] for k, v in cols.items()}, **common) for r in range(m)]


# ---- public functions


def step_metrics_batch(t, q_l1, q_l2, step_time: float, t_cum: float = T_CUM, qs=None,
                       phi_frac=0.5, *, flow_ratio=None, cda_ratio=1.0,
                       band: float = 0.005, ss_window: float | None = None,
                       require_steady: bool = True) -> list[StepMetrics]:
    """:func:`step_metrics` of many records on one time grid, vectorised over them:
    the one implementation of Eqs. 7-14, the settling time and the steadiness check
    (:func:`step_metrics` is it with one record; ``simulate``/``simulate_batch`` use it).

    Parameters
    ----------
    t : array (n,)
        Sample times [s], strictly increasing, shared by every record.
    q_l1, q_l2 : array (m, n) or (n,)
        Load flows ``Q_L1``, ``Q_L2`` [m^3/s], one row per record.
    qs : float, array or None
        Source flow [m^3/s] (> 0 after the step): a number, samples (n,) shared by the
        records, samples per record (m, n), or None for ``Q_L1 + Q_L2``.
    phi_frac, flow_ratio, cda_ratio : float or array (m,)
        As :func:`step_metrics`: one value for every record or one per record.
    step_time, t_cum, band, ss_window, require_steady
        As :func:`step_metrics`, shared; with ``require_steady`` the first record that
        is not steady raises, naming it.

    Returns
    -------
    list of StepMetrics
        One per record, in order.

    Raises
    ------
    ParameterError
        As :func:`step_metrics`, naming the record.
    """
    t, Q1, Q2, step_time, t_cum, band = _check_record(t, q_l1, q_l2, step_time, t_cum, band)
    m = Q1.shape[0]
    s1, s2 = _desired_shares(m, phi_frac, flow_ratio, cda_ratio)
    post_len = float(t[-1]) - step_time  # > 0: step_time is at least t_cum before the end
    win = (min(SS_WINDOW_FRACTION * post_len, SS_WINDOW_MAX) if ss_window is None else
           in_range("ss_window", ss_window, 0.0, post_len, low_open=True, unit="s"))
    with np.errstate(over="raise"):  # flows too large: one clear line
        try:
            QS, qs_name = _source_flow(qs, Q1, Q2, t, step_time)
        except FloatingPointError:
            raise ParameterError(_OVERFLOW) from None
    return _metrics_of(t, Q1, Q2, QS, s1, s2, step_time, t_cum, band, win, qs_name,
                       require_steady)


_OVERFLOW = ("the flows are too large: their sums and integrals overflow float64 (check "
             "the values and their unit)")


def _metrics_of(t, Q1, Q2, QS, s1, s2, step_time: float, t_cum: float, band: float,
                win: float, qs_name: str, require_steady: bool) -> list[StepMetrics]:
    """Stage 3 of :func:`step_metrics_batch` on checked input (and of
    :func:`metrics_rows`): the metric arrays, their finiteness, the steadiness
    requirement and the records."""
    m = Q1.shape[0]
    post_len = float(t[-1]) - step_time
    with np.errstate(over="raise"):
        try:
            a = _metric_arrays(t, Q1, Q2, QS, s1, s2, step_time, t_cum, band, win, qs_name)
        except FloatingPointError:
            raise ParameterError(_OVERFLOW) from None
    finite_rows = np.isfinite(np.array([a[k] for k in _FINITE_KEYS])).all(axis=0)
    if not finite_rows.all():  # defensive: never NaN silently
        r = int(np.flatnonzero(~finite_rows)[0])
        which = f" (record {r})" if m > 1 else ""
        raise ParameterError(f"the metrics{which} are not finite for these inputs")
    if require_steady and not a["steady"].all():
        r = int(np.flatnonzero(~a["steady"])[0])
        raise ParameterError(_not_steady(a, r, m, band, win, post_len))
    return _records(a, m, t_cum=float(t_cum), step_time=float(step_time), band=float(band),
                    ss_window=float(win), record_end=float(post_len))


_FINITE_KEYS = tuple(k for k in METRIC_KEYS if k != "t_cum")
#: the metric core's sums, means, settling time and drift (its first columns), finite
#: for finite flows unless they overflow; and the steady-state source flow's column
_N_SUMS = METRIC_COLUMNS.index("ss_drift") + 1
_QSS = METRIC_COLUMNS.index("qs_ss")


def metrics_rows(t: np.ndarray, Q1: np.ndarray, Q2: np.ndarray, QS: np.ndarray,
                 s1: np.ndarray, s2: np.ndarray, step_time: float, t_cum: float = T_CUM,
                 band: float = 0.005) -> list[StepMetrics]:
    """:func:`step_metrics_batch` (default window, ``require_steady=False``) of records
    that the caller has already checked, as the simulations' post-processing has: ``t``
    (n,) strictly increasing with ``t[0] <= step_time <= t[-1] - t_cum``; ``Q1``,
    ``Q2``, ``QS`` (m, n) finite, C-contiguous, ``QS > 0`` from the step on; ``s1``,
    ``s2`` (m,) the desired shares (Eq. 6).  The same arithmetic
    (:func:`_metrics_of`), without the checks that cost more than the formulas; the
    shapes are checked (the compiled core reads them without bounds checks)."""
    m = np.shape(Q1)[0] if np.ndim(Q1) == 2 else -1
    if (np.ndim(t) != 1 or np.size(t) < 3 or m < 1
            or any(np.shape(a) != (m, np.size(t)) for a in (Q1, Q2, QS))
            or any(np.shape(a) != (m,) for a in (s1, s2))):
        raise ParameterError(f"metrics_rows: t {np.shape(t)}, Q1 {np.shape(Q1)}, Q2 "
                             f"{np.shape(Q2)}, QS {np.shape(QS)}, s1 {np.shape(s1)}, s2 "
                             f"{np.shape(s2)}; t (n,) with n >= 3, the flows (m, n), the "
                             "shares (m,) are needed")
    post_len = float(t[-1]) - step_time
    win = min(SS_WINDOW_FRACTION * post_len, SS_WINDOW_MAX)
    return _metrics_of(t, Q1, Q2, QS, s1, s2, step_time, t_cum, band, win, "qs", False)


def step_metrics(t, q_l1, q_l2, step_time: float, t_cum: float = T_CUM, qs=None,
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
    end points linearly interpolated.  Eq. 12 is implemented as written, positive
    when the transient sends extra flow to branch 1 (the paper's tables use the
    opposite sign: see the module docstring), and integrates to the settling time,
    which may exceed ``t_cum``.  ``E_CU ~ E_CUSS + E_CUDY`` when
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
    for name, v, nd in (("q_l1", q_l1, 1), ("q_l2", q_l2, 1), ("qs", qs, 1),
                        ("phi_frac", phi_frac, 0), ("flow_ratio", flow_ratio, 0),
                        ("cda_ratio", cda_ratio, 0)):
        if np.ndim(v) > nd:  # one record here; step_metrics_batch takes many
            raise ParameterError(f"{name} has shape {np.shape(v)}; step_metrics takes one "
                                 "record (use step_metrics_batch for many)")
    return step_metrics_batch(t, q_l1, q_l2, step_time, t_cum, qs, phi_frac,
                              flow_ratio=flow_ratio, cda_ratio=cda_ratio, band=band,
                              ss_window=ss_window, require_steady=require_steady)[0]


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
    arrs = [np.asarray(finite(name, v)) if np.ndim(v) == 0 else finite_array(name, v)
            for name, v in (("Ps", Ps), ("PL1", PL1), ("PL2", PL2))]
    try:
        out = arrs[0] - np.maximum(arrs[1], arrs[2])
    except ValueError:
        raise ParameterError(
            f"Ps, PL1, PL2 have incompatible shapes {[a.shape for a in arrs]}; "
            "give scalars or arrays of the same length") from None
    return float(out) if out.ndim == 0 else out


__all__ = ["METRIC_KEYS", "T_CUM", "StepMetrics", "integrate", "metrics_rows", "pressure_loss",
           "step_metrics", "step_metrics_batch"]
