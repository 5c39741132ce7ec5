"""Input signals as functions of time: constants, steps, ramps, stepper staircases, tables.

Every signal is piecewise linear, with possible jumps.  A scenario combines one signal
per model input (``Qs``, ``phi_frac``, ``A_L1``, ``A_L2``, ``Pc1_cmd``, ``Pc2_cmd``) and
cuts time into segments at every jump, so the integrator restarts at each input
discontinuity and never steps across one; inside a segment the inputs are continuous
and evaluated by linear interpolation on a small table (one code path for both backends).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from flowdivider.errors import ParameterError
from flowdivider.validate import finite, finite_array


class Signal(ABC):
    """A piecewise-linear signal ``u(t)`` with jumps at :meth:`jumps`."""

    def knots(self) -> np.ndarray:  # times where the slope may change
        return np.empty(0)

    def jumps(self) -> np.ndarray:  # times of discontinuities
        return np.empty(0)

    def left(self, t: float) -> float:  # limit from the left
        return self.right(t)

    @abstractmethod
    def right(self, t: float) -> float:  # value (limit from the right)
        """The value at ``t`` (the limit from the right at a jump)."""

    def __call__(self, t: float) -> float:
        return self.right(t)


@dataclass(frozen=True)
class Constant(Signal):
    value: float

    def __post_init__(self) -> None:
        finite("signal value", self.value)

    def right(self, t: float) -> float:
        return float(self.value)


@dataclass(frozen=True)
class Step(Signal):
    """``before`` until ``time``, then ``after``."""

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
    """Linear interpolation in a table (held constant outside it)."""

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


def stepper(t0: float, v0: float, v1: float, step_size: float, step_period: float,
            ) -> Table:
    """A stepper motor turning from ``v0`` to ``v1`` in steps (each completed quickly).

    Each step of ``step_size`` takes 10 % of ``step_period`` (a fast but continuous
    move, as a real motor's rotor does), then dwells.  Values in the unit of ``v0``.
    """
    if step_size <= 0 or step_period <= 0:
        raise ParameterError("stepper step_size and step_period must be > 0")
    n = int(np.ceil(abs(v1 - v0) / step_size - 1e-12))
    sign = 1.0 if v1 >= v0 else -1.0
    ts, vs = [t0], [v0]
    v = v0
    for i in range(n):
        nv = v0 + sign * min((i + 1) * step_size, abs(v1 - v0))
        ts += [t0 + i * step_period + 0.1 * step_period]
        vs += [nv]
        if i < n - 1:
            ts += [t0 + (i + 1) * step_period]
            vs += [nv]
        v = nv
    del v
    return Table(tuple(ts), tuple(vs))


def as_signal(s: Signal | float) -> Signal:
    return s if isinstance(s, Signal) else Constant(float(s))


@dataclass(frozen=True)
class Segment:
    """One stretch of time with continuous inputs: a table ``U`` at times ``T``."""

    t0: float
    t1: float
    T: np.ndarray  # (K,)
    U: np.ndarray  # (K, n_inputs)


def segments(signals: Sequence[Signal], t_end: float, t_start: float = 0.0) -> list[Segment]:
    """Cut ``[t_start, t_end]`` at every jump of any signal; tabulate the inputs of each piece."""
    jumps = sorted({float(j) for s in signals for j in s.jumps() if t_start < j < t_end})
    edges = [t_start, *jumps, t_end]
    knots = {float(k) for s in signals for k in s.knots()}
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inner = sorted(k for k in knots if a < k < b)
        T = np.array([a, *inner, b])
        U = np.empty((T.size, len(signals)))
        for j, s in enumerate(signals):
            U[0, j] = s.right(a)
            for i, tk in enumerate(inner, start=1):
                U[i, j] = s.right(tk)
            U[-1, j] = s.left(b)
        out.append(Segment(a, b, T, U))
    return out


@register_jitable
def interp_inputs(t: float, T: np.ndarray, U: np.ndarray, u: np.ndarray) -> None:
    """Fill ``u`` with the inputs at ``t`` by linear interpolation in a segment table."""
    n = T.size
    if t <= T[0]:
        u[:] = U[0]
        return
    if t >= T[n - 1]:
        u[:] = U[n - 1]
        return
    k = min(max(int(np.searchsorted(T, t)) - 1, 0), n - 2)  # NaN t stays in range
    w = (t - T[k]) / (T[k + 1] - T[k])
    u[:] = U[k] + w * (U[k + 1] - U[k])
