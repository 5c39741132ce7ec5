"""Small checks that turn bad numbers into clear :class:`ParameterError` messages.

Every message names the input and the accepted range, as promised by the
command line (``error: <name> = <value> is outside ...``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, refusing non-numbers, NaN and infinities."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r} must be a finite number")
    return v


def in_range(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as a finite float inside the interval, or raise.

    ``low_open``/``high_open`` make the bound exclusive.  The message states the
    interval with the usual bracket notation, e.g. ``(0, 1]``.
    """
    v = finite(name, value)
    ok_low = v > low if low_open else v >= low
    ok_high = v < high if high_open else v <= high
    if not (ok_low and ok_high):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        u = f" {unit}" if unit else ""
        raise ParameterError(
            f"{name} = {v:g}{u} is outside the accepted range {lb}{_fmt(low)}, {_fmt(high)}{hb}{u}"
        )
    return v


def positive(name: str, value: Any, unit: str = "") -> float:
    """A finite number strictly greater than zero."""
    return in_range(name, value, 0.0, math.inf, low_open=True, high_open=True, unit=unit)


def finite_array(name: str, values: Any) -> np.ndarray:
    """A 1-D float array with no NaN or infinity (the first bad index is named)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers") from None
    if a.ndim != 1:
        raise ParameterError(f"{name} must be one-dimensional, got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ParameterError(f"{name}[{bad[0]}] = {a[bad[0]]} must be finite")
    return a


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"
