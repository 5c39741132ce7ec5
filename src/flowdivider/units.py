"""Unit conversions, used only at the edges (command line, files, plot labels).

Everything inside the package is SI: m, m^2, m^3, m^3/s, Pa, s, kg, N, rad.
"""

from __future__ import annotations

import math
import re
from typing import Any

#: factors that turn a value in the named unit into SI
LPM = 1.0e-3 / 60.0  # L/min -> m^3/s
LITRE = 1.0e-3  # L -> m^3
BAR = 1.0e5  # bar -> Pa
KPA = 1.0e3  # kPa -> Pa
MPA = 1.0e6  # MPa -> Pa
MM = 1.0e-3  # mm -> m
UM = 1.0e-6  # um -> m
MM2 = 1.0e-6  # mm^2 -> m^2
DEG = math.pi / 180.0  # degree -> rad

#: flow units accepted for recorded data, name -> factor to m^3/s
FLOW_UNITS: dict[str, float] = {
    "m3/s": 1.0,
    "m^3/s": 1.0,
    "l/min": LPM,
    "lpm": LPM,
    "l/s": LITRE,
    "cm3/s": 1.0e-6,
    "gpm": 3.785411784e-3 / 60.0,  # US gallon per minute
}


def flow_factor(unit: str) -> float:
    """Factor converting a flow in ``unit`` to m^3/s (case-insensitive)."""
    from flowdivider.errors import ParameterError

    key = unit.strip().lower().replace(" ", "")
    if key not in FLOW_UNITS:
        raise ParameterError(
            f"flow unit {unit!r} is not known; accepted: {', '.join(sorted(FLOW_UNITS))}"
        )
    return FLOW_UNITS[key]


# ---------------------------------------------------------------------- quantities
#: dimension name -> (pint dimensionality, SI unit the value is returned in, examples
#: for messages, noun for messages)
DIMENSIONS: dict[str, tuple[str, str, str, str]] = {
    "length": ("[length]", "m", "m, mm, um", "a length"),
    "area": ("[length] ** 2", "m**2", "m^2, mm^2", "an area"),
    "volume": ("[length] ** 3", "m**3", "m^3, L, cm^3", "a volume"),
    "pressure": ("[mass] / [length] / [time] ** 2", "Pa", "Pa, kPa, MPa, bar", "a pressure"),
    "flow": ("[length] ** 3 / [time]", "m**3/s", "m^3/s, L/min", "a flow"),
    "time": ("[time]", "s", "s, ms, min", "a time"),
    "mass": ("[mass]", "kg", "kg, g", "a mass"),
    "force": ("[mass] * [length] / [time] ** 2", "N", "N, kN", "a force"),
    "temperature": ("[temperature]", "degC", "degC, K", "a temperature"),
    "dimensionless": ("", "dimensionless", "a bare number, %", "a dimensionless number"),
    "angle": ("", "radian", "rad, deg", "an angle"),
    "viscosity": ("[mass] / [length] / [time]", "Pa*s", "Pa s, mPa s, cP", "a viscosity"),
    "density": ("[mass] / [length] ** 3", "kg/m**3", "kg/m^3, g/cm^3", "a density"),
    "stiffness": ("[mass] / [time] ** 2", "N/m", "N/m, N/mm", "a stiffness"),
    "damping": ("[mass] / [time]", "N*s/m", "N s/m", "a damping coefficient"),
    "velocity": ("[length] / [time]", "m/s", "m/s, mm/s", "a velocity"),
    "resistance": ("[mass] / [length] ** 4 / [time]", "Pa*s/m**3", "Pa s/m^3",
                   "a hydraulic resistance"),
    "bulk": ("[mass] / [length] / [time] ** 2", "Pa", "Pa, MPa, GPa, bar", "a bulk modulus"),
}

#: the unit strings of ValveDesign's field metadata -> dimension name
METADATA_DIMENSIONS: dict[str, str] = {
    "m": "length", "m^2": "area", "m^3": "volume", "Pa": "pressure", "m^3/s": "flow",
    "s": "time", "kg": "mass", "N": "force", "-": "dimensionless", "rad": "angle",
    "Pa s": "viscosity", "kg/m^3": "density", "N/m": "stiffness", "N s/m": "damping",
    "m/s": "velocity", "Pa s/m^3": "resistance", "degC": "temperature",
}

_NUMBER_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_UREG: Any = None


def registry() -> Any:
    """The package's one pint ``UnitRegistry`` (created on first use: pint imports
    in a few tenths of a second, and most runs never need it)."""
    global _UREG
    if _UREG is None:
        import pint

        _UREG = pint.UnitRegistry()
    return _UREG


