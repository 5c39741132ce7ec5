"""Goal-attainment optimisation of a valve design (paper Sec. 4, Eq. 15).

Ties the design objectives (:mod:`flowdivider.studies.objectives`) to the optimisers
(:mod:`flowdivider.optimize`): Complex-RF, the GA, or both side by side on one shared
evaluation cache as the paper did, and optionally an NSGA-II Pareto front of the same
three goal objectives with the goal-attainment optimum marked on it.  Failed and
unstable designs are infeasible (:class:`~flowdivider.optimize.evaluate.Infeasible`),
penalised alike by every algorithm.

With ``out``, the run directory holds the optimisers' ``config.json``,
``evaluations.jsonl`` and ``result.json`` (and ``pareto/`` for NSGA-II), and
``valve_optimization.json``, :meth:`ValveOptimization.to_dict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.files import write_json
from flowdivider.fluid import RATED_TEMPERATURE
from flowdivider.studies.objectives import (
    DEFAULT_BOUNDS,
    DEFAULT_GOALS,
    DEFAULT_WEIGHTS,
    GOAL_NAMES,
    ValveObjective,
)

ALGORITHMS = ("complex", "ga", "both")
RESULT_NAME = "valve_optimization.json"


@dataclass(frozen=True)
class ValveOptimization:
    """Outcome of :func:`optimize_valve` (interface keys in :meth:`to_dict`).

    Attributes
    ----------
    names : tuple of str
        The optimised parameters.
    best, start : dict
        Parameter name -> value [SI] of the best design and of ``base``.
    objectives : dict
        The best design's ``steady_state_error`` [%], ``dynamic_error`` [m^3],
        ``pressure_loss`` [Pa] and ``stability`` (least damping ratio) [-].
    lambdas : dict
        Eq. 15's ``lambda_i`` [-] of the best design.
    max_abs_lambda, start_max_abs_lambda : float
        ``max_i |lambda_i|`` of the best design and the start's cost (the penalty
        if the start is infeasible).
    evaluations : int
        Values consumed by the goal-attainment runs.
    runs : dict
        Algorithm name -> :class:`~flowdivider.optimize.OptimizeResult`.
    pareto : ParetoResult or None
    config : dict
    feasible : bool
        False when no evaluated design was feasible (then ``objectives`` and
        ``lambdas`` are NaN, ``null`` in JSON).
    """

    names: tuple[str, ...]
    best: dict[str, float]
    objectives: dict[str, float]
    lambdas: dict[str, float]
    max_abs_lambda: float
    evaluations: int
    start: dict[str, float]
    start_max_abs_lambda: float
    runs: dict[str, Any]          # algorithm -> OptimizeResult
    pareto: Any = None            # ParetoResult or None
    config: dict = field(default_factory=dict)
    feasible: bool = True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``best``, ``objectives``, ``lambda``, ``max_abs_lambda``,
        ``evaluations`` (the interface keys), and ``start``, ``runs``, ``config``, ..."""
        d: dict[str, Any] = {
            "best": self.best, "objectives": self.objectives, "lambda": self.lambdas,
            "max_abs_lambda": self.max_abs_lambda, "evaluations": self.evaluations,
            "feasible": self.feasible,
            "start": self.start, "start_max_abs_lambda": self.start_max_abs_lambda,
            "runs": {k: v.to_dict() for k, v in self.runs.items()}, "config": self.config,
        }
        if self.pareto is not None:
            d["pareto"] = {"X": self.pareto.X.tolist(), "F": self.pareto.F.tolist(),
                           "evaluations": self.pareto.evaluations}
        return d


def parse_bounds(items: list[str] | None, names: tuple[str, ...]) -> dict[str, tuple]:
    """``NAME=LO:HI`` strings [SI] over :data:`DEFAULT_BOUNDS`, for every name in ``names``.

    Unknown names, malformed items, non-finite numbers, ``LO >= HI`` and names
    without bounds are a :class:`ParameterError` naming the item.
    """
    bounds = {n: DEFAULT_BOUNDS[n] for n in names if n in DEFAULT_BOUNDS}
    known = ValveDesign.names()
    for item in items or []:
        name, sep, rng = item.partition("=")
        lo_s, sep2, hi_s = rng.partition(":")
        if not sep or not sep2:
            raise ParameterError(f"--bounds {item!r}: expected NAME=LOW:HIGH")
        if name not in known:
            raise ParameterError(f"--bounds: unknown parameter {name!r}")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise ParameterError(f"--bounds {item!r}: LOW and HIGH must be numbers") from None
        if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
            raise ParameterError(f"--bounds {item!r}: need finite LOW < HIGH")
        _check_field_range(name, lo, hi, f"--bounds {item!r}")
        bounds[name] = (lo, hi)
    missing = [n for n in names if n not in bounds]
    if missing:
        raise ParameterError(f"no bounds for {', '.join(missing)}: give --bounds NAME=LO:HI")
    return bounds


