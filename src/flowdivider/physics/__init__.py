"""Physics primitives of spool valves: small pure functions, vectorised over numpy arrays.

Each function is also callable from numba-compiled code (``jitable``), so
the dynamic model written with them serves both the reference (plain Python/numpy)
and the compiled backend from one definition.

The ``*_slope(s)`` functions are the derivatives of the primitives beside them, for
the model's analytic Jacobian (:mod:`flowdivider.model_jacobian`); they take scalars
(``math``, the cheaper to compile) and are checked against closed forms and central
differences (``tests/test_model_jacobian.py``).
"""

from flowdivider.physics.forces import (
    cylinder_friction,
    cylinder_friction_slope,
    flow_force,
    lugre_bristle_rate,
    lugre_bristle_rate_slopes,
    lugre_force,
    stop_force,
    stop_force_slopes,
    stribeck_level,
    stribeck_level_slope,
)
from flowdivider.physics.groove import (
    groove_conductance,
    groove_reynolds,
    resistive_flow,
    resistive_flow_slope,
)
from flowdivider.physics.leakage import annular_leakage_conductance
from flowdivider.physics.orifice import (
    notch_area,
    notch_area_fraction,
    notch_area_slope,
    notch_opening_fraction,
    orifice_flow,
    orifice_flow_per_area,
    orifice_flow_slope,
)
from flowdivider.physics.smooth import (
    smooth_abs,
    smooth_ramp,
    smooth_ramp_slope,
    smooth_step,
    smooth_step_slope,
)

__all__ = [
    "smooth_step_slope",
    "smooth_ramp_slope",
    "orifice_flow_slope",
    "orifice_flow_per_area",
    "notch_area_slope",
    "resistive_flow_slope",
    "stribeck_level_slope",
    "stop_force_slopes",
    "lugre_bristle_rate_slopes",
    "cylinder_friction_slope",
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
