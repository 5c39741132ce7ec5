"""One run: :func:`simulate` a design through a scenario on a backend.

Backends by name (:data:`BACKENDS`): ``"fast"`` (the default) is the model compiled by
numba inside a compiled Rosenbrock (Rodas4) integrator; ``"scipy"`` is scipy's
``solve_ivp`` (Radau) on the plain Python model, the trusted reference.  Both
integrate the same :func:`flowdivider.model.model_eval`, start from the static
equilibrium of the inputs at ``t = 0`` and restart at every input discontinuity.
"""

from __future__ import annotations

import time

import numpy as np

from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.scenarios.scenario import Prepared, Scenario, standard_test
from flowdivider.simulation.postprocess import finish
from flowdivider.simulation.reference import ATOL, RTOL, run_reference
from flowdivider.simulation.result import SimulationResult, run_stats
from flowdivider.steady import static_equilibrium

#: the simulation backends, by name (the first is the default)
BACKENDS = ("fast", "scipy")


def check_backend(backend: str) -> None:
    """Raise :class:`ParameterError` unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")


def initial_state(prep: Prepared, compiled: bool) -> np.ndarray:
    """The settled state at t = 0: the compiled Newton solve (fast backend) from the
    ideal-model guess, falling back to scipy's MINPACK solve (always, for the reference).

    Raises
    ------
    SolverError
        If no equilibrium is found.
    """
    if compiled:
        from flowdivider.simulation._outputs import guesses_nb
        from flowdivider.simulation.fast import equilibrium_fast

        y, ok = equilibrium_fast(guesses_nb(prep.p[None, :], prep.u0[None, :])[0], prep.p,
                                 prep.u0)
        if ok:
            return y
    return static_equilibrium(prep.p, prep.u0)


def integrate(prep: Prepared, y0: np.ndarray, backend: str, rtol: float = RTOL,
              atol: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """States at ``prep.t_out`` from ``y0``, and the solver statistics (``run_stats``).

    Raises
    ------
    SolverError
        If the integration fails (the message names the time and the scenario).
    """
    atol = ATOL if atol is None else np.asarray(atol, dtype=float)
    where = f"{prep.scenario.name} scenario"
    start = time.perf_counter()
    if backend == "scipy":
        Y, st = run_reference(y0, prep.p, prep.segs, prep.t_out, rtol, atol, where=where)
        return Y, run_stats(n_rhs=st["nfev"], n_jac=st["njev"], n_lu=st["nlu"],
                            n_segments=st["n_segments"],
                            wall_time=time.perf_counter() - start)
    from flowdivider.simulation.fast import run_fast

    run = run_fast(y0, prep.p, prep.segs, prep.t_out, rtol, atol)
    wall = time.perf_counter() - start
    if run.status != 0:
        raise SolverError(f"the fast solver failed in the {where}: {run.message}")
    return run.Y, run_stats(n_steps=int(run.n_steps), n_rejected=int(run.n_rejected),
                            n_rhs=int(run.n_fev), n_jac=int(run.n_jac),
                            n_segments=len(prep.segs), wall_time=wall)


def simulate(design: ValveDesign | None = None, scenario: Scenario | None = None,
             backend: str = "fast", *, effects: m.Effects | None = None,
             rtol: float = RTOL, atol: np.ndarray | None = None,
             metrics: bool = True) -> SimulationResult:
    """Run ``scenario`` (default: the standard test) for ``design`` (default: Table 3).

    Parameters
    ----------
    design : ValveDesign, optional
    scenario : Scenario, optional
    backend : ``"fast"`` (compiled, default) or ``"scipy"`` (reference)
    effects : Effects, optional
        Which non-ideal effects are on (``Effects.ideal()``: the paper's ideal model).
    rtol, atol : tolerances (relative; absolute per state, default 1e-6 x STATE_SCALE)
    metrics : bool
        Compute the paper's error metrics (Eqs. 7-14).

    Returns
    -------
    SimulationResult
        Post-processed by :func:`~flowdivider.simulation.postprocess.finish`, the same
        summary code as ``simulate_batch``.

    Raises
    ------
    SolverError
        If no initial equilibrium exists or the integration fails (names the time).
    """
    check_backend(backend)
    prep = (scenario or standard_test()).prepare(design, effects)
    y0 = initial_state(prep, compiled=backend == "fast")
    Y, stats = integrate(prep, y0, backend, rtol, atol)
    return finish(prep, Y, backend, stats, effects, metrics)