def _check_field_range(name: str, lo: float, hi: float, what: str) -> None:
    """``[lo, hi]`` inside ``ValveDesign``'s range of ``name`` (its field metadata)."""
    m = ValveDesign.field_info()[name]
    f_lo, f_hi = m["bounds"]
    below = lo <= f_lo if m["low_open"] else lo < f_lo
    above = hi >= f_hi if m["high_open"] else hi > f_hi
    if below or above:
        unit = "" if m["unit"] == "-" else f" {m['unit']}"
        rng = (f"{'(' if m['low_open'] else '['}{f_lo:g}, {f_hi:g}"
               f"{')' if m['high_open'] else ']'}")
        raise ParameterError(f"{what}: {name} ({m['description']}) must lie in {rng}{unit}")


def check_box(names: tuple[str, ...], bounds: dict, base: ValveDesign) -> None:
    """Refuse, before any work, a box no design of which can be built: each bound
    outside its parameter's range (``ValveDesign`` field metadata), or a centre
    design (``base`` with ``names`` at the middle of their bounds) that the design
    checks or the sizing refuse (e.g. ``Fo = 1e-9``, or ``--set`` making every
    candidate unbuildable).  :class:`ParameterError` naming the bound or the design.
    """
    from flowdivider.optimize.checks import as_bounds
    from flowdivider.sizing import size_design

    missing = [n for n in names if n not in bounds]
    if missing:
        raise ParameterError(f"bounds: no bounds for {', '.join(missing)}")
    as_bounds([bounds[n] for n in names])
    for n in names:
        lo, hi = map(float, bounds[n])
        _check_field_range(n, lo, hi, f"bounds {n} = ({lo:g}, {hi:g})")
    centre = {n: 0.5 * (float(bounds[n][0]) + float(bounds[n][1])) for n in names}
    where = ", ".join(f"{n} = {v:.4g}" for n, v in centre.items())
    try:
        size_design(base.with_values(**centre))
    except (ParameterError, ValueError, ArithmeticError) as exc:
        raise ParameterError(
            f"bounds: the design at the centre of the bounds ({where}), with every other "
            f"parameter from the base design, cannot be built ({exc}); check --bounds, "
            "--set and --design") from None


