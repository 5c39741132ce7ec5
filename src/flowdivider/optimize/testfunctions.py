"""Objective functions with known minima, for testing the optimisers.

They are module-level (so picklable by reference) and therefore usable in worker
processes and on Dask workers: ``ProcessPoolExecutor`` and ``distributed`` import
this module instead of shipping code.
"""

from __future__ import annotations

import time

import numpy as np


def sphere(x: np.ndarray) -> float:
    r"""Sphere function :math:`f(x) = \sum_j x_j^2` [-].

    Global minimum ``f = 0`` at ``x = 0``; convex and separable, the easiest test
    (Jamil & Yang 2013, "A literature survey of benchmark functions for global
    optimisation problems", function 137).
    """
    x = np.asarray(x, dtype=float)
    return float(np.sum(x * x))


def rosenbrock(x: np.ndarray) -> float:
    r"""Rosenbrock's valley :math:`f(x) = \sum_{j=1}^{n-1} 100 (x_{j+1} - x_j^2)^2 + (1 - x_j)^2`.

    Global minimum ``f = 0`` at ``x = (1, ..., 1)`` (Rosenbrock 1960, Computer
    Journal 3:175); for ``n = 4 ... 7`` there is also a local minimum near
    ``x = (-1, 1, ..., 1)`` (Shang & Qiu 2006, Evolutionary Computation 14:119);
    for ``n = 5`` it is ``f = 3.9308`` at ``x = (-0.962, 0.936, 0.881, 0.778, 0.605)``
    (Nelder-Mead from ``(-1, 1, 1, 1, 1)``).  A curved, badly scaled valley.
    """
    x = np.asarray(x, dtype=float)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def slow_sphere(x: np.ndarray, delay: float = 0.02) -> float:
    """:func:`sphere` after sleeping ``delay`` [s]: an "expensive" objective.

    Used to test parallel evaluation and interrupting/resuming a run.
    """
    time.sleep(delay)
    return sphere(x)


def failing_sphere(x: np.ndarray) -> float:
    """:func:`sphere`, but raises for ``x[0] > 0.5`` and returns NaN for ``x[0] < -0.5``.

    Used to test that failed evaluations are penalised and recorded, never fatal.
    """
    x = np.asarray(x, dtype=float)
    if x[0] > 0.5:
        raise ZeroDivisionError("failing_sphere: x[0] > 0.5")
    if x[0] < -0.5:
        return float("nan")
    return sphere(x)


def two_spheres(x: np.ndarray) -> np.ndarray:
    r"""Bi-objective test ``F = (|x|^2, |x - e_1 \cdot 2|^2)`` [-] (Schaffer-like).

    The Pareto set is the segment from ``0`` to ``(2, 0, ..., 0)``; on it
    ``sqrt(F_1) + sqrt(F_2) = 2``.
    """
    x = np.asarray(x, dtype=float)
    shifted = x.copy()
    shifted[0] -= 2.0
    return np.array([float(np.sum(x * x)), float(np.sum(shifted * shifted))])


def process_id(x: np.ndarray, delay: float = 0.05) -> float:
    """The id of the process that evaluated ``x`` (after sleeping ``delay`` [s]).

    Shows which worker ran an evaluation; not an objective to minimise.
    """
    import os

    time.sleep(delay)
    return float(os.getpid())


def infeasible_sphere(x: np.ndarray) -> float:
    """:func:`sphere` on ``x[0] <= 0.5``; beyond, infeasible (violation ``x[0] - 0.5``).

    An implicit constraint of the kind Box (1965) handles: the objective is not
    defined there and says so by raising :class:`~flowdivider.optimize.evaluate.Infeasible`.
    The constrained minimum is still ``f = 0`` at ``x = 0``.
    """
    from flowdivider.optimize.evaluate import Infeasible

    x = np.asarray(x, dtype=float)
    if x[0] > 0.5:
        raise Infeasible("infeasible_sphere: x[0] > 0.5", violation=float(x[0] - 0.5))
    return sphere(x)


def exit_process(x: np.ndarray) -> float:
    """Kill the process that evaluates it (a worker dying mid-task); for tests only."""
    import os

    os._exit(3)
