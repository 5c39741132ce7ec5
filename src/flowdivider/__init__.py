"""flowdivider: design, simulation and optimisation of hydraulic flow divider valves.

The public API (see ``README.md``)::

    import flowdivider as fd
    fd.ideal_flow_ratio(phi_frac, cda_ratio=1.0)          # paper Eq. 6
    fd.ValveDesign.paper_optimum()                        # Table 3 design
    fd.standard_test()                                    # the paper's standard test
    fd.simulate(design, scenario, backend="fast")         # -> SimulationResult
    fd.simulate_batch(designs, scenario)                  # many designs in one call
    fd.step_metrics(t, q_l1, q_l2, step_time, t_cum=0.2)  # paper Eqs. 7-14
    fd.sync_test(bore2=0.04, match_areas=True)           # two cylinders in step
    fd.tolerance_study(design, samples=200)               # a production lot
    fd.compare_designs([("a", design_a), ("b", design_b)])

Everything is SI (m, m^3/s, Pa, s, rad).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

# public name -> module that defines it (imported lazily so that ``import flowdivider``
# stays fast and the command line starts quickly)
_API = {
    "ValveDesign": "design",
    "HydraulicOil": "fluid",
    "ParameterError": "errors",
    "SolverError": "errors",
    "InputFileError": "errors",
    "size_design": "sizing",
    "Sizing": "sizing",
    "ideal_flow_ratio": "steady",
    "ideal_phi_frac": "steady",
    "desired_flows": "steady",
    "solve_steady": "steady",
    "steady_state": "deadband",
    "bridge_regime": "deadband",
    "Effects": "model",
    "standard_test": "scenarios",
    "rig_test": "scenarios",
    "ratio_step": "scenarios",
    "get_scenario": "scenarios",
    "simulate": "simulation",
    "simulate_batch": "simulation",
    "SimulationResult": "simulation",
    "step_metrics": "analysis.metrics",
    "StepMetrics": "analysis.metrics",
    "pressure_loss": "analysis.metrics",
    "read_response_csv": "analysis.measured",
    "repeatability": "analysis.measured",
    "linearize": "analysis.linearization",
    "linearize_state": "analysis.linearization",
    "operating_point": "analysis.linearization",
    "damp": "analysis.stability",
    "stability": "analysis.stability",
    "stability_map": "analysis.stability",
    "detect_oscillation": "analysis.stability",
    "house_of_quality": "studies.sensitivity",
    "evaluate_design": "studies.objectives",
    "optimize_valve": "studies.valve_optimization",
    "reproduce": "report",
    "BatchResult": "simulation",
    "RunStatus": "simulation",
    "STATS_KEYS": "simulation",
    "step_metrics_batch": "analysis.metrics",
    "sync_test": "scenarios",
    "compare_dividers": "analysis.sync",
    "modal_stability": "analysis.stability",
    "tolerance_study": "studies.tolerance",
    "Tolerance": "studies.tolerance",
    "compare_designs": "studies.compare",
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name: str) -> Any:
    mod = _API.get(name)
    if mod is None:
        raise AttributeError(f"module 'flowdivider' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
