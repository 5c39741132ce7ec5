"""Unit conversions, used only at the edges (command line, files, plot labels).

Everything inside the package is SI: m, m^2, m^3, m^3/s, Pa, s, kg, N, rad.
"""

from __future__ import annotations

import math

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
