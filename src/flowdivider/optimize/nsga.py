"""NSGA-II (pymoo) for a vector objective: the Pareto front, on the same evaluator.

NSGA-II (Deb, Pratap, Agarwal & Meyarivan 2002, IEEE Trans. Evol. Comp. 6:182)
via :class:`pymoo.algorithms.moo.nsga2.NSGA2`, driven by ask/tell like the GA, so
evaluations run serially, on local processes or on Dask, are cached, logged and
resumable exactly as for :func:`~flowdivider.optimize.minimize`.  A point of the
front is then chosen by goal attainment (:meth:`ParetoResult.select`), which is
what pymoo's achievement-scalarisation decomposition does over a Pareto set.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.files import write_json
from flowdivider.optimize.evaluate import CONNECT_TIMEOUT, PENALTY, as_count
from flowdivider.optimize.ga import PymooAskTell, default_pop_size
from flowdivider.optimize.goal import GoalSpec
from flowdivider.optimize.minimize import RESULT_NAME, _config, _validate_common, run_logged


class NSGA2AskTell(PymooAskTell):
    """pymoo's NSGA-II with the ask/tell protocol (runs until the budget is spent).

    Parameters
    ----------
    bounds : sequence of (low, high)
    n_obj : int
        Number of objectives, >= 2.
    seed : int
    pop_size : int, optional
        Default ``10 n`` clipped to ``[20, 100]``.
    """

    name = "nsga2"

    def __init__(
        self, bounds: Any, n_obj: int, *, seed: int = 1, pop_size: int | None = None
    ) -> None:
        from pymoo.algorithms.moo.nsga2 import NSGA2

        n_obj = as_count("n_obj", n_obj, low=2)
        n = len(np.asarray(bounds, dtype=float).reshape(-1, 2))
        pop = default_pop_size(n) if pop_size is None else as_count("pop_size", pop_size, 2)
        self.pop_size = pop
        super().__init__(
            NSGA2(pop_size=pop, eliminate_duplicates=True), bounds, seed=seed, n_obj=n_obj
        )


@dataclass(frozen=True, eq=False)
class ParetoResult:
    """Non-dominated points among every evaluation of :func:`pareto_front`.

    Attributes
    ----------
    X : ndarray
        ``(p, n)`` non-dominated points, sorted by the first objective.
    F : ndarray
        ``(p, n_obj)`` their objective values.
    evaluations : int
    algorithm : str
        ``"nsga2"``.
    seed : int
    status, message : str
    failed : int
        Penalised evaluations (never on the front unless every evaluation failed).
    """

    X: np.ndarray
    F: np.ndarray
    evaluations: int
    algorithm: str
    seed: int
    status: str
    message: str
    failed: int = 0

    def select(self, spec: GoalSpec) -> tuple[np.ndarray, np.ndarray]:
        """The front's point with the best goal attainment: ``(x, F)``."""
        if spec.n_obj != self.F.shape[1]:
            raise ParameterError(f"spec has {spec.n_obj} objectives, the front {self.F.shape[1]}")
        i = spec.select(self.F)
        return self.X[i].copy(), self.F[i].copy()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "X": self.X.tolist(),
            "F": self.F.tolist(),
            "evaluations": self.evaluations,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "status": self.status,
            "message": self.message,
            "failed": self.failed,
        }


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``F`` (minimised) that no other row dominates."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if len(F) == 0:
        return np.empty(0, dtype=int)
    return np.asarray(NonDominatedSorting().do(F, only_non_dominated_front=True), dtype=int)


def pareto_front(
    func: Callable[[np.ndarray], Sequence[float]],
    bounds: Sequence[tuple[float, float]],
    n_obj: int,
    budget: int = 2000,
    seed: int = 1,
    workers: int | None = 1,
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: bool = False,
    *,
    pop_size: int | None = None,
    penalty: float = PENALTY,
    timeout: float = CONNECT_TIMEOUT,
) -> ParetoResult:
    """Approximate the Pareto front of ``func`` (``n_obj`` values, all minimised).

    Parameters are those of :func:`~flowdivider.optimize.minimize`, plus
    ``n_obj`` (>= 2) and ``pop_size``.  ``func(x)`` returns ``n_obj`` floats.
    """
    lb, ub, budget, seed, workers, penalty = _validate_common(
        func, bounds, budget, seed, workers, out, resume, penalty
    )
    n_obj = as_count("n_obj", n_obj, low=2)
    b = np.column_stack([lb, ub])
    optimizer = NSGA2AskTell(b, n_obj, seed=seed, pop_size=pop_size)
    config = _config(
        "pareto_front",
        func,
        lb,
        ub,
        budget,
        seed,
        {"nsga2": {"pop_size": optimizer.pop_size, "n_obj": n_obj}},
        float(penalty),
    )
    (trace,) = run_logged(func, [optimizer], budget, config, workers=workers,
                          scheduler=scheduler, out=out, resume=resume, penalty=penalty,
                          progress=progress, timeout=timeout, n_obj=n_obj)
    X, F = trace.arrays()
    ok = np.array([s == "ok" for s in trace.status_list], dtype=bool)
    candidates = np.flatnonzero(ok) if ok.any() else np.arange(len(F))
    # one row per distinct point, first occurrence
    _, first = np.unique(X[candidates], axis=0, return_index=True)
    candidates = candidates[np.sort(first)]
    front = candidates[non_dominated(F[candidates])]
    front = front[np.lexsort(F[front].T[::-1])]
    result = ParetoResult(
        X=X[front],
        F=F[front],
        evaluations=len(F),
        algorithm="nsga2",
        seed=seed,
        status=trace.status,
        message=trace.message,
        failed=int((~ok).sum()),
    )
    if out is not None:
        write_json(Path(out) / RESULT_NAME, result.to_dict())
    return result
