"""Goal attainment: one number from several objectives (paper Eq. 15, MATLAB ``fgoalattain``).

With objectives ``F_i(X)``, goals ``F_i*`` and weights ``w_i > 0``:

* absolute form (the paper's, the default): minimise
  ``max_i |F_i - F_i*| / w_i``, so beating a goal is penalised like missing it;
* signed form (MATLAB ``fgoalattain``, which solves ``min gamma`` subject to
  ``F_i - w_i gamma <= F_i*``): minimise ``max_i (F_i - F_i*) / w_i``; beating
  every goal gives a negative value.  When no goal is attained the two coincide.

The paper writes Eq. 15 as ``lambda_i = w'_i (F_i - F_i*) / F_i*`` with the House
of Quality importance ``w'_i`` (Tables 1-2); that is the form above with
``w_i = |F_i*| / w'_i``, which :meth:`GoalSpec.from_paper` builds.  Demands
("D" in the tables, e.g. stability) are not goals: apply them as a constraint or
a penalty before aggregating.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError

FORMS = ("absolute", "signed")


@dataclass(frozen=True)
class GoalSpec:
    """Names, goals ``F_i*``, weights ``w_i`` and form of a goal-attainment objective.

    Parameters
    ----------
    names : sequence of str
        One distinct, non-empty name per objective.
    goals : sequence of float
        Goals ``F_i*`` [unit of objective ``i``], finite.
    weights : sequence of float
        Weights ``w_i`` [unit of objective ``i``], finite and > 0: a deviation of
        ``w_i`` from the goal counts as 1.
    form : {"absolute", "signed"}
        ``max_i |F_i - F_i*| / w_i`` (paper Eq. 15) or ``max_i (F_i - F_i*) / w_i``
        (MATLAB ``fgoalattain``).
    """

    names: tuple[str, ...]
    goals: tuple[float, ...]
    weights: tuple[float, ...]
    form: str = "absolute"

    def __post_init__(self) -> None:
        names = tuple(self.names) if not isinstance(self.names, str) else (self.names,)
        if not names:
            raise ParameterError("names must name at least one objective")
        for i, nm in enumerate(names):
            if not isinstance(nm, str) or not nm:
                raise ParameterError(f"names[{i}] = {nm!r} must be a non-empty string")
        if len(set(names)) != len(names):
            dup = next(nm for nm in names if names.count(nm) > 1)
            raise ParameterError(f"names: {dup!r} appears more than once")
        goals = _floats("goals", self.goals, len(names))
        weights = _floats("weights", self.weights, len(names))
        for i, w in enumerate(weights):
            if not w > 0:
                raise ParameterError(
                    f"weights[{i}] ({names[i]}) = {w:g} is outside the accepted range (0, inf)"
                )
        if self.form not in FORMS:
            raise ParameterError(f"form = {self.form!r} is not one of {', '.join(FORMS)}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "goals", goals)
        object.__setattr__(self, "weights", weights)

    @classmethod
    def from_paper(
        cls,
        names: Sequence[str],
        goals: Sequence[float],
        importance: Sequence[float],
        form: str = "absolute",
    ) -> GoalSpec:
        """Paper Eq. 15: ``lambda_i = w'_i (F_i - F_i*) / F_i*`` with importance ``w'_i``.

        Builds weights ``w_i = |F_i*| / w'_i``; every goal must be non-zero and
        every importance > 0 (the House of Quality weights, e.g. 3, 3, 1).
        """
        names = tuple(names)
        g = _floats("goals", goals, len(names))
        imp = _floats("importance", importance, len(names))
        for i in range(len(names)):
            if g[i] == 0:
                raise ParameterError(
                    f"goals[{i}] ({names[i]}) = 0: the paper's Eq. 15 divides by the goal; "
                    "give a non-zero goal or use GoalSpec(weights=...) directly"
                )
            if not imp[i] > 0:
                raise ParameterError(
                    f"importance[{i}] ({names[i]}) = {imp[i]:g} is outside the accepted "
                    "range (0, inf)"
                )
        return cls(names, g, tuple(abs(gi) / wi for gi, wi in zip(g, imp, strict=True)), form)

    @property
    def n_obj(self) -> int:
        """Number of objectives."""
        return len(self.names)

    def lambdas(self, F: Any) -> np.ndarray:
        r"""Signed per-objective attainment ``lambda_i = (F_i - F_i*) / w_i`` [-].

        ``F`` has shape ``(n_obj,)`` or ``(m, n_obj)``; so has the result.
        """
        F = self._check(F)
        return (F - np.asarray(self.goals)) / np.asarray(self.weights)

    def __call__(self, F: Any) -> float | np.ndarray:
        """Aggregate: ``max_i |lambda_i|`` (absolute) or ``max_i lambda_i`` (signed) [-].

        A float for one objective vector, an array for ``(m, n_obj)``.
        """
        if type(F) is np.ndarray and F.shape == (self.n_obj,) and F.dtype == np.float64:
            # one design's vector (an optimiser's every evaluation): the same IEEE
            # arithmetic on Python floats, ~1 us instead of ~20 us of small-array numpy
            lam = [(f - g) / w for f, g, w in zip(F.tolist(), self.goals, self.weights,
                                                   strict=True)]
            if all(math.isfinite(v) for v in lam):
                return max(map(abs, lam)) if self.form == "absolute" else max(lam)
        lam = self.lambdas(F)  # (also the check and message of a non-finite value)
        agg = np.max(np.abs(lam) if self.form == "absolute" else lam, axis=-1)
        return float(agg) if np.ndim(agg) == 0 else agg

    def select(self, F: Any) -> int:
        """Row of ``F`` (``(m, n_obj)``, e.g. a Pareto front) with the best aggregate."""
        agg = np.atleast_1d(self(np.atleast_2d(F)))
        return int(np.argmin(agg))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        return {
            "names": list(self.names),
            "goals": list(self.goals),
            "weights": list(self.weights),
            "form": self.form,
        }

    def _check(self, F: Any) -> np.ndarray:
        try:
            a = np.asarray(F, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError("F must be an array of objective values") from None
        if a.ndim not in (1, 2) or a.shape[-1] != self.n_obj:
            raise ParameterError(
                f"F must have {self.n_obj} objective values ({', '.join(self.names)}) per "
                f"row, got shape {a.shape}"
            )
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            j = int(bad[0][-1])
            raise ParameterError(f"F ({self.names[j]}) = {a[tuple(bad[0])]} must be finite")
        return a


def goal_attainment(
    F: Any, goals: Sequence[float], weights: Sequence[float], form: str = "absolute"
) -> float | np.ndarray:
    """``max_i |F_i - F_i*| / w_i`` (absolute) or ``max_i (F_i - F_i*) / w_i`` (signed) [-].

    Paper Eq. 15 (absolute, with ``w_i = |F_i*| / importance_i``) and MATLAB
    ``fgoalattain`` (signed).  See :class:`GoalSpec`.
    """
    names = tuple(f"F{i}" for i in range(len(goals)))
    return GoalSpec(names, tuple(goals), tuple(weights), form)(F)


class GoalObjective:
    """``x -> spec(func(x))``: a vector objective turned into one goal-attainment value.

    Picklable when ``func`` is (a module-level function), so it can be handed to
    :func:`~flowdivider.optimize.minimize` with worker processes or Dask.
    """

    def __init__(self, func: Callable[[np.ndarray], Any], spec: GoalSpec) -> None:
        if not callable(func):
            raise ParameterError(f"func = {func!r} must be callable")
        if not isinstance(spec, GoalSpec):
            raise ParameterError(f"spec = {spec!r} must be a GoalSpec")
        self.func = func
        self.spec = spec

    def __call__(self, x: np.ndarray) -> float:
        return float(self.spec(self.func(x)))

    def describe(self) -> str:
        """Stable text for run configurations."""
        name = f"{getattr(self.func, '__module__', '?')}.{getattr(self.func, '__qualname__', '?')}"
        return f"{name}, {self.spec.to_dict()}"


def _floats(name: str, values: Any, n: int) -> tuple[float, ...]:
    try:
        seq = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {values!r} must be a sequence of numbers") from None
    if len(seq) != n:
        raise ParameterError(f"{name} has {len(seq)} values, expected {n} (one per objective)")
    for i, v in enumerate(seq):
        if not math.isfinite(v):
            raise ParameterError(f"{name}[{i}] = {v} must be a finite number")
    return tuple(seq)
