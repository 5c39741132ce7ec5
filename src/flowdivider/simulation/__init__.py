"""Simulate a design through a scenario: ``simulate`` (one) and ``simulate_batch`` (many).

Both backends integrate the same equations (:func:`flowdivider.model.model_eval`,
written once): ``backend="scipy"`` is scipy's ``solve_ivp`` (Radau) on the plain Python
function, the trusted reference; ``backend="fast"`` (the default) is the same function
compiled by numba inside a compiled Rosenbrock integrator.  Both start from the static
equilibrium of the inputs at ``t = 0`` and restart at every input discontinuity.

Modules, in the order a run goes through them:

* :mod:`~flowdivider.simulation.run` - :func:`simulate`, the backends by name;
* :mod:`~flowdivider.simulation.reference`, :mod:`~flowdivider.simulation.fast` - the
  integrators;
* :mod:`~flowdivider.simulation.postprocess` - state histories to summaries and
  results (:func:`finish`), one code path for one run or a chunk of many;
* :mod:`~flowdivider.simulation.batch` - :func:`simulate_batch`;
* :mod:`~flowdivider.simulation.result` - :class:`SimulationResult`,
  :class:`BatchResult`, :class:`RunStatus`, :data:`STATS_KEYS`.
"""

from __future__ import annotations

from flowdivider.simulation.batch import simulate_batch
from flowdivider.simulation.postprocess import OSCILLATION_FLOOR, finish, series
from flowdivider.simulation.reference import ATOL, RTOL
from flowdivider.simulation.result import STATS_KEYS, BatchResult, RunStatus, SimulationResult
from flowdivider.simulation.run import BACKENDS, simulate

__all__ = ["BACKENDS", "SimulationResult", "BatchResult", "RunStatus", "STATS_KEYS",
           "simulate", "simulate_batch", "finish", "series", "OSCILLATION_FLOOR", "RTOL",
           "ATOL"]
