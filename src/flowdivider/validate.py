"""Small checks that turn bad numbers into clear :class:`ParameterError` messages.

Every message names the input and the accepted range, as promised by the
command line (``error: <name> = <value> is outside ...``).
"""

from __future__ import annotations

import math
import numbers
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


def real(name: str, value: Any) -> float:
    """A real number of a numeric type (int, float, numpy real), as a finite float.

    Unlike :func:`finite`, strings (``"0.5"``), booleans, ``None`` and complex numbers
    are refused, not converted: for values that must already be numbers (the Python
    API, ``dataclasses.replace``), where a string is a caller's mistake.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(
            f"{name} = {value!r} must be a real number, not {type(value).__name__}")
    return finite(name, value)


def of_type(name: str, value: Any, types: type | tuple[type, ...], form: str) -> Any:
    """``value`` unchanged if it is an instance of ``types``, else a ParameterError
    naming the argument, the accepted ``form`` and the type given."""
    if not isinstance(value, types):
        shown = repr(value)
        shown = shown if len(shown) <= 60 else shown[:57] + "..."
        raise ParameterError(f"{name} = {shown} must be {form}, not {type(value).__name__}")
    return value


#: units a user may have meant when a number is far outside its plausible range:
#: (unit name, factor to SI), tried in this order
FLOW_HINTS: tuple[tuple[str, float], ...] = (("L/min", 1e-3 / 60.0), ("L/s", 1e-3),
                                             ("cm^3/s", 1e-6))
PRESSURE_HINTS: tuple[tuple[str, float], ...] = (("kPa", 1e3), ("bar", 1e5), ("MPa", 1e6))


def plausible(name: str, value: Any, low: float, high: float, unit: str,
              hints: tuple[tuple[str, float], ...] = ()) -> float:
    """Refuse a finite ``value`` [SI] outside the plausible range ``[low, high]``.

    A value that is valid mathematically but absurd physically (a source flow of
    60 m^3/s, a pressure drop of 154 Pa) is usually a number typed in another unit;
    the message names the first unit of ``hints`` (``(name, factor to SI)``) in which
    it would be plausible::

        Qs = 60 m^3/s is outside the plausible range 1e-06 .. 0.1 m^3/s; did you mean
        60 L/min = 0.001 m^3/s?
    """
    v = finite(name, value)
    if low <= v <= high:
        return v
    msg = f"{name} = {v:g} {unit} is outside the plausible range {_fmt(low)} .. {_fmt(high)} {unit}"
    for hint_unit, factor in hints:
        if low <= v * factor <= high:
            msg += f"; did you mean {v:g} {hint_unit} = {v * factor:.4g} {unit}?"
            break
    else:
        msg += f" (SI units: give it in {unit})"
    raise ParameterError(msg)
