"""The House of Quality driver: options checked, one method's sample/evaluate/analyse."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.studies.hoq.compare import compare_scores, compare_table2, paper_scores
from flowdivider.studies.hoq.evaluation import ValveFunction, evaluate_many
from flowdivider.studies.hoq.methods import Method, Problem, get_method
from flowdivider.studies.hoq.result import Failure, HouseOfQuality
from flowdivider.studies.hoq.scoring import NOISE_FLOOR, rule_edges, score_matrix
from flowdivider.studies.objectives import OBJECTIVE_NAMES
from flowdivider.studies.paperdata import HOQ_PARAMETERS

if TYPE_CHECKING:
    from flowdivider.optimize.runners import Runner

BACKENDS = ("fast", "scipy")


def house_of_quality(
    design: ValveDesign | None = None,
    *,
    method: str = "oat",
    parameters: Sequence[str] = HOQ_PARAMETERS,
    rel_step: float = 0.1,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    backend: str = "fast",
    workers: int | None = None,
    seed: int = 1,
    n: int | None = None,
    rule: str = "relative",
    edges: Sequence[float] | None = None,
    floor: float = NOISE_FLOOR,
    func: Callable[[Mapping[str, float]], Sequence[float]] | None = None,
    nominal: Mapping[str, float] | None = None,
    objectives: Sequence[str] = OBJECTIVE_NAMES,
    progress: bool = False,
    runner: Runner | None = None,
) -> HouseOfQuality:
    """The House of Quality of a design: sensitivities, 0-4 scores, Table 1 comparison.

    Parameters
    ----------
    design : ValveDesign, optional
        The nominal design (default: the paper's Table 3 design).
    method : {"oat", "morris", "sobol"}
        A name of :data:`~flowdivider.studies.hoq.methods.METHOD_REGISTRY`; see
        :mod:`flowdivider.studies.hoq.methods`.
    parameters : sequence of str
        Design parameters varied (default the paper's seven, Table 1).
    rel_step : float
        ``h`` in (0, 1): the OAT step and the default bounds ``x0 (1 +- h)``.
    bounds : mapping, optional
        ``name -> (low, high)`` for Morris/Sobol' (SI), replacing the default; the
        nominal value must lie inside.
    backend : {"fast", "scipy"}
        Simulation backend of the valve model.
    workers : int, optional
        Processes (1: this process; None: ``os.cpu_count()``), on
        :func:`flowdivider.optimize.runners.make_runner`.
    seed : int
        Seed of the Morris/Sobol' samples and bootstrap (>= 0).
    n : int, optional
        Morris trajectories (>= 2, default 20) or Sobol' base samples (a power of two
        >= 4, default 256); not used by OAT.
    rule, edges, floor
        Scoring, see :func:`~flowdivider.studies.hoq.scoring.score_matrix`.
    func : callable, optional
        Replaces the valve model: ``func(values) -> sequence of len(objectives)
        floats`` with ``values`` a dict ``name -> value``; picklable when
        ``workers > 1``.  Then ``nominal`` (or ``design``) gives the nominal values.
    nominal : mapping, optional
        Nominal parameter values (default: taken from ``design``).
    objectives : sequence of str
        Names of the objective values (default the four valve objectives).
    progress : bool
        Throttled progress lines on stderr.
    runner : Runner, optional
        Runs the evaluations instead of ``workers`` (e.g. a Dask runner shared with an
        optimisation); left open.

    Returns
    -------
    HouseOfQuality

    Raises
    ------
    ParameterError
        A bad option (method, step, names, bounds, n, seed, workers).
    SolverError
        The nominal design cannot be evaluated, or too few Morris trajectories /
        Sobol' blocks could be.
    """
    t0 = time.perf_counter()
    m = get_method(method)
    rel_step, seed, w = _check_options(backend, rel_step, seed, workers, rule, edges, floor)
    parameters, objectives = _check_names(parameters, objectives)
    if func is None:
        design = design if design is not None else ValveDesign()
        func = _valve_function(design, backend, parameters, objectives)
    x0 = _nominal_values(design, nominal, parameters)
    problem = Problem.around(x0, rel_step, bounds if m.uses_bounds else None)
    n = m.check_n(n)
    with _open_runner(runner, w) as run_on:
        y0, X, Y, fails = _evaluate(m, problem, func, len(objectives), n, seed, run_on,
                                    progress)
    try:
        S, details = m.analyse(problem, X, Y, y0, seed)
    except SolverError as exc:
        first = fails[0].message if fails else "-"
        raise SolverError(f"{exc} ({len(fails)} failed evaluations; first: {first}); "
                          "narrow the bounds") from None
    settings = {"rel_step": rel_step, "backend": backend, "seed": seed, "n": n,
                "workers": runner.workers if runner is not None else w,
                "num_levels": m.num_levels}
    return _result(m, problem, objectives, np.asarray(S, float), y0, details, fails,
                   1 + len(X), rule, edges, floor, settings, t0)


def _open_runner(runner: Runner | None, workers: int):
    """A context giving ``runner`` (left open), ``None`` for 1 worker, or a new pool."""
    if runner is not None or workers == 1:
        return contextlib.nullcontext(runner)
    from flowdivider.optimize.runners import make_runner

    return make_runner(workers)


def _evaluate(m: Method, problem: Problem, func, n_obj: int, n: int | None, seed: int,
              runner: Runner | None, progress: bool):
    """The nominal point, then the method's sample: ``(y0, X, Y, failures)``.

    ``Y`` has a NaN row for each failed evaluation, listed in ``failures``.
    """
    x0 = dict(zip(problem.names, problem.nominal.tolist(), strict=True))
    (F0, msg), = evaluate_many(func, [x0], n_obj, workers=1, progress=progress)
    if F0 is None:
        raise SolverError(f"the nominal design cannot be evaluated: {msg}")
    X = m.sample(problem, n, seed)
    rows = problem.rows(X)
    res = evaluate_many(func, rows, n_obj, workers=1, progress=progress, runner=runner)
    Y = np.full((len(rows), n_obj), np.nan)
    fails = []
    for k, (vals, msg) in enumerate(res):
        if vals is None:
            fails.append(Failure(rows[k], msg))
        else:
            Y[k] = vals
    return np.asarray(F0, float), X, Y, fails


def _result(m: Method, problem: Problem, objectives: tuple[str, ...], S: np.ndarray,
            y0: np.ndarray, details: dict, fails: list, n_eval: int, rule: str,
            edges: Sequence[float] | None, floor: float, settings: dict,
            t0: float) -> HouseOfQuality:
    """Score ``S``, compare with the paper and freeze it all in a HouseOfQuality."""
    parameters = problem.names
    S[~np.isfinite(S)] = np.nan
    scores = score_matrix(S, rule, edges=edges, floor=floor)
    missing = tuple((objectives[i], parameters[j])
                    for i, j in zip(*np.where(~np.isfinite(S)), strict=True))
    for a in (S, scores, *details.values()):
        a.setflags(write=False)
    return HouseOfQuality(
        method=m.name, objectives=objectives, parameters=parameters, sensitivities=S,
        scores=scores, rule=rule, edges=tuple(float(v) for v in rule_edges(rule, edges)),
        floor=float(floor), nominal=dict(zip(parameters, problem.nominal.tolist(),
                                             strict=True)),
        bounds={p: (float(lo), float(hi)) for p, (lo, hi) in zip(parameters, problem.bounds,
                                                                 strict=True)},
        base_objectives={o: float(v) for o, v in zip(objectives, y0, strict=True)},
        details=details, paper_table1=paper_scores(objectives, parameters),
        agreement=compare_scores(scores, objectives, parameters),
        agreement_table2=compare_table2(scores, objectives, parameters),
        failures=tuple(fails), missing=missing, n_evaluations=n_eval,
        elapsed=time.perf_counter() - t0, settings=settings)


# ----------------------------------------------------------------------- checks
def _check_options(backend: str, rel_step: Any, seed: Any, workers: Any, rule: str,
                   edges: Sequence[float] | None, floor: float) -> tuple[float, int, int]:
    """``(rel_step, seed, workers)`` checked; the scoring options validated."""
    from flowdivider.optimize.checks import as_seed, as_workers

    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")
    if isinstance(rel_step, bool) or not isinstance(rel_step, (int, float, np.floating)) \
            or not (0.0 < float(rel_step) < 1.0):
        raise ParameterError(f"rel_step = {rel_step!r} is outside the accepted range (0, 1)")
    seed = as_seed(seed)
    w = as_workers(workers)
    score_matrix(np.zeros((1, 1)), rule, edges=edges, floor=floor)  # validate early
    return float(rel_step), seed, w


def _check_names(parameters: Sequence[str],
                 objectives: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    parameters, objectives = tuple(parameters), tuple(objectives)
    if not parameters:
        raise ParameterError("parameters must name at least one design parameter")
    if len(set(parameters)) != len(parameters):
        raise ParameterError(f"parameters {list(parameters)} contain a repeated name")
    if not objectives:
        raise ParameterError("objectives must name at least one objective")
    return parameters, objectives


def _valve_function(design: ValveDesign, backend: str, parameters: tuple[str, ...],
                    objectives: tuple[str, ...]) -> ValveFunction:
    known = ValveDesign.names()
    for p in parameters:
        if p not in known:
            raise ParameterError(f"unknown design parameter {p!r}; known: "
                                 f"{', '.join(sorted(known))}")
    if len(objectives) != len(OBJECTIVE_NAMES):
        raise ParameterError(f"objectives must be {len(OBJECTIVE_NAMES)} names for the "
                             f"valve model, got {len(objectives)}")
    return ValveFunction(design, backend)


def _nominal_values(design: ValveDesign | None, nominal: Mapping[str, float] | None,
                    parameters: tuple[str, ...]) -> dict[str, float]:
    """``x0``: ``nominal`` or the design's values, each finite and non-zero."""
    if nominal is None:
        if design is None:
            raise ParameterError("a custom func needs nominal (name -> value) or a design")
        nominal = {p: float(getattr(design, p)) for p in parameters}
    x0 = {}
    for p in parameters:
        if p not in nominal:
            raise ParameterError(f"nominal has no value for parameter {p!r}")
        v = nominal[p]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) \
                or not math.isfinite(v) or v == 0:
            raise ParameterError(f"nominal {p} = {v!r} must be a finite non-zero number "
                                 "(the sensitivity is relative to it)")
        x0[p] = float(v)
    return x0


__all__ = ["BACKENDS", "house_of_quality"]
