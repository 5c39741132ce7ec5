"""Has an optimisation converged, and does its optimum sit on a bound of the box?

The report's criterion for the goal-attainment runs (GA and Complex-RF on the same
cost ``max_i |lambda_i|``, Eq. 15).  A run set is **not converged** when either

* **the algorithms disagree**: their best values differ by more than
  :data:`AGREE_TOL` (10 %) of the smaller one, ``max - min > AGREE_TOL * max(min,
  LAMBDA_FLOOR)``.  Run side by side on one cost (Andersson 2001), two converged
  optimisers find the same optimum value; a gap means at least one has not arrived.
  :data:`LAMBDA_FLOOR` (0.01, 1 % of a goal at weight 1) sets the scale below which
  values count as equal: two runs closer than ``AGREE_TOL * LAMBDA_FLOOR`` = 0.001
  agree whatever their ratio; or
* **a run was still improving**: it stopped because its budget was spent (not by its
  own convergence test) and its best value fell by more than :data:`LATE_TOL` (1 %,
  relative to ``max(final best, LAMBDA_FLOOR)``) over the last :data:`TAIL_FRACTION`
  (a third) of its evaluations.  A converged search has stopped improving well
  before its budget ends; an improvement that late says more evaluations would find
  a better design.

Independently, a parameter of a best point **sits on a bound** when it lies within
:data:`BOUND_TOL` (0.1 %) of the box width from the lower or upper bound.  An optimum
on a bound is the bound's optimum, not the design's: the box, not the physics, decided
that parameter (Complex-RF clamps its points to the bounds exactly).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: fraction of a run's evaluations that is its "last part" [-]
TAIL_FRACTION = 1.0 / 3.0
#: relative fall of the best value over the last part above which a run still improves
LATE_TOL = 0.01
#: relative spread of the algorithms' best values above which they disagree [-]
AGREE_TOL = 0.10
#: cost below which differences do not count: 1 % of one goal at weight 1 [-]
LAMBDA_FLOOR = 0.01
#: distance from a bound, as a fraction of the box width, that counts as on it [-]
BOUND_TOL = 1e-3


@dataclass(frozen=True)
class RunCheck:
    """One optimiser run judged by the criterion.

    ``best`` its best ``max |lambda|``; ``late_improvement`` the relative fall of its
    best value over the last :data:`TAIL_FRACTION` of its history [-];
    ``improving`` whether that counts (budget spent and above :data:`LATE_TOL`);
    ``position`` each parameter's place in the box, 0 at the lower and 1 at the upper
    bound [-]; ``at_bounds`` the ``(parameter, "lower" | "upper")`` it sits on.
    """

    algorithm: str
    best: float
    evaluations: int
    status: str
    late_improvement: float
    improving: bool
    position: dict[str, float]
    at_bounds: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class ConvergenceCheck:
    """The runs judged together: ``spread`` of their best values (relative, as in
    :data:`AGREE_TOL`), ``agree``, ``converged`` and the ``reasons`` it is not."""

    runs: tuple[RunCheck, ...]
    spread: float
    agree: bool
    converged: bool
    reasons: tuple[str, ...]


def late_improvement(history: Sequence[float], tail: float = TAIL_FRACTION) -> float:
    """Relative fall of the best-so-far value over the last ``tail`` of ``history``:
    ``(h[k-1] - h[-1]) / max(h[-1], LAMBDA_FLOOR)`` with ``k = n - ceil(tail n)``
    (0 for a history of under two values)."""
    h = np.minimum.accumulate(np.asarray(history, dtype=float))
    n = h.size
    if n < 2:
        return 0.0
    k = max(n - math.ceil(tail * n), 1)
    return float((h[k - 1] - h[-1]) / max(h[-1], LAMBDA_FLOOR))


def box_position(x: Sequence[float], names: Sequence[str],
                 bounds: Mapping[str, Sequence[float]]) -> dict[str, float]:
    """Each parameter's place in its bounds, ``(x - lo)/(hi - lo)`` [-]."""
    return {n: (float(v) - bounds[n][0]) / (bounds[n][1] - bounds[n][0])
            for n, v in zip(names, x, strict=True)}


def at_bounds(position: Mapping[str, float],
              tol: float = BOUND_TOL) -> tuple[tuple[str, str], ...]:
    """``(name, "lower" | "upper")`` of each parameter within ``tol`` of a bound."""
    out = []
    for n, p in position.items():
        if p <= tol:
            out.append((n, "lower"))
        elif p >= 1.0 - tol:
            out.append((n, "upper"))
    return tuple(out)


def check_run(algorithm: str, run: Any, names: Sequence[str],
              bounds: Mapping[str, Sequence[float]]) -> RunCheck:
    """One :class:`~flowdivider.optimize.OptimizeResult` judged by the criterion."""
    late = late_improvement(run.history)
    pos = box_position(run.x, names, bounds)
    return RunCheck(algorithm=algorithm, best=float(run.fun),
                    evaluations=int(run.evaluations), status=str(run.status),
                    late_improvement=late,
                    improving=bool(run.status == "budget" and late > LATE_TOL),
                    position=pos, at_bounds=at_bounds(pos))


def spread(values: Sequence[float]) -> float:
    """``(max - min) / max(min, LAMBDA_FLOOR)`` of ``values`` (0 for one value)."""
    v = [float(x) for x in values]
    return (max(v) - min(v)) / max(min(v), LAMBDA_FLOOR) if v else 0.0


def check_convergence(runs: Mapping[str, Any], names: Sequence[str],
                      bounds: Mapping[str, Sequence[float]],
                      labels: Mapping[str, str] | None = None) -> ConvergenceCheck:
    """The criterion of the module text over ``runs`` (algorithm -> OptimizeResult);
    ``labels`` name the algorithms in the reasons."""
    labels = labels or {}
    checks = tuple(check_run(k, r, names, bounds) for k, r in runs.items())
    s = spread([c.best for c in checks])
    agree = s <= AGREE_TOL
    reasons = []
    if not agree:
        reasons.append("the algorithms disagree: " + ", ".join(
            f"{labels.get(c.algorithm, c.algorithm)} {c.best:.3g}" for c in checks))
    for c in checks:
        if c.improving:
            reasons.append(f"{labels.get(c.algorithm, c.algorithm)}'s best value still "
                           f"fell by {100 * c.late_improvement:.3g} % in the last "
                           f"{100 * TAIL_FRACTION:.0f} % of its evaluations")
    return ConvergenceCheck(runs=checks, spread=s, agree=agree, converged=not reasons,
                            reasons=tuple(reasons))


__all__ = ["AGREE_TOL", "BOUND_TOL", "LAMBDA_FLOOR", "LATE_TOL", "TAIL_FRACTION",
           "ConvergenceCheck", "RunCheck", "at_bounds", "box_position", "check_convergence",
           "check_run", "late_improvement", "spread"]
