"""Optimisation machinery: Complex-RF, GA and NSGA-II, goal attainment, parallel evaluation.

Independent of the valve model; any picklable objective plugs in::

    from flowdivider.optimize import minimize
    res = minimize(func, bounds, algorithm="complex", budget=2000, seed=1, workers=1)
    res.x, res.fun, res.evaluations

* :func:`minimize` / :func:`minimize_both` (Complex-RF and GA side by side on one
  cache) -> :class:`OptimizeResult` / :class:`BothResult`;
* :func:`pareto_front` (NSGA-II) -> :class:`ParetoResult`;
* :class:`GoalSpec`, :func:`goal_attainment`, :class:`GoalObjective` (paper Eq. 15);
* :class:`Evaluator`: the one place objectives are called; it composes a runner
  (:func:`make_runner`: :class:`SerialRunner`, :class:`ProcessRunner`,
  :class:`DaskRunner`), the exact-key cache and resumable JSON-lines log
  (:mod:`.runlog`) and :class:`Progress`; an objective raises :class:`Infeasible`
  where a point is infeasible (value ``PENALTY + violation``);
* :class:`ComplexRF`, :class:`GeneticAlgorithm`, :class:`NSGA2AskTell`: ask/tell.

The GA, NSGA-II and goal names are imported lazily, so importing this package does
not import pymoo or Dask.
"""

from __future__ import annotations

import importlib
from typing import Any

# imported eagerly: the function ``minimize`` must shadow the submodule of that name
from flowdivider.optimize.minimize import (
    ALGORITHMS,
    BothResult,
    OptimizeResult,
    make_optimizer,
    minimize,
    minimize_both,
    run_ask_tell,
)

_API = {
    "ComplexRF": "complex_rf",
    "GeneticAlgorithm": "ga",
    "NSGA2AskTell": "nsga",
    "pareto_front": "nsga",
    "ParetoResult": "nsga",
    "GoalSpec": "goal",
    "GoalObjective": "goal",
    "goal_attainment": "goal",
    "Evaluator": "evaluate",
    "Evaluations": "evaluate",
    "Infeasible": "evaluate",
    "PENALTY": "evaluate",
    "Progress": "progress",
    "read_log": "runlog",
    "Runner": "runners",
    "SerialRunner": "runners",
    "ProcessRunner": "runners",
    "DaskRunner": "runners",
    "make_runner": "runners",
}

__all__ = [
    "ALGORITHMS",
    "BothResult",
    "ComplexRF",
    "DaskRunner",
    "Evaluations",
    "Evaluator",
    "GeneticAlgorithm",
    "GoalObjective",
    "GoalSpec",
    "Infeasible",
    "NSGA2AskTell",
    "OptimizeResult",
    "PENALTY",
    "ParetoResult",
    "ProcessRunner",
    "Progress",
    "Runner",
    "SerialRunner",
    "goal_attainment",
    "make_optimizer",
    "make_runner",
    "minimize",
    "minimize_both",
    "pareto_front",
    "read_log",
    "run_ask_tell",
]


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
