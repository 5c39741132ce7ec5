"""Input signals as functions of time: constants, steps, ramps, stepper staircases, tables.

Every signal is piecewise linear, with possible jumps.  A scenario combines one signal
per model input (``Qs``, ``phi_frac``, ``A_L1``, ``A_L2``, ``Pc1_cmd``, ``Pc2_cmd``) and
cuts time into segments at every jump, so the integrator restarts at each input
discontinuity and never steps across one; inside a segment the inputs are continuous
and evaluated by linear interpolation on a small table (one code path for both backends).
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.jitable import jitable
from flowdivider.validate import finite, finite_array, positive


class Signal(ABC):
    """A piecewise-linear signal ``u(t)`` with jumps at :meth:`jumps`.

    Values are in the SI unit of the model input the signal feeds; times in [s].
    Between consecutive :meth:`knots` the signal is linear, so a table of its values
    at the knots (:func:`segments`) reproduces it exactly.
    """

    def knots(self) -> np.ndarray:
        """Times [s] where the slope may change (jumps included)."""
        return np.empty(0)

    def jumps(self) -> np.ndarray:
        """Times [s] of discontinuities."""
        return np.empty(0)

    def left(self, t: float) -> float:
        """The limit from the left at ``t`` (equal to :meth:`right` except at a jump)."""
        return self.right(t)

    @abstractmethod
    def right(self, t: float) -> float:
        """The value at ``t`` (the limit from the right at a jump)."""

    def __call__(self, t: float) -> float:
        return self.right(t)


@dataclass(frozen=True)
class Constant(Signal):
    """``value`` at all times."""

    value: float

    def __post_init__(self) -> None:
        finite("signal value", self.value)

    def right(self, t: float) -> float:
        return float(self.value)


@dataclass(frozen=True)
class Step(Signal):
    """``before`` until ``time``, then ``after`` (the value at ``time`` is ``after``)."""

    time: float
    before: float
    after: float

    def __post_init__(self) -> None:
        for n in ("time", "before", "after"):
            finite(f"step {n}", getattr(self, n))

    def knots(self) -> np.ndarray:
        return np.array([self.time])

    def jumps(self) -> np.ndarray:
        return np.array([self.time]) if self.before != self.after else np.empty(0)

    def left(self, t: float) -> float:
        return float(self.before if t <= self.time else self.after)

    def right(self, t: float) -> float:
        return float(self.before if t < self.time else self.after)


@dataclass(frozen=True)
class Ramp(Signal):
    """``v0`` until ``t0``, linear to ``v1`` at ``t1``, then ``v1``."""

    t0: float
    t1: float
    v0: float
    v1: float

    def __post_init__(self) -> None:
        for n in ("t0", "t1", "v0", "v1"):
            finite(f"ramp {n}", getattr(self, n))
        if not self.t1 > self.t0:
            raise ParameterError(f"ramp end t1 = {self.t1:g} s must be after t0 = {self.t0:g} s")

    def knots(self) -> np.ndarray:
        return np.array([self.t0, self.t1])

    def right(self, t: float) -> float:
        return float(np.interp(t, [self.t0, self.t1], [self.v0, self.v1]))


@dataclass(frozen=True)
class Table(Signal):
    """Linear interpolation in a table of times ``t`` [s] and values ``v`` (held
    constant outside it); continuous, so it has knots but no jumps."""

    t: tuple[float, ...]
    v: tuple[float, ...]

    def __post_init__(self) -> None:
        t = finite_array("table t", self.t)
        v = finite_array("table values", self.v)
        if t.size != v.size or t.size < 1:
            raise ParameterError("table t and values must have the same, non-zero length")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("table t must be strictly increasing")

    def knots(self) -> np.ndarray:
        return np.asarray(self.t, dtype=float)

    def right(self, t: float) -> float:
        return float(np.interp(t, self.t, self.v))


#: fraction of ``step_period`` a stepper motor takes to complete one step
STEP_MOVE_FRACTION = 0.1


def stepper(t0: float, v0: float, v1: float, step_size: float, step_period: float,
            ) -> Table:
    """A stepper motor turning from ``v0`` to ``v1`` in steps (each completed quickly).

    Step ``i`` (``i = 0 .. n-1``, ``n = ceil(|v1 - v0| / step_size)``) starts at
    ``t0 + i step_period`` and moves by ``step_size`` (the last one by what is left) in
    ``STEP_MOVE_FRACTION`` of ``step_period`` (a fast but continuous move, as a real
    motor's rotor makes), then dwells until the next step.  Values in the unit of ``v0``,
    times [s].
    """
    for name, val in (("t0", t0), ("v0", v0), ("v1", v1)):
        finite(f"stepper {name}", val)
    positive("stepper step_size", step_size)
    positive("stepper step_period", step_period, "s")
    span = abs(v1 - v0)
    n = int(np.ceil(span / step_size - 1e-12))  # 1e-12: a whole number of steps stays whole
    sign = 1.0 if v1 >= v0 else -1.0
    ts, vs = [t0], [v0]
    for i in range(n):
        # the last step lands exactly on v1 (v0 + n step_size may miss it by a rounding)
        reached = v1 if i == n - 1 else v0 + sign * min((i + 1) * step_size, span)
        ts.append(t0 + i * step_period + STEP_MOVE_FRACTION * step_period)  # end of move
        vs.append(reached)
        if i < n - 1:
            ts.append(t0 + (i + 1) * step_period)  # end of dwell: next move starts
            vs.append(reached)
    return Table(tuple(ts), tuple(vs))


def as_signal(s: Signal | float) -> Signal:
    """``s`` itself if it is a :class:`Signal`, else a :class:`Constant` of it."""
    return s if isinstance(s, Signal) else Constant(float(s))


@dataclass(frozen=True)
class Segment:
    """One stretch ``[t0, t1]`` [s] with continuous inputs: a table ``U`` at times ``T``.

    ``U[0]`` holds the values just after ``t0`` (the right limits), ``U[-1]`` those just
    before ``t1`` (the left limits), so no row of a segment straddles a jump.
    """

    t0: float
    t1: float
    T: np.ndarray  # (K,)
    U: np.ndarray  # (K, n_inputs)


def segments(signals: Sequence[Signal], t_end: float, t_start: float = 0.0) -> list[Segment]:
    """Cut ``[t_start, t_end]`` at every jump of any signal; tabulate the inputs of each piece.

    Each segment's table ``T`` holds its ends and every knot of any signal strictly
    inside; ``U[:, j]`` is signal ``j`` there, so linear interpolation in the table
    (:func:`interp_inputs`) reproduces every piecewise-linear signal exactly.

    The signals are frozen values, so the segments of the same signals over the same
    span are kept (:data:`SEGMENTS_CACHE` of them) and handed out again, their tables
    read-only: an optimiser's candidates and a batch's designs mostly run on the very
    same inputs (the standard test's loads depend on the flows, not on the spool), and
    building them again, and the input series along the output grid
    (:func:`flowdivider.simulation._outputs.inputs_at`), was a tenth of a design's
    Python.  Equal signals give equal tables to the bit (the tables hold ``+0.0`` for a
    zero of either sign, the one pair of equal floats with two bit patterns).
    """
    signals = tuple(signals)
    if isinstance(t_end, float | int) and isinstance(t_start, float | int) and all(
            type(s) in _FROZEN for s in signals):
        try:
            return list(_segments_cached(signals, float(t_end), float(t_start)))
        except TypeError:  # a field that is not hashable (a 0-d array for a number)
            pass
    return _segments(signals, t_end, t_start)  # (or a user's own signal class: it may
    # change)


#: how many signal sets' segments :func:`segments` keeps
SEGMENTS_CACHE = 256
#: the signal classes whose instances are frozen values (a cache key)
_FROZEN = frozenset({Constant, Step, Ramp, Table})


@functools.lru_cache(maxsize=SEGMENTS_CACHE)
def _segments_cached(signals: tuple, t_end: float, t_start: float) -> tuple[Segment, ...]:
    return tuple(Segment(seg.t0, seg.t1, _frozen(seg.T), _frozen(seg.U))
                 for seg in _segments(signals, t_end, t_start))


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only and handed out as a view: numpy refuses to make a view of a
    read-only array writable again, so a kept table stays what it was."""
    a.flags.writeable = False
    return a.view()


def _segments(signals: Sequence[Signal], t_end: float, t_start: float) -> list[Segment]:
    """:func:`segments` itself."""
    varying = [s for s in signals if type(s) is not Constant]  # no knots, no jumps
    jumps = sorted({float(j) for s in varying for j in s.jumps() if t_start < j < t_end})
    edges = [t_start, *jumps, t_end]
    knots = {float(k) for s in varying for k in s.knots()}
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inner = sorted(k for k in knots if a < k < b)
        T = np.array([a, *inner, b]) + 0.0  # (+ 0.0: a zero of either sign is +0.0)
        # one row per table time, built as lists and converted once
        rows = [[s.right(a) for s in signals],
                *([s.right(tk) for s in signals] for tk in inner),
                [s.left(b) for s in signals]]
        out.append(Segment(a, b, T, np.array(rows, dtype=float).reshape(T.size, len(signals))
                           + 0.0))
    return out


@jitable
def interp_inputs(t: float, T: np.ndarray, U: np.ndarray, u: np.ndarray) -> None:
    """Fill ``u`` with the inputs at ``t`` by linear interpolation in a segment table.

    The one input interpolator of both backends: the scipy reference calls it from
    Python, the compiled integrator and the compiled output series inline it
    (``jitable``), so both integrate bitwise the same inputs.

    Parameters
    ----------
    t : float
        Time [s].  Outside ``[T[0], T[-1]]`` the end values are held.
    T : (K,) float array
        Strictly increasing table times [s].
    U : (K, n_inputs) float array
        Inputs at the table times (SI).
    u : (n_inputs,) float array
        Output, ``U[k] + w (U[k+1] - U[k])`` with ``T[k] < t <= T[k+1]`` and
        ``w = (t - T[k]) / (T[k+1] - T[k])``.

    Notes
    -----
    Scalar loops (a bisection, then one row): numba compiles them in a fraction of the
    time of array expressions, and in Python they cost about the same as numpy calls on
    rows this short.  A NaN ``t`` gives NaN inputs.
    """
    n = T.size
    m = U.shape[1]
    if t <= T[0]:
        for j in range(m):
            u[j] = U[0, j]
        return
    if t >= T[n - 1]:
        for j in range(m):
            u[j] = U[n - 1, j]
        return
    lo = 0
    hi = n
    while lo < hi:  # bisect_left: the first index with T[i] >= t
        mid = (lo + hi) // 2
        if T[mid] < t:
            lo = mid + 1
        else:
            hi = mid
    k = max(lo - 1, 0)  # lo = 0 only for a NaN t
    w = (t - T[k]) / (T[k + 1] - T[k])
    for j in range(m):
        u[j] = U[k, j] + w * (U[k + 1, j] - U[k, j])
