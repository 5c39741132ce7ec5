"""``minimize``: Complex-RF or a GA on any bounded objective; ``minimize_both`` runs both.

Every algorithm here is an ask/tell object (``ask() -> (m, n) array``,
``tell(X, F)``, ``done``, ``status``, ``message``) whose candidates depend only on
its seed and on the values told; :func:`run_ask_tell` drives one or several of
them on one :class:`~flowdivider.optimize.evaluate.Evaluator`.  Because values
come back in the order asked, results are identical for the same seed with 1 or
many workers and on Dask; because the evaluator logs every evaluation and can
reload the log into its cache, an interrupted run resumed with the same seed
re-asks the same candidates, gets the logged values back and ends with the
result of an uninterrupted run.

The budget counts candidates whose values an algorithm consumed, whether they
were computed, found in the cache (a point asked before, possibly by the other
algorithm of :func:`minimize_both`) or reloaded from a log.  A last batch larger
than what remains of the budget is cut; the cut batch is not told.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.files import write_json
from flowdivider.optimize.complex_rf import ComplexRF
from flowdivider.optimize.evaluate import (
    CONNECT_TIMEOUT,
    PENALTY,
    Evaluator,
    as_bounds,
    as_count,
    as_seed,
    as_workers,
    describe_function,
)
from flowdivider.validate import finite

ALGORITHMS = ("complex", "ga")
RESULT_NAME = "result.json"
CONFIG_FORMAT = 1


@runtime_checkable
class AskTell(Protocol):
    """What :func:`run_ask_tell` needs from an algorithm."""

    name: str
    status: str
    message: str

    @property
    def done(self) -> bool: ...

    def ask(self) -> np.ndarray: ...

    def tell(self, X: Any, F: Any) -> None: ...


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    x : ndarray
        Best point found (lowest value over every evaluation consumed).
    fun : float
        Its value.
    evaluations : int
        Values consumed (the budget used).
    history : ndarray
        ``history[i]``: best value after ``i + 1`` evaluations (convergence plot).
    trajectory : ndarray
        ``trajectory[i]``: best point after ``i + 1`` evaluations, shape
        ``(evaluations, n)``.
    algorithm : str
        ``"complex"`` or ``"ga"``.
    seed : int
    status : str
        ``"converged"`` (the algorithm's own test), ``"stalled"`` (Complex-RF could
        not replace its worst point) or ``"budget"`` (budget spent).
    message : str
        Human-readable reason for stopping.
    failed : int
        Evaluations that failed and were penalised.
    """

    x: np.ndarray
    fun: float
    evaluations: int
    history: np.ndarray
    trajectory: np.ndarray
    algorithm: str
    seed: int
    status: str
    message: str
    failed: int = 0

    @property
    def success(self) -> bool:
        """True when at least one evaluation succeeded."""
        return self.failed < self.evaluations

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (without the history arrays)."""
        return {
            "x": self.x.tolist(),
            "fun": self.fun,
            "evaluations": self.evaluations,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "status": self.status,
            "message": self.message,
            "failed": self.failed,
        }


@dataclass(frozen=True, eq=False)
class BothResult:
    """Outcome of :func:`minimize_both`: both runs and how they compare.

    Attributes
    ----------
    complex, ga : OptimizeResult
        Each is identical to :func:`minimize` with that algorithm and seed.
    best : str
        Name of the run with the lower value (``"complex"`` on a tie).
    comparison : dict
        ``fun`` and ``evaluations`` per algorithm, ``fun_difference``
        (``ga.fun - complex.fun``), ``x_distance`` (largest difference between
        the two best points relative to the bounds, [-]), ``shared`` (distinct
        points asked by both, evaluated once thanks to the shared cache).
    """

    complex: OptimizeResult
    ga: OptimizeResult
    best: str
    comparison: dict[str, Any]

    @property
    def x(self) -> np.ndarray:
        """Best point of the better run."""
        return getattr(self, self.best).x

    @property
    def fun(self) -> float:
        """Value of the better run."""
        return getattr(self, self.best).fun

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "complex": self.complex.to_dict(),
            "ga": self.ga.to_dict(),
            "best": self.best,
            "comparison": self.comparison,
        }


class Trace:
    """Everything one algorithm consumed, in order (filled by :func:`run_ask_tell`)."""

    def __init__(self, optimizer: AskTell, budget: int) -> None:
        self.optimizer = optimizer
        self.budget = budget
        self.X: list[np.ndarray] = []
        self.F: list[np.ndarray] = []
        self.status_list: list[str] = []
        self.finished = False
        self.status = "running"
        self.message = ""
        self.count = 0  # values consumed so far

    def record(self, X: np.ndarray, F: np.ndarray, status: Sequence[str]) -> None:
        self.X.append(np.array(X, dtype=float))
        self.F.append(np.array(F, dtype=float))
        self.status_list.extend(status)
        self.count += len(X)

    def finish(self, status: str, message: str) -> None:
        self.finished = True
        self.status, self.message = status, message

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """All consumed points ``(N, n)`` and values ``(N,)`` or ``(N, n_obj)``."""
        n = self.X[0].shape[1] if self.X else 0
        X = np.concatenate(self.X) if self.X else np.empty((0, n))
        F = np.concatenate(self.F) if self.F else np.empty(0)
        return X, F

    def keys(self) -> set[bytes]:
        X, _ = self.arrays()
        return {np.ascontiguousarray(row).tobytes() for row in X}

    def result(self, algorithm: str, seed: int) -> OptimizeResult:
        X, F = self.arrays()
        if len(F) == 0:
            raise ParameterError("no evaluation was made; budget must be >= 1")
        history = np.minimum.accumulate(F)
        best_idx = np.empty(len(F), dtype=int)
        b = 0
        for i in range(len(F)):
            if F[i] < F[b]:
                b = i
            best_idx[i] = b
        trajectory = X[best_idx]
        history.setflags(write=False)
        trajectory.setflags(write=False)
        x = X[b].copy()
        x.setflags(write=False)
        return OptimizeResult(
            x=x,
            fun=float(F[b]),
            evaluations=len(F),
            history=history,
            trajectory=trajectory,
            algorithm=algorithm,
            seed=seed,
            status=self.status,
            message=self.message,
            failed=sum(s != "ok" for s in self.status_list),
        )


def run_ask_tell(optimizers: Sequence[AskTell], evaluator: Evaluator, budget: int) -> list[Trace]:
    """Drive ask/tell algorithms side by side on one evaluator until each stops.

    Each round asks every running algorithm for its batch, evaluates all batches
    in one call (in that fixed order, so workers stay busy and shared points are
    evaluated once) and tells each its values.  An algorithm stops when it is
    done, or after ``budget`` values.
    """
    traces = [Trace(opt, budget) for opt in optimizers]
    while True:
        asks = []
        for tr in traces:
            if tr.finished:
                continue
            opt = tr.optimizer
            remaining = budget - tr.count
            if opt.done:
                tr.finish(opt.status, opt.message)
                continue
            if remaining <= 0:
                tr.finish("budget", f"budget of {budget} evaluations spent")
                continue
            X = np.asarray(opt.ask(), dtype=float)
            if len(X) == 0:
                tr.finish(opt.status if opt.done else "converged", opt.message or "nothing to ask")
                continue
            asks.append((tr, X, X[:remaining]))
        if not asks:
            return traces
        ev = evaluator.evaluate(np.concatenate([x for _, _, x in asks]))
        pos = 0
        for tr, X_full, X in asks:
            F = ev.F[pos : pos + len(X)]
            st = ev.status[pos : pos + len(X)]
            pos += len(X)
            tr.record(X, F, st)
            if len(X) == len(X_full):
                tr.optimizer.tell(X_full, F)
            else:
                tr.finish("budget", f"budget of {budget} evaluations spent")


# ------------------------------------------------------------------- construction
def _option_names(cls: type) -> list[str]:
    params = inspect.signature(cls.__init__).parameters
    return [p for p in params if p not in ("self", "bounds", "seed")]


def _algorithm_class(name: Any) -> type:
    if name == "complex":
        return ComplexRF
    if name == "ga":
        from flowdivider.optimize.ga import GeneticAlgorithm

        return GeneticAlgorithm
    raise ParameterError(f"algorithm = {name!r} is not one of {', '.join(map(repr, ALGORITHMS))}")


def _check_options(name: str, cls: type, options: Any) -> dict[str, Any]:
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ParameterError(f"options for {name!r} must be a dict, got {options!r}")
    accepted = _option_names(cls)
    for key in options:
        if key not in accepted:
            raise ParameterError(
                f"options: {key!r} is not an option of algorithm {name!r}; accepted: "
                + ", ".join(accepted)
            )
    return dict(options)


def make_optimizer(
    algorithm: str,
    bounds: Any,
    seed: int = 1,
    options: dict[str, Any] | None = None,
    penalty: float = PENALTY,
) -> AskTell:
    """Build the ask/tell object of ``algorithm`` (``"complex"`` or ``"ga"``).

    Complex-RF treats values ``>= penalty`` as failed evaluations unless
    ``options`` sets ``infeasible``.
    """
    cls = _algorithm_class(algorithm)
    opts = _check_options(algorithm, cls, options)
    if cls is ComplexRF:
        opts.setdefault("infeasible", penalty)
    return cls(bounds, seed=seed, **opts)


def _check_optimizer(optimizer: Any, lb: np.ndarray, ub: np.ndarray, options: Any,
                     penalty: float) -> AskTell:
    """An algorithm object given to :func:`minimize`: the protocol, its bounds, its
    infeasibility threshold (failed evaluations, valued ``penalty``, must be infeasible)."""
    if not isinstance(optimizer, AskTell):
        raise ParameterError(
            f"algorithm = {optimizer!r} is not one of {', '.join(map(repr, ALGORITHMS))} "
            "nor an ask/tell object (name, status, message, done, ask(), tell(X, F))"
        )
    if options is not None:
        raise ParameterError("options apply to an algorithm given by name; configure the "
                             f"{type(optimizer).__name__} object instead")
    own = (getattr(optimizer, "lb", None), getattr(optimizer, "ub", None))
    if own[0] is not None and own[1] is not None and not (
        np.array_equal(own[0], lb) and np.array_equal(own[1], ub)
    ):
        raise ParameterError(f"algorithm: the {type(optimizer).__name__} object was built "
                             "for other bounds than the bounds given to minimize")
    threshold = getattr(optimizer, "infeasible", None)
    if threshold is not None and threshold > penalty:
        raise ParameterError(
            f"algorithm: infeasible = {threshold:g} is above penalty = {penalty:g}, so "
            "failed evaluations would look feasible; build it with infeasible <= penalty"
        )
    return optimizer


def _validate_common(
    func: Any,
    bounds: Any,
    budget: Any,
    seed: Any,
    workers: Any,
    out: Any,
    resume: Any,
    penalty: Any,
) -> tuple[np.ndarray, np.ndarray, int, int, int, float]:
    """Check the arguments shared by the drivers (ParameterError naming the bad one)."""
    if not callable(func):
        raise ParameterError(f"func = {func!r} must be callable")
    lb, ub = as_bounds(bounds)
    budget = as_count("budget", budget)
    seed = as_seed(seed)
    workers = as_workers(workers)
    if not (isinstance(resume, bool) or resume == "auto"):
        raise ParameterError(f"resume = {resume!r} must be True, False or 'auto'")
    if resume and out is None:
        raise ParameterError("resume = True needs out, the directory of the run to resume")
    return lb, ub, budget, seed, workers, finite("penalty", penalty)


def _config(
    kind: str,
    func: Callable,
    lb: np.ndarray,
    ub: np.ndarray,
    budget: int,
    seed: int,
    algorithms: dict[str, dict[str, Any]],
    penalty: float,
) -> dict[str, Any]:
    """The run's configuration: everything that decides its evaluations and candidates.

    An objective with a ``run_config()`` method (returning a JSON-ready dict: every
    setting that decides a value, e.g. :class:`~flowdivider.studies.objectives.
    ValveObjective`'s base design, scenario, backend and temperature) has it stored
    under ``"objective"`` (and only its class under ``"function"``), so that a resume
    with any of them changed is refused naming the setting.  The package version is
    part of it: a resume by another version of the model is refused.
    """
    from flowdivider import __version__

    run_config = getattr(func, "run_config", None)
    config = {
        "format": CONFIG_FORMAT,
        "kind": kind,
        "function": describe_function(func),
        "bounds": np.column_stack([lb, ub]).tolist(),
        "budget": budget,
        "seed": seed,
        "algorithms": algorithms,
        "penalty": penalty,
        "package_version": __version__,
    }
    if callable(run_config):
        t = type(func)
        config["function"] = f"{t.__module__}.{t.__qualname__}"
        config["objective"] = run_config()
    return config


# ------------------------------------------------------------------------- public
def run_logged(func: Callable, optimizers: Sequence[AskTell], budget: int, config: dict,
               *, workers, scheduler, out, resume, penalty, progress, timeout,
               n_obj: int = 1) -> list[Trace]:
    """Run ``optimizers`` side by side (each ``budget`` values) on one :class:`Evaluator`
    (shared cache, run log, progress over all of them): the loop every entry point shares."""
    with Evaluator(func, workers=workers, scheduler=scheduler, out=out, resume=resume,
                   config=config, n_obj=n_obj, penalty=penalty, progress=progress,
                   timeout=timeout) as ev:
        if ev.progress is not None:
            ev.progress.total = len(optimizers) * budget
        return run_ask_tell(optimizers, ev, budget)


def minimize(
    func: Callable[[np.ndarray], float],
    bounds: Sequence[tuple[float, float]],
    algorithm: str | AskTell = "complex",
    budget: int = 2000,
    seed: int = 1,
    workers: int | None = 1,
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: bool = False,
    *,
    options: dict[str, Any] | None = None,
    penalty: float = PENALTY,
    timeout: float = CONNECT_TIMEOUT,
) -> OptimizeResult:
    """Minimise ``func`` over a box with Complex-RF or a genetic algorithm.

    Parameters
    ----------
    func : callable
        ``func(x) -> float`` for a 1-D float array ``x``; picklable (module-level)
        for ``workers > 1`` or Dask.  Exceptions, NaN and infinities are recorded
        and penalised (value ``penalty``), never fatal; a point where ``func``
        raises :class:`~flowdivider.optimize.evaluate.Infeasible` is valued
        ``penalty + violation`` and never accepted by Complex-RF.
    bounds : sequence of (low, high)
        Finite, ``low < high`` for each parameter.
    algorithm : {"complex", "ga"} or AskTell
        Complex-RF (:class:`~flowdivider.optimize.complex_rf.ComplexRF`) or pymoo's
        GA (:class:`~flowdivider.optimize.ga.GeneticAlgorithm`) by name, or an
        ask/tell object not yet run (e.g. ``ComplexRF(bounds, seed=2, k=12)``, or
        anything satisfying :class:`AskTell`) built for the same ``bounds``; its own
        seed (attribute ``seed``) then replaces ``seed``.
    budget : int
        Maximum number of evaluations, >= 1.
    seed : int
        Seed (>= 0); the result depends only on it, not on workers or Dask.
    workers : int or None
        1: in this process; > 1: a local process pool; None: every local core.
    scheduler : str, optional
        Address of a running Dask scheduler (``"tcp://host:port"``); an unreachable
        one is refused (:class:`ParameterError`) after ``timeout`` seconds.
    out : path, optional
        Directory for ``evaluations.jsonl`` (every evaluation, one JSON line,
        fsynced), ``config.json`` and ``result.json``.
    resume : bool or "auto"
        Continue the interrupted run in ``out``: the same configuration is
        required (a different one is refused, naming what differs); logged points
        are not evaluated again.  ``"auto"``: continue it if its configuration is the
        same, otherwise start afresh there (for commands that rerun onto one
        directory).  The directory is locked for the run (a second run on it is
        refused, :class:`~flowdivider.optimize.runlog.RunLocked`).
    progress : bool
        Throttled progress on stderr.
    options : dict, optional
        Keyword arguments of the algorithm class named (e.g. ``{"xtol": 1e-6}`` or
        ``{"pop_size": 50}``); not with an algorithm object.
    penalty : float
        Value given to failed evaluations.
    timeout : float
        Seconds to connect to ``scheduler`` [s].

    Returns
    -------
    OptimizeResult
    """
    lb, ub, budget, seed, workers, penalty = _validate_common(
        func, bounds, budget, seed, workers, out, resume, penalty
    )
    if isinstance(algorithm, str):
        cls = _algorithm_class(algorithm)
        opts = _check_options(algorithm, cls, options)
        optimizer = make_optimizer(algorithm, np.column_stack([lb, ub]), seed, opts, penalty)
        settings: dict[str, Any] = opts
    else:
        optimizer = _check_optimizer(algorithm, lb, ub, options, penalty)
        algorithm, seed = optimizer.name, getattr(optimizer, "seed", seed)
        settings = {"object": describe_function(optimizer)}
    config = _config("minimize", func, lb, ub, budget, seed, {algorithm: settings},
                     float(penalty))
    (trace,) = run_logged(func, [optimizer], budget, config, workers=workers,
                          scheduler=scheduler, out=out, resume=resume, penalty=penalty,
                          progress=progress, timeout=timeout)
    result = trace.result(algorithm, seed)
    if out is not None:
        write_json(Path(out) / RESULT_NAME, result.to_dict())
    return result


def minimize_both(
    func: Callable[[np.ndarray], float],
    bounds: Sequence[tuple[float, float]],
    budget: int = 2000,
    seed: int = 1,
    workers: int | None = 1,
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: bool = False,
    *,
    complex_options: dict[str, Any] | None = None,
    ga_options: dict[str, Any] | None = None,
    penalty: float = PENALTY,
    timeout: float = CONNECT_TIMEOUT,
) -> BothResult:
    """Run Complex-RF and the GA side by side on one shared cache (Andersson 2001).

    The two algorithms alternate ask/tell rounds; each round's two batches are
    evaluated together, so a pool of workers is shared, and a point asked by both
    is evaluated once.  Each algorithm has its own ``budget`` and uses ``seed``;
    each result equals :func:`minimize` with that algorithm and seed.  The other
    parameters are those of :func:`minimize`.
    """
    lb, ub, budget, seed, workers, penalty = _validate_common(
        func, bounds, budget, seed, workers, out, resume, penalty
    )
    b = np.column_stack([lb, ub])
    opts = {
        "complex": _check_options("complex", ComplexRF, complex_options),
        "ga": _check_options("ga", _algorithm_class("ga"), ga_options),
    }
    optimizers = [make_optimizer(name, b, seed, opts[name], penalty) for name in ALGORITHMS]
    config = _config("minimize_both", func, lb, ub, budget, seed, opts, float(penalty))
    traces = run_logged(func, optimizers, budget, config, workers=workers,
                        scheduler=scheduler, out=out, resume=resume, penalty=penalty,
                        progress=progress, timeout=timeout)
    res = {name: tr.result(name, seed) for name, tr in zip(ALGORITHMS, traces, strict=True)}
    rc, rg = res["complex"], res["ga"]
    best = "complex" if rc.fun <= rg.fun else "ga"
    comparison = {
        "fun": {"complex": rc.fun, "ga": rg.fun},
        "evaluations": {"complex": rc.evaluations, "ga": rg.evaluations},
        "fun_difference": rg.fun - rc.fun,
        "x_distance": float(np.max(np.abs(rc.x - rg.x) / (ub - lb))),
        "shared": len(traces[0].keys() & traces[1].keys()),
        "better": best,
    }
    result = BothResult(complex=rc, ga=rg, best=best, comparison=comparison)
    if out is not None:
        write_json(Path(out) / RESULT_NAME, result.to_dict())
    return result
