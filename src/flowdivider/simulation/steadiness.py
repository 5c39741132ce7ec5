r"""When is a simulated (or recorded) step response steady?  The documented criterion.

``%E_ss`` (paper Eq. 8) is read from the end of a record, so it is a property of the
valve only if the record ends when the response has stopped changing.  A record is
**steady** when, over its *final window* (the last :data:`WINDOW_FRACTION` of the
record after the disturbance, at least three samples, the window whose means are the
run's ``final`` values):

1. **the spool is at rest**: ``max |v| <= V_REST`` (only when the spool speed is
   known, i.e. for simulations; a measured CSV has no ``v``), and
2. **%E_ss does not drift**: the pointwise Eq. 8 error

   .. math::  e(t) = \frac{|Q_{L1} - Q_{L1d}| + |Q_{L2} - Q_{L2d}|}{Q_s}\,100\ [\%]

   has a least-squares slope ``s`` [points/s] over the window whose projection over
   the post-disturbance record length ``T``, ``|s| T``, is at most
   :data:`DRIFT_TOL` = 0.005 points, or is not significant: ``|s| <= 3 SE(s)``
   (:data:`SIGNIFICANCE`; the standard error of the slope from the scatter about the
   line, which is ~0 for a smooth simulation and only matters for noisy measurements).

Why these numbers
-----------------
* ``|s| T`` is what ``%E_ss`` would still move if the record were made twice as long
  and the trend went on.  A response that settles exponentially with a time constant
  ``tau < T`` moves only ``|s| tau`` more, so the projection over-estimates the
  remaining change (the check errs on the side of "not steady").  The tolerance of
  0.005 points is half the 0.01 points the check must catch (issue 10), so a drift that
  would move ``%E_ss`` by 0.01 points over the next record length fails by a factor 2.
* ``V_REST = 1e-9 m/s``, a tenth of the integrators' absolute tolerance on ``v``
  (``1e-6 STATE_SCALE``, :data:`flowdivider.simulation.reference.ATOL`).  A LuGre spool
  that is *stuck* decays to ``|v| ~ 1e-13 .. 1e-15`` m/s (its remaining motion is
  presliding, ``v -> 0`` exponentially) and the frictionless ideal valve settles to
  ``|v| ~ 2e-10`` m/s within the standard test's 2 s, both below; a spool still
  *sliding* (the Table 4 row-1 rig test cut at 3 s: ``|v| ~ 3e-6`` m/s; the standard
  test at 1 s) fails by three orders of magnitude or more, and a spool caught in the
  moment of sticking (the 430 kPa rig at 3 s: ``9.6e-9`` m/s) is given another record
  rather than judged on a sample of its deceleration.  At the measured sensitivity of
  the rig at 154 kPa (0.2 points of ``%E_ss`` per um of spool travel) a spool moving at
  ``V_REST`` for a whole 2.5 s post-step record would move ``%E_ss`` by 0.0005 points.

A record that is not steady is extended by :func:`flowdivider.simulation.simulate`
(doubling, up to the scenario's ``record_limit``) unless its record is fixed; if it is
still not steady it is reported so (``metrics.steady`` false, ``NOT STEADY`` in the
text).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowdivider.errors import ParameterError

#: spool speed below which the spool is at rest [m/s] (see the module docstring)
V_REST = 1.0e-9
#: largest projected drift of %E_ss over the post-disturbance record [points of %]
DRIFT_TOL = 0.005
#: final window as a fraction of the post-disturbance record [-]
WINDOW_FRACTION = 0.10
#: a drift counts only if its slope exceeds this many standard errors [-]
SIGNIFICANCE = 3.0


@dataclass(frozen=True)
class Steadiness:
    """The steady check of one record (:func:`check_steadiness`), SI units.

    Attributes
    ----------
    steady : bool
        At rest (if the speed is known) and no significant drift of ``%E_ss``.
    at_rest : bool or None
        ``max |v| <= v_rest`` over the final window; None without a speed record.
    v_max : float or None
        Largest spool speed over the final window [m/s]; None without a speed record.
    ess_drift : float
        Projected drift ``|s| T`` of the Eq. 8 error [points of %].
    ess_drift_stderr : float
        Its standard error ``SE(s) T`` [points of %].
    window : tuple of float
        Start and end of the final window [s, record clock].
    horizon : float
        ``T``, the post-disturbance record length [s].
    reason : str
        Why the record is not steady ("" when it is).
    """

    steady: bool
    at_rest: bool | None
    v_max: float | None
    ess_drift: float
    ess_drift_stderr: float
    window: tuple[float, float]
    horizon: float
    reason: str

    def to_dict(self) -> dict:
        d = {f: getattr(self, f) for f in self.__dataclass_fields__}  # flat: no deep copy
        d["window"] = list(self.window)
        return d


def eq8_error(q_l1, q_l2, qs, share1, share2) -> np.ndarray:
    r"""Pointwise Eq. 8 error ``e = (|Q_L1 - s_1 Q_s| + |Q_L2 - s_2 Q_s|)/Q_s 100`` [%].

    Paper Eq. 8 evaluated sample by sample; ``s_1, s_2`` are the shares of ``Q_s`` that
    Eq. 6 wants in each branch (:func:`flowdivider.steady.desired_flows` with
    ``Q_s = 1``).  Arrays broadcast: (m, n) records with (m, 1) shares.

    Parameters
    ----------
    q_l1, q_l2 : array
        Load flows [m^3/s].
    qs : array
        Source flow [m^3/s], > 0.
    share1, share2 : float or array
        Desired shares [-].
    """
    qs = np.asarray(qs, dtype=float)
    return (np.abs(q_l1 - share1 * qs) + np.abs(q_l2 - share2 * qs)) / qs * 100.0


def final_window(t: np.ndarray, step_time: float,
                 fraction: float = WINDOW_FRACTION) -> slice:
    """The samples of the final window: the last ``fraction`` of the record after
    ``step_time``, at least three samples (``t`` sorted)."""
    start = t[-1] - fraction * (t[-1] - step_time)
    i0 = min(int(np.searchsorted(t, start, side="left")), t.size - 3)
    return slice(max(i0, 0), t.size)


def projected_drift(t: np.ndarray, E: np.ndarray, horizon: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    r"""Least-squares slope of each row of ``E`` over ``t``, times ``horizon``.

    .. math::  s = \frac{\sum (t_i - \bar t)(e_i - \bar e)}{\sum (t_i - \bar t)^2},
               \quad SE(s) = \sqrt{\frac{\sum r_i^2 / (n - 2)}{\sum (t_i - \bar t)^2}}

    (ordinary least squares, e.g. Montgomery & Runger, *Applied Statistics and
    Probability for Engineers*, Sec. 11-4; ``r_i`` the residuals).

    Parameters
    ----------
    t : (n,) array
        Sample times of the window [s], n >= 3.
    E : (m, n) array
        The rows (any unit).
    horizon : float
        Time the slope is projected over [s].

    Returns
    -------
    drift, stderr : (m,) arrays
        ``|s| horizon`` and ``SE(s) horizon`` [unit of E].
    """
    from flowdivider.simulation._summary_core import drift_rows

    E = np.atleast_2d(np.array(E, dtype=float))  # writable C copies: one compiled type
    t = np.array(t, dtype=float)
    if t.ndim != 1 or E.ndim != 2 or E.shape[1] != t.size or t.size < 3:
        raise ParameterError(f"projected_drift: E has shape {E.shape} and t {t.shape}; "
                             "rows of E need one value per time, at least 3")
    out = np.empty((E.shape[0], 2))
    drift_rows(t, E, float(horizon), out)
    return out[:, 0], out[:, 1]


def check_steadiness_rows(t, E8, step_time: float, V=None, *, v_rest: float = V_REST,
                          drift_tol: float = DRIFT_TOL) -> list[Steadiness]:
    """:func:`check_steadiness` for many records on one time grid.

    Parameters
    ----------
    t : (n,) array
        Sample times [s], increasing.
    E8 : (m, n) array
        Pointwise Eq. 8 error of each record [%] (:func:`eq8_error`); or only its
        samples in the final window, (m, k) with ``k`` the window's length
        (:func:`final_window`: the rest is never read).
    step_time : float
        Time of the disturbance [s].
    V : (m, n) array, optional
        Spool speed of each record [m/s] (None: a measured record, no rest test).
    v_rest, drift_tol : float
        The tolerances (defaults :data:`V_REST`, :data:`DRIFT_TOL`).
    """
    t = np.asarray(t, dtype=float)
    E8 = np.atleast_2d(np.asarray(E8, dtype=float))
    sel = final_window(t, step_time)
    horizon = float(t[-1] - step_time)
    E8w = E8[:, sel] if E8.shape[1] == t.size else E8
    if E8w.shape[1] != sel.stop - sel.start:
        raise ParameterError(f"E8 has {E8.shape[1]} samples: the record's {t.size} or "
                             f"its final window's {sel.stop - sel.start} are accepted")
    drift, se = projected_drift(t[sel], E8w, horizon)
    vmax = None if V is None else np.abs(np.atleast_2d(V)[:, sel]).max(axis=1)
    return verdict_rows(drift, se, vmax, (float(t[sel][0]), float(t[-1])), horizon,
                        v_rest=v_rest, drift_tol=drift_tol)


def verdict_rows(drift, se, vmax, window: tuple[float, float], horizon: float, *,
                 v_rest: float = V_REST, drift_tol: float = DRIFT_TOL) -> list[Steadiness]:
    """The steady verdicts (the criterion of the module docstring) of records whose
    final-window numbers are known: the projected drift ``drift`` and its standard
    error ``se`` (m,) [points], the largest spool speed ``vmax`` (m,) [m/s] or None,
    over ``window`` [s]; ``horizon`` the post-disturbance record length [s]."""
    drift, se = np.asarray(drift, dtype=float).tolist(), np.asarray(se, dtype=float).tolist()
    vm = None if vmax is None else np.asarray(vmax, dtype=float).tolist()
    out = []
    for r, (dr, sr) in enumerate(zip(drift, se, strict=True)):
        drifting = dr > drift_tol and dr > SIGNIFICANCE * sr
        why = []
        at_rest = None if vm is None else bool(vm[r] <= v_rest)
        if at_rest is False:
            why.append(f"the spool still moves (max |v| = {vm[r]:.2g} m/s over the final "
                       f"window [{window[0]:g}, {window[1]:g}] s, above {v_rest:g} m/s)")
        if drifting:
            why.append(f"%E_ss drifts ({dr:.3g} points projected over the "
                       f"{horizon:g} s after the step, above {drift_tol:g})")
        out.append(Steadiness(
            steady=not why, at_rest=at_rest, v_max=None if vm is None else vm[r],
            ess_drift=dr, ess_drift_stderr=sr, window=window, horizon=horizon,
            reason="; ".join(why)))
    return out


def check_steadiness(t, e8, step_time: float, v=None, *, v_rest: float = V_REST,
                     drift_tol: float = DRIFT_TOL) -> Steadiness:
    """Whether one record is steady at its end (the criterion of the module docstring).

    Parameters
    ----------
    t : (n,) array
        Sample times [s], increasing, ``t[-1] > step_time``.
    e8 : (n,) array
        Pointwise Eq. 8 error [%] (:func:`eq8_error`).
    step_time : float
        Time of the disturbance [s].
    v : (n,) array, optional
        Spool speed [m/s]; None for a measured record (then only the drift is tested).
    v_rest, drift_tol : float
        Tolerances [m/s], [points of %].

    Returns
    -------
    Steadiness
    """
    V = None if v is None else np.asarray(v, dtype=float)[None, :]
    return check_steadiness_rows(t, np.asarray(e8, dtype=float)[None, :], step_time, V,
                                 v_rest=v_rest, drift_tol=drift_tol)[0]


__all__ = ["DRIFT_TOL", "SIGNIFICANCE", "Steadiness", "V_REST", "WINDOW_FRACTION",
           "check_steadiness", "check_steadiness_rows", "eq8_error", "final_window",
           "projected_drift", "verdict_rows"]