def has_unit(text: str) -> bool:
    """True when ``text`` is not a bare number (so it must carry a unit)."""
    try:
        float(text)
    except (TypeError, ValueError):
        return True
    return False


def is_quantity(text: str) -> bool:
    """True when ``text`` is a number with a unit pint knows, of any dimension
    (``"10bar"``, ``"13.3 mm"``); False for a bare number or garbage (``"abc"``,
    ``"10 furlongs/fortnight^3x"``).  Tells a unit of the wrong dimension from text that
    is not a quantity at all, for messages."""
    m = _NUMBER_UNIT.match(str(text))
    if m is None or not m.group(2):
        return False
    try:
        registry().Unit(m.group(2))
    except Exception:  # pint raises several kinds for unparsable or unknown units
        return False
    return True


def parse_quantity(text: str, dimension: str, name: str) -> float:
    """A number with an optional unit, as a float in SI units.

    A bare number (``"0.0133"``) is returned as it is: SI, except for temperatures,
    which are in degC (the documented default of ``--temperature``).  A number with a
    unit (``"13.3mm"``, ``"79bar"``, ``"60L/min"``, ``"40degC"``, ``"1e-3 m^3/s"``)
    is converted with pint to the SI unit of ``dimension`` (a key of
    :data:`DIMENSIONS`); temperatures with their offset (``313.15K`` is 40 degC).

    Raises
    ------
    ParameterError
        The unit has another dimension (naming ``name`` and the expected dimension),
        or ``text`` is neither a number nor a number with a known unit.
    """
    from flowdivider.errors import ParameterError

    if dimension not in DIMENSIONS:
        raise ParameterError(f"unknown dimension {dimension!r}; known: "
                             f"{', '.join(DIMENSIONS)}")
    dims, si, examples, noun = DIMENSIONS[dimension]
    text = str(text)
    if not has_unit(text):
        return float(text)
    garbage = ParameterError(f"{name} = {text!r} is not a number (nor a number with a "
                             f"unit; {noun} is expected, e.g. {examples})")
    m = _NUMBER_UNIT.match(text)
    if m is None or not m.group(2):
        raise garbage
    ureg = registry()
    try:
        unit = ureg.Unit(m.group(2))
    except Exception:  # pint raises several kinds for unparsable or unknown units
        raise garbage from None
    q = ureg.Quantity(float(m.group(1)), unit)
    if q.dimensionality != ureg.get_dimensionality(dims):
        raise ParameterError(f"{name} = {text!r}: {noun} is expected ({examples}, ...), "
                             f"got {_dimension_noun(q.dimensionality)}")
    # rounded to 15 significant digits: the conversion factors' binary rounding would
    # otherwise make 13.3mm differ from 0.0133 in the last bit (0.013300000000000001)
    return float(f"{float(q.to(si).magnitude):.15g}")


def _dimension_noun(dimensionality: Any) -> str:
    """'a pressure' for a pint dimensionality, else its text (``[length] ** 4``)."""
    ureg = registry()
    for dims, _, _, noun in DIMENSIONS.values():
        if dimensionality == ureg.get_dimensionality(dims):
            return noun
    return f"a quantity of dimension {dimensionality}"


def engineering_unit(value: float, unit: str, volume: str = "mL"
                     ) -> tuple[float, str] | None:
    """The unit a valve engineer reads ``value`` [SI ``unit``] in: ``(SI per unit,
    name)``, or None when SI is that unit (or ``value`` is zero or not finite): mm or um
    for lengths, mm^2, ``volume`` (mL or cm^3, the same size) for volumes, L/min for
    flows, GPa, MPa or kPa for pressures, mPa s, deg, mm/s, N/um and N s/mm.  The one
    table of ``flowdivider design show`` and the report."""
    if value == 0.0 or not math.isfinite(value):
        return None
    a = abs(value)
    return {
        "m": (UM, "um") if a < 1e-4 else (MM, "mm"),
        "m^2": (MM2, "mm^2"),
        "m^3": (LITRE * 1e-3, volume),
        "m^3/s": (LPM, "L/min"),
        "Pa": ((1e9, "GPa") if a >= 1e9 else (MPA, "MPa") if a >= 1e5 else (1e3, "kPa")),
        "Pa s": (1e-3, "mPa s"),
        "rad": (DEG, "deg"),
        "m/s": (MM, "mm/s"),
        "N/m": (1e6, "N/um"),
        "N s/m": (1e3, "N s/mm"),
    }.get(unit)
