"""Physics primitives of spool valves: small pure functions, vectorised over numpy arrays.

Each function is also callable from numba-compiled code (``register_jitable``), so
the dynamic model written with them serves both the reference (plain Python/numpy)
and the compiled backend from one definition.
"""

from flowdivider.physics.forces import (
    cylinder_friction,
    flow_force,
    lugre_bristle_rate,
    lugre_force,
    stop_force,
    stribeck_level,
)
from flowdivider.physics.groove import groove_conductance, groove_reynolds, resistive_flow
from flowdivider.physics.leakage import annular_leakage_conductance
from flowdivider.physics.orifice import (
    notch_area,
    notch_area_fraction,
    notch_opening_fraction,
    orifice_flow,
)
from flowdivider.physics.smooth import smooth_abs, smooth_ramp, smooth_step

__all__ = [
    "annular_leakage_conductance",
    "cylinder_friction",
    "flow_force",
    "lugre_bristle_rate",
    "lugre_force",
    "stribeck_level",
    "groove_conductance",
    "groove_reynolds",
    "resistive_flow",
    "notch_area",
    "notch_area_fraction",
    "notch_opening_fraction",
    "orifice_flow",
    "smooth_abs",
    "smooth_ramp",
    "smooth_step",
    "stop_force",
]
