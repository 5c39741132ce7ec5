"""Goal-attainment optimisation of a valve design (paper Sec. 4, Eq. 15).

Ties the design objectives (:mod:`flowdivider.studies.objectives`) to the optimisers
(:mod:`flowdivider.optimize`): Complex-RF, the GA, or both side by side on one shared
evaluation cache as the paper did, and optionally an NSGA-II Pareto front of the same
three goal objectives with the goal-attainment optimum marked on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.studies.objectives import (
    DEFAULT_BOUNDS,
    DEFAULT_GOALS,
    DEFAULT_WEIGHTS,
    OBJECTIVE_NAMES,
    ValveObjective,
    goal_lambdas,
)

ALGORITHMS = ("complex", "ga", "both")


@dataclass(frozen=True)
class ValveOptimization:
    """Outcome of :func:`optimize_valve` (interface keys in :meth:`to_dict`)."""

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

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "best": self.best, "objectives": self.objectives, "lambda": self.lambdas,
            "max_abs_lambda": self.max_abs_lambda, "evaluations": self.evaluations,
            "start": self.start, "start_max_abs_lambda": self.start_max_abs_lambda,
            "runs": {k: v.to_dict() for k, v in self.runs.items()}, "config": self.config,
        }
        if self.pareto is not None:
            d["pareto"] = {"X": self.pareto.X.tolist(), "F": self.pareto.F.tolist(),
                           "evaluations": self.pareto.evaluations}
        return d


def parse_bounds(items: list[str] | None, names: tuple[str, ...]) -> dict[str, tuple]:
    """``NAME=LO:HI`` strings over the defaults; unknown names or LO >= HI refused."""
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
        bounds[name] = (lo, hi)
    missing = [n for n in names if n not in bounds]
    if missing:
        raise ParameterError(f"no bounds for {', '.join(missing)}: give --bounds NAME=LO:HI")
    return bounds


def optimize_valve(*, algorithm: str = "both", names: tuple[str, ...] = tuple(DEFAULT_BOUNDS),
                   bounds: dict | None = None, goals: dict | None = None,
                   weights: dict | None = None, form: str = "absolute",
                   base: ValveDesign | None = None, scenario: str = "standard",
                   backend: str = "fast", budget: int = 400, seed: int = 1,
                   workers: int | None = None, scheduler: str | None = None,
                   out: str | Path | None = None, resume: bool = False,
                   progress: bool = False, pareto_budget: int = 0) -> ValveOptimization:
    """Minimise Eq. 15's ``max |lambda|`` over ``names`` within ``bounds``."""
    from flowdivider.optimize import minimize, minimize_both
    from flowdivider.optimize.nsga import pareto_front

    if algorithm not in ALGORITHMS:
        raise ParameterError(f"algorithm = {algorithm!r} is not one of {', '.join(ALGORITHMS)}")
    base = base or ValveDesign()
    unknown = [n for n in names if n not in ValveDesign.names()]
    if unknown:
        raise ParameterError(f"unknown parameter name(s) {', '.join(unknown)}")
    bounds = bounds or {n: DEFAULT_BOUNDS[n] for n in names}
    goals = {**DEFAULT_GOALS, **(goals or {})}
    weights = {**DEFAULT_WEIGHTS, **(weights or {})}
    for k in list(goals) + list(weights):
        if k not in OBJECTIVE_NAMES[:3]:
            raise ParameterError(f"unknown objective {k!r}; known: "
                                 f"{', '.join(OBJECTIVE_NAMES[:3])}")
    for k, g in goals.items():
        if not (np.isfinite(g) and g > 0):
            raise ParameterError(f"goal {k} = {g!r} must be a finite number > 0")
    b = [bounds[n] for n in names]
    obj = ValveObjective(names=tuple(names), base=base, scenario_name=scenario, backend=backend,
                         goals=tuple(goals.items()), weights=tuple(weights.items()), form=form)
    outp = Path(out) if out else None
    runs: dict[str, Any] = {}
    if algorithm == "both":
        both = minimize_both(obj, b, budget=budget, seed=seed, workers=workers,
                             scheduler=scheduler, out=outp, resume=resume, progress=progress)
        runs = {"complex": both.complex, "ga": both.ga}
        x_best = both.x
    else:
        r = minimize(obj, b, algorithm=algorithm, budget=budget, seed=seed, workers=workers,
                     scheduler=scheduler, out=outp, resume=resume, progress=progress)
        runs = {algorithm: r}
        x_best = r.x
    pareto = None
    if pareto_budget > 0:
        vec = ValveObjective(names=tuple(names), base=base, scenario_name=scenario,
                             backend=backend, goals=tuple(goals.items()),
                             weights=tuple(weights.items()), vector=True)
        pareto = pareto_front(vec, b, 3, budget=pareto_budget, seed=seed, workers=workers,
                              scheduler=scheduler, out=(outp / "pareto") if outp else None,
                              resume=resume, progress=progress)
    ev = obj.evaluate(np.asarray(x_best))
    lam = goal_lambdas(ev, goals, weights)
    x0 = np.array([getattr(base, n) for n in names])
    start_cost = obj(x0)
    return ValveOptimization(
        names=tuple(names), best=dict(zip(names, map(float, x_best), strict=True)),
        objectives={"steady_state_error": ev.steady_state_error,
                    "dynamic_error": ev.dynamic_error, "pressure_loss": ev.pressure_loss,
                    "stability": ev.stability},
        lambdas=dict(zip(OBJECTIVE_NAMES[:3], map(float, lam), strict=True)),
        max_abs_lambda=float(np.max(np.abs(lam))),
        evaluations=int(sum(r.evaluations for r in runs.values())),
        start=dict(zip(names, map(float, x0), strict=True)),
        start_max_abs_lambda=float(start_cost), runs=runs, pareto=pareto,
        config={"algorithm": algorithm, "budget": budget, "seed": seed, "goals": goals,
                "weights": weights, "form": form, "bounds": bounds, "scenario": scenario,
                "backend": backend})