def optimize_valve(*, algorithm: str = "both", names: tuple[str, ...] = tuple(DEFAULT_BOUNDS),
                   bounds: dict | None = None, goals: dict | None = None,
                   weights: dict | None = None, form: str = "absolute",
                   base: ValveDesign | None = None, scenario: str = "standard",
                   backend: str = "fast", budget: int = 400, seed: int = 1,
                   workers: int | None = None, scheduler: str | None = None,
                   out: str | Path | None = None, resume: bool = False,
                   progress: bool = False, pareto_budget: int = 0,
                   temperature: float = RATED_TEMPERATURE,
                   scheduler_timeout: float | None = None) -> ValveOptimization:
    """Minimise Eq. 15's ``max |lambda|`` over ``names`` within ``bounds``.

    Parameters
    ----------
    algorithm : {"complex", "ga", "both"}
        Complex-RF, the GA, or both side by side on one cache (the paper's way).
    names : tuple of str
        Design parameters to optimise; ``bounds`` (name -> ``(low, high)`` [SI])
        defaults to :data:`~flowdivider.studies.objectives.DEFAULT_BOUNDS`.
    goals, weights : dict, optional
        Override the default goals ``F_i*`` and importance weights ``w_i``.
    form : {"absolute", "signed"}
        Eq. 15's ``max |lambda|`` or fgoalattain's ``max lambda``.
    base : ValveDesign, optional
        Every other parameter, and the start design (default Table 3).
    scenario, backend : str
        The test run for each design and the integrator.
    budget, seed, workers, scheduler, out, resume, progress
        As for :func:`flowdivider.optimize.minimize` (``budget`` per algorithm);
        ``resume="auto"`` continues an identical run in ``out`` (a finished one costs
        no evaluation) and starts afresh when the configuration differs.  ``out`` is
        locked for the whole run (a second run on it is refused).
    scheduler_timeout : float, optional
        Overall deadline [s] for connecting to and hearing from ``scheduler``
        (default :data:`flowdivider.optimize.runners.SCHEDULER_TIMEOUT`).
    pareto_budget : int
        If ``> 0``, also an NSGA-II front of the three goal objectives.
    temperature : float
        Oil temperature [degC] at which every design is simulated and linearised
        (default the rated 40; the designs are sized at 40 degC).  It is part of the
        run's configuration: a resume at another temperature is refused.

    Raises
    ------
    ParameterError
        Bad arguments, before any work: bounds outside a parameter's range, or a box
        whose centre design cannot be built (:func:`check_box`).
    SolverError
        Every evaluated design failed or was unstable (no best design).
    """
    if algorithm not in ALGORITHMS:
        raise ParameterError(f"algorithm = {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    base = base or ValveDesign()
    unknown = [n for n in names if n not in ValveDesign.names()]
    if unknown:
        raise ParameterError(f"unknown parameter name(s) {', '.join(unknown)}")
    names = tuple(names)
    bounds = bounds or {n: DEFAULT_BOUNDS[n] for n in names}
    goals = {**DEFAULT_GOALS, **(goals or {})}
    weights = {**DEFAULT_WEIGHTS, **(weights or {})}
    for k, g in goals.items():
        if not (np.isfinite(g) and g > 0):
            raise ParameterError(f"goal {k} = {g!r} must be a finite number > 0")
    check_box(names, bounds, base)
    b = [bounds[n] for n in names]
    obj = ValveObjective(names=names, base=base, scenario_name=scenario, backend=backend,
                         goals=tuple(goals.items()), weights=tuple(weights.items()), form=form,
                         temperature=temperature)
    outp = Path(out) if out else None
    run = dict(budget=budget, seed=seed, workers=workers, scheduler=scheduler, resume=resume,
               progress=progress)
    if scheduler_timeout is not None:
        run["timeout"] = scheduler_timeout
    config = {"algorithm": algorithm, "budget": budget, "seed": seed, "goals": goals,
              "weights": weights, "form": form, "bounds": bounds, "scenario": scenario,
              "backend": backend, "temperature": obj.temperature}
    with _locked(outp):
        runs = _run_goal_attainment(obj, b, algorithm, outp, run)
        _refuse_all_failed(runs, outp)
        pareto = None
        if pareto_budget > 0:
            from flowdivider.optimize.nsga import pareto_front

            vec = ValveObjective(names=names, base=base, scenario_name=scenario,
                                 backend=backend, goals=tuple(goals.items()),
                                 weights=tuple(weights.items()), vector=True,
                                 temperature=obj.temperature)
            pareto = pareto_front(vec, b, 3, out=(outp / "pareto") if outp else None,
                                  **{**run, "budget": pareto_budget})
        result = _summarise(obj, runs, pareto, config)
        if outp is not None:
            write_json(outp / RESULT_NAME, result.to_dict())
    return result


def _locked(out: Path | None):
    """The run directory's lock for the whole run (evaluations and result files)."""
    import contextlib

    from flowdivider.optimize.runlog import RunLock

    return RunLock(out) if out is not None else contextlib.nullcontext()


def _refuse_all_failed(runs: dict[str, Any], out: Path | None) -> None:
    """:class:`SolverError` (exit 1) when no evaluated design was feasible: there is no
    best design to report (never a NaN ``best``)."""
    from flowdivider.optimize.evaluate import PENALTY

    if any(r.fun < PENALTY for r in runs.values()):
        return
    n = sum(r.evaluations for r in runs.values())
    where = f"; every evaluation is in {out / 'evaluations.jsonl'}" if out is not None else ""
    raise SolverError(
        f"optimisation failed: all {n} evaluated designs failed or were unstable, so there "
        f"is no best design{where}; widen or move --bounds, or check the base design")


def _run_goal_attainment(obj: ValveObjective, bounds: list, algorithm: str,
                         out: Path | None, run: dict) -> dict[str, Any]:
    """The goal-attainment runs: algorithm name -> OptimizeResult."""
    from flowdivider.optimize import minimize, minimize_both

    if algorithm == "both":
        both = minimize_both(obj, bounds, out=out, **run)
        return {"complex": both.complex, "ga": both.ga}
    return {algorithm: minimize(obj, bounds, algorithm=algorithm, out=out, **run)}


def _summarise(obj: ValveObjective, runs: dict[str, Any], pareto: Any,
               config: dict) -> ValveOptimization:
    """Re-evaluate the best design and the start; the result record."""
    names = obj.names
    best_run = min(runs.values(), key=lambda r: r.fun)  # "complex" first on a tie
    x_best = np.asarray(best_run.x)
    ev = obj.evaluate(x_best)
    feasible = ev.feasible
    lam = obj.spec.lambdas(ev.vector()) if ev.ok else np.full(len(GOAL_NAMES), math.nan)
    x0 = np.array([getattr(obj.base, n) for n in names], dtype=float)
    return ValveOptimization(
        names=names, best=dict(zip(names, map(float, x_best), strict=True)),
        objectives={"steady_state_error": ev.steady_state_error,
                    "dynamic_error": ev.dynamic_error, "pressure_loss": ev.pressure_loss,
                    "stability": ev.stability},
        lambdas=dict(zip(GOAL_NAMES, map(float, lam), strict=True)),
        max_abs_lambda=float(np.max(np.abs(lam))),
        evaluations=int(sum(r.evaluations for r in runs.values())),
        start=dict(zip(names, map(float, x0), strict=True)),
        start_max_abs_lambda=float(obj.cost(obj.evaluate(x0))), runs=runs, pareto=pareto,
        config=config, feasible=feasible)
