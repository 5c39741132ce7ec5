"""How the report prints numbers: significant figures, the paper's values as published,
and SI values with engineering units beside.

* :func:`fmt` shows a computed value to a fixed number of significant figures (3 by
  default) and keeps trailing zeros, so ``0.30`` never shrinks to ``0.3`` (one
  figure) and every metric in a column carries the same precision.
* :func:`fmt_paper` shows a number from the paper as published (``0.87`` stays
  ``0.87``: padding it to ``0.870`` would claim a precision the paper does not give).
* :func:`with_unit` shows an SI value with its unit and, where a valve engineer reads
  another unit, that one beside it (``0.0133 m (13.3 mm)``, ``7.91e+06 Pa (7.91 MPa)``).
"""

from __future__ import annotations

import math

#: significant figures of every computed number in the report
DIGITS = 3


def fmt(v: object, digits: int = DIGITS) -> str:
    """``v`` to ``digits`` significant figures, trailing zeros kept (``0.300``, ``2.17``,
    ``7.91e+06``); ``"-"`` for None, ``"n/a"`` for NaN, ``"0"`` for zero; a value that is
    not a number is returned as text."""
    if v is None:
        return "-"
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(f):
        return "n/a"
    if math.isinf(f):
        return "inf" if f > 0 else "-inf"
    if f == 0.0:
        return "0"
    mantissa, e, exponent = f"{f:#.{digits}g}".partition("e")
    return mantissa.rstrip(".") + e + exponent


def fmt_paper(v: float | None) -> str:
    """A number from the paper as published (shortest form, no padding)."""
    return "-" if v is None else f"{v:g}"


def signed(v: float, digits: int = DIGITS) -> str:
    """:func:`fmt` with an explicit sign (``+2.42``, ``-1.54``)."""
    s = fmt(v, digits)
    return s if s.startswith("-") or s in ("0", "n/a") else "+" + s


def engineering(value: float, unit: str) -> tuple[float, str] | None:
    """``value`` [SI ``unit``] in the unit a valve engineer reads: ``(number, unit)``, or
    None when SI is that unit (or ``value`` is zero).

    The same choices as ``flowdivider design show`` (mm or um for lengths, MPa or kPa
    for pressures, L/min for flows, mL for volumes, deg for angles).
    """
    from flowdivider.units import engineering_unit

    conv = engineering_unit(value, unit, volume="mL")
    return (value / conv[0], conv[1]) if conv else None


def with_unit(value: float, unit: str, digits: int = DIGITS, *, si: bool = True) -> str:
    """``value`` with its SI ``unit`` and the engineering unit beside:
    ``"0.0133 m (13.3 mm)"``; ``si=False`` gives the engineering form alone
    (``"13.3 mm"``).  A dimensionless value (unit ``"-"`` or ``""``) is the number."""
    if unit in ("-", ""):
        return fmt(value, digits)
    eng = engineering(value, unit)
    if eng is None:
        return f"{fmt(value, digits)} {unit}"
    if not si:
        return f"{fmt(eng[0], digits)} {eng[1]}"
    return f"{fmt(value, digits)} {unit} ({fmt(eng[0], digits)} {eng[1]})"


__all__ = ["DIGITS", "engineering", "fmt", "fmt_paper", "signed",
           "with_unit"]
