r"""Sustained oscillation in a time response: the time-domain counterpart of an
unstable eigenvalue pair (:mod:`flowdivider.analysis.stability`).

:func:`detect_oscillation` looks at a simulated (or measured) response after it
should have settled: resampled uniformly, detrended, cut into windows whose
amplitudes and zero crossings (:func:`zero_crossings`) say whether it keeps
oscillating, decays, or only drifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.validate import finite_array, in_range, positive

#: fewest samples the analysed span must hold
MIN_SAMPLES = 8
#: hysteresis of the zero-crossing count, as a fraction of the amplitude [-]
CROSSING_HYSTERESIS = 0.01


@dataclass(frozen=True)
class OscillationResult:
    """Whether a response keeps oscillating after ``t_after``.

    ``amplitudes``: half the peak-to-peak of the detrended signal in each window
    [signal unit]; ``growth_ratio``: last window's amplitude over the first's [-];
    ``frequency`` [Hz] and ``period`` [s] from the zero crossings of the detrended
    signal (``None`` when there are fewer than two crossings); ``cycles_per_window``
    the smallest number of half-cycles in a window over two; ``floor`` the amplitude
    below which the signal counts as settled [signal unit].
    """

    oscillating: bool
    amplitude: float
    amplitudes: tuple
    growth_ratio: float
    frequency: float | None
    period: float | None
    cycles_per_window: float
    floor: float
    reason: str


def zero_crossings(t: np.ndarray, r: np.ndarray, hyst: float) -> np.ndarray:
    """Times [s] where ``r`` changes sign, with a hysteresis band ``+-hyst`` against noise.

    Samples inside the band keep the previous sign; a crossing is counted where the
    (band-filtered) sign flips, interpolated linearly between the two samples around
    it.  Vectorised: the band's hold is a forward fill of the last non-zero sign.
    """
    s = np.where(r > hyst, 1, np.where(r < -hyst, -1, 0))
    nz = np.flatnonzero(s)
    if nz.size < 2:
        return np.empty(0)
    flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]  # first sample of each new sign
    if flips.size == 0:
        return np.empty(0)
    i0 = flips - 1
    t0, t1, r0, r1 = t[i0], t[flips], r[i0], r[flips]
    with np.errstate(divide="ignore", invalid="ignore"):
        tz = np.where(r1 != r0, t0 + (t1 - t0) * (0.0 - r0) / (r1 - r0), t1)
    return tz



def _checked_record(t, y, t_after, rel_tol, n_windows, min_cycles):
    """Validated ``t``, ``y``, ``t_after``, ``n_windows`` and the samples after ``t_after``."""
    t = finite_array("t", t)
    y = finite_array("y", y)
    if t.shape != y.shape:
        raise ParameterError(f"t and y must have the same length, got {t.size} and {y.size}")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ParameterError("t must be strictly increasing with at least two samples")
    ta = in_range("t_after", t_after, t[0], t[-1], high_open=True, unit="s")
    in_range("rel_tol", rel_tol, 0.0, 1.0, low_open=True, high_open=True)
    positive("min_cycles", min_cycles)
    if int(n_windows) != n_windows or n_windows < 2:
        raise ParameterError(f"n_windows = {n_windows!r} must be a whole number >= 2")
    n_sel = int(np.count_nonzero(t >= ta))
    if n_sel < MIN_SAMPLES:
        raise ParameterError(f"only {n_sel} samples after t_after = {ta:g} s; "
                             f"need >= {MIN_SAMPLES}")
    return t, y, ta, int(n_windows), n_sel


def _period(tu: np.ndarray, yu: np.ndarray, floor: float) -> float | None:
    """Period [s] from the zero crossings of the whole span less its least-squares
    line (``None`` with fewer than two crossings)."""
    coef = np.polyfit(tu - tu[0], yu, 1)
    ru = yu - np.polyval(coef, tu - tu[0])
    tc = zero_crossings(tu, ru, CROSSING_HYSTERESIS * max(0.5 * float(np.ptp(ru)), floor))
    return 2.0 * float(np.mean(np.diff(tc))) if tc.size >= 2 else None


def _detrended(tu: np.ndarray, yu: np.ndarray, period: float | None
               ) -> tuple[np.ndarray, np.ndarray]:
    """The signal less its trend: less the moving average over one period (which
    removes a sinusoid of that period exactly and keeps a linear trend exactly), or,
    without a usable period, less its least-squares line."""
    if period is not None:
        w = int(round(period / (tu[1] - tu[0]))) | 1   # odd, so the average is centred
        if 1 < w < tu.size // 2:
            cs = np.concatenate([[0.0], np.cumsum(yu)])
            ma = (cs[w:] - cs[:-w]) / w
            h = (w - 1) // 2
            return tu[h:h + ma.size], yu[h:h + ma.size] - ma
    coef = np.polyfit(tu - tu[0], yu, 1)
    return tu, yu - np.polyval(coef, tu - tu[0])


def _window_amplitudes(tr: np.ndarray, rr: np.ndarray, n_windows: int, floor: float
                       ) -> tuple[list[float], float]:
    """Per window, half the peak-to-peak; and the fewest cycles found in a window."""
    edges = np.linspace(0, tr.size, n_windows + 1).astype(int)
    amps, half_cycles = [], []
    for k in range(n_windows):
        tw, r = tr[edges[k]:edges[k + 1]], rr[edges[k]:edges[k + 1]]
        amps.append(0.5 * float(np.ptp(r)))
        half_cycles.append(zero_crossings(tw, r, CROSSING_HYSTERESIS
                                          * max(amps[-1], floor)).size)
    return amps, min(half_cycles) / 2.0


def _verdict(amps: list[float], cycles: float, floor: float, rel_tol: float,
             min_cycles: float, freq: float | None) -> tuple[bool, str, float]:
    """``(oscillating, reason, growth_ratio)`` from the window amplitudes."""
    growth = amps[-1] / amps[0] if amps[0] > 0 else (math.inf if amps[-1] > 0 else 1.0)
    if amps[-1] <= floor:
        return False, f"settled: amplitude {amps[-1]:.3g} below the floor {floor:.3g}", growth
    if cycles < min_cycles:
        return False, (f"no oscillation: {cycles:g} cycles in the sparsest window "
                       f"(< {min_cycles:g}); a trend or a single transient"), growth
    if growth < 1.0 - rel_tol:
        return False, f"decaying: amplitude ratio last/first window {growth:.3g}", growth
    return True, (f"sustained: amplitude ratio last/first window {growth:.3g}"
                  + (f", {freq:.4g} Hz" if freq else "")), growth


def detect_oscillation(
    t,
    y,
    t_after: float,
    *,
    rel_tol: float = 0.1,
    n_windows: int = 4,
    atol: float | None = None,
    min_cycles: float = 1.0,
) -> OscillationResult:
    r"""Detect a sustained oscillation in a response after it should have settled.

    The part of ``y(t)`` with ``t >= t_after`` is resampled uniformly (linear
    interpolation; solver output is not uniform) and cut into ``n_windows`` equal
    windows.  The signal is detrended (slow drift and the settled value do not
    count): by its moving average over one period of the detected frequency, which
    removes a sinusoid of that period and keeps a linear trend exactly, or by a
    least-squares line when there is no period.  In each window the amplitude ``a_k``
    is half the peak-to-peak of the detrended signal.  The response oscillates when

    * the last window's amplitude exceeds the floor ``atol``,
    * it has not decayed: ``a_last >= (1 - rel_tol) a_first`` (a mode with damping
      ``sigma`` decays by ``exp(-sigma T)`` over the span ``T`` between the windows'
      centres), and
    * every window holds at least ``min_cycles`` cycles (two zero crossings of the
      detrended signal per cycle) - a trend is not an oscillation.

    The frequency is half the number of zero crossings per unit time of the
    detrended signal over the whole analysed span, with crossing times interpolated.

    Parameters
    ----------
    t : (n,) array
        Time [s], strictly increasing.
    y : (n,) array
        Signal (any unit).
    t_after : float
        Start of the analysed span [s]; at least 8 samples must follow it.
    rel_tol : float
        Accepted relative decay of the amplitude across the span, in (0, 1).
    n_windows : int
        Number of windows, >= 2.
    atol : float, optional
        Amplitude floor [signal unit]; default ``1e-3`` times the peak-to-peak of
        ``y`` over the whole record, so that the size of the disturbance (or of the
        oscillation itself) sets the scale and integrator noise at the tolerance level
        does not count.
    min_cycles : float
        Cycles required in each window, > 0.

    Returns
    -------
    OscillationResult
    """
    t, y, ta, n_windows, n_sel = _checked_record(t, y, t_after, rel_tol, n_windows,
                                                 min_cycles)
    floor = (1e-3 * float(np.ptp(y)) if atol is None
             else in_range("atol", atol, 0.0, math.inf))
    floor = max(floor, 1e-300)
    tu = np.linspace(ta, t[-1], max(64 * n_windows, 2 * n_sel))
    yu = np.interp(tu, t, y)
    period = _period(tu, yu, floor)
    freq = None if period is None else 1.0 / period
    amps, cycles = _window_amplitudes(*_detrended(tu, yu, period), n_windows, floor)
    ok, reason, growth = _verdict(amps, cycles, floor, rel_tol, min_cycles, freq)
    return OscillationResult(
        oscillating=ok, amplitude=amps[-1], amplitudes=tuple(amps),
        growth_ratio=float(growth), frequency=freq, period=period, cycles_per_window=cycles,
        floor=floor, reason=reason,
    )


__all__ = ["OscillationResult", "detect_oscillation", "zero_crossings"]
