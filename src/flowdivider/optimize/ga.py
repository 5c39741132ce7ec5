"""Genetic algorithm (pymoo) behind the same ask/tell protocol as :class:`ComplexRF`.

pymoo (Blank & Deb 2020, "pymoo: Multi-objective optimization in Python", IEEE
Access 8:89497) is driven through its own ask/tell interface
(``algorithm.ask() -> Population``, ``algorithm.tell(infills=pop)``), so the
objective is never called by pymoo: :class:`~flowdivider.optimize.evaluate.Evaluator`
evaluates the asked population (serially, on processes or on Dask) and the values
are handed back.  pymoo 0.6.2 draws every random number from
``algorithm.random_state = numpy.random.default_rng(seed)``, so a run depends only
on its seed, never on the global numpy state nor on the order evaluations finish.

The GA is :class:`pymoo.algorithms.soo.nonconvex.ga.GA` with pymoo's defaults
(random initial sampling, binary tournament selection, simulated binary crossover
SBX with ``eta = 15``, polynomial mutation with ``eta = 20``, (mu + lambda)
survival, duplicate elimination) and a population of ``10 n`` clipped to
``[20, 100]``.  A GA has no natural convergence test; here it stops ("converged")
when its best value improved by less than ``ftol * max(1, |f_best|)`` over
``period`` generations, otherwise it runs until the budget is spent.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.optimize.checks import as_bounds, as_count, as_seed
from flowdivider.validate import in_range

#: Generations without relative improvement above ``ftol`` before the GA stops.
PERIOD = 30
FTOL = 1e-8


def default_pop_size(n: int) -> int:
    """Population size ``10 n`` clipped to ``[20, 100]``."""
    return int(min(100, max(20, 10 * n)))


class PymooAskTell:
    """Wrap a pymoo algorithm in the ``ask() / tell(X, F) / done`` protocol.

    Parameters
    ----------
    algorithm : pymoo Algorithm
        Not yet set up.
    bounds : sequence of (low, high)
    seed : int
    n_obj : int
        Objective values per candidate.
    """

    name = "pymoo"

    def __init__(self, algorithm: Any, bounds: Any, *, seed: int, n_obj: int) -> None:
        from pymoo.core.problem import Problem
        from pymoo.core.termination import NoTermination

        self.lb, self.ub = as_bounds(bounds)
        self.n = self.lb.size
        self.seed = as_seed(seed)
        self.n_obj = as_count("n_obj", n_obj)
        self.problem = Problem(n_var=self.n, n_obj=self.n_obj, xl=self.lb, xu=self.ub)
        self.algorithm = algorithm
        self.algorithm.setup(
            self.problem, termination=NoTermination(), seed=self.seed, verbose=False
        )
        self.evaluations = 0
        self.generation = 0
        self.status = "running"
        self.message = ""
        self._pending: Any = None
        self._pending_X: np.ndarray | None = None

    @property
    def done(self) -> bool:
        """True once the algorithm's own stopping test has fired."""
        return self.status != "running"

    def ask(self) -> np.ndarray:
        """Next population to evaluate, shape ``(m, n)``; the same until told."""
        if self.done:
            return np.empty((0, self.n))
        if self._pending is None:
            self._pending = self.algorithm.ask()
            self._pending_X = np.array(self._pending.get("X"), dtype=float).reshape(-1, self.n)
        return self._pending_X.copy()

    def tell(self, X: Any, F: Any) -> None:
        """Give the values of the candidates of the last ``ask``."""
        from pymoo.core.evaluator import Evaluator as PymooEvaluator
        from pymoo.problems.static import StaticProblem

        X = np.asarray(X, dtype=float)
        if (
            self._pending is None
            or X.shape != self._pending_X.shape
            or not np.array_equal(X, self._pending_X)
        ):
            raise ParameterError("X passed to tell() must be the batch returned by ask()")
        F = np.asarray(F, dtype=float).reshape(len(X), self.n_obj)
        if not np.all(np.isfinite(F)):
            raise ParameterError("F must be finite (penalise failed evaluations)")
        pop = self._pending
        PymooEvaluator().eval(StaticProblem(self.problem, F=F), pop)
        self.algorithm.tell(infills=pop)
        self._pending = None
        self._pending_X = None
        self.evaluations += len(X)
        self.generation += 1
        self._after_tell(F)

    def _after_tell(self, F: np.ndarray) -> None:
        """Hook: stopping tests of subclasses."""


class GeneticAlgorithm(PymooAskTell):
    """pymoo's single-objective GA with an ask/tell interface and a stall test.

    Parameters
    ----------
    bounds : sequence of (low, high)
    seed : int
    pop_size : int, optional
        Population size (default ``10 n`` clipped to ``[20, 100]``).
    n_offsprings : int, optional
        Candidates per generation after the first (default ``pop_size``).
    period : int
        Stall window [generations]; see ``ftol``.
    ftol : float
        Stop when the best value improved by less than ``ftol * max(1, |f_best|)``
        over ``period`` generations; 0 disables the test.
    eliminate_duplicates : bool
        pymoo's duplicate elimination (no point asked twice within a run).
    """

    name = "ga"

    def __init__(
        self,
        bounds: Any,
        *,
        seed: int = 1,
        pop_size: int | None = None,
        n_offsprings: int | None = None,
        period: int = PERIOD,
        ftol: float = FTOL,
        eliminate_duplicates: bool = True,
    ) -> None:
        from pymoo.algorithms.soo.nonconvex.ga import GA

        lb, _ = as_bounds(bounds)
        pop = default_pop_size(lb.size) if pop_size is None else as_count("pop_size", pop_size, 2)
        noff = pop if n_offsprings is None else as_count("n_offsprings", n_offsprings)
        self.pop_size, self.n_offsprings = pop, noff
        self.period = as_count("period", period)
        self.ftol = in_range("ftol", ftol, 0.0)
        self.eliminate_duplicates = bool(eliminate_duplicates)
        algorithm = GA(
            pop_size=pop, n_offsprings=noff, eliminate_duplicates=bool(eliminate_duplicates)
        )
        super().__init__(algorithm, bounds, seed=seed, n_obj=1)
        self.best_f = math.inf
        self.best_x: np.ndarray | None = None
        self._best_per_generation: list[float] = []

    def describe(self) -> str:
        """The settings, as text (for run configurations)."""
        return (f"seed={self.seed}, pop_size={self.pop_size}, n_offsprings={self.n_offsprings}, "
                f"period={self.period}, ftol={self.ftol!r}, "
                f"eliminate_duplicates={self.eliminate_duplicates}")

    def tell(self, X: Any, F: Any) -> None:  # noqa: D102 - documented in the base class
        X = np.asarray(X, dtype=float)
        F1 = np.asarray(F, dtype=float).reshape(-1)
        super().tell(X, F1)
        i = int(np.argmin(F1))
        if F1[i] < self.best_f:
            self.best_f, self.best_x = float(F1[i]), X[i].copy()

    def _after_tell(self, F: np.ndarray) -> None:
        best = min(self.best_f, float(np.min(F)))
        self._best_per_generation.append(best)
        h = self._best_per_generation
        if self.ftol > 0 and len(h) > self.period:
            gain = h[-1 - self.period] - h[-1]
            if gain < self.ftol * max(1.0, abs(h[-1])):
                self.status = "converged"
                self.message = (
                    f"best value improved by {gain:.3g} (< ftol * max(1, |f_best|)) "
                    f"over the last {self.period} generations"
                )
