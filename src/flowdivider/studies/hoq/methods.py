r"""Sensitivity methods of the House of Quality, each one sample/analyse pair.

As in SALib, sampling and analysis are separate steps with arrays in and out::

    m = get_method("morris")
    X = m.sample(problem, n, seed)             # rows of parameter values [SI]
    Y = ...                                    # objective values, NaN where failed
    S, details = m.analyse(problem, X, Y, y0, seed)

``y0`` are the objective values at the nominal point ``problem.nominal``: every
method returns its sensitivities ``S`` (shape ``(n_objectives, n_parameters)``) on
one scale, the *elasticity* ``(dF/F)/(dx/x)`` [-] at the nominal design, so that they
can be scored alike.  The bounds default to ``x0 (1 +- h)`` (``h = rel_step``); the
same ``h`` sets the OAT step, so the three methods look at the same neighbourhood of
the design and their ``S`` are exactly equal for a linear model.

Methods are chosen by name from :data:`METHOD_REGISTRY` (:func:`get_method`):

``"oat"`` (:class:`OneAtATime`)
    Central-difference elasticities, the paper's procedure.  ``1 + 2 D`` evaluations.
``"morris"`` (:class:`Morris`)
    Morris (1991) elementary effects through SALib.  ``n (D + 1)`` evaluations.
``"sobol"`` (:class:`Sobol`)
    Sobol' total indices, Saltelli (2010) estimators through SALib.
    ``n (D + 2)`` evaluations.

Rows whose evaluation failed carry NaN in ``Y``: OAT falls back to the one-sided
difference; Morris drops the trajectories and Sobol' the base samples (blocks of
``D + 2`` rows) that contain one.  A cell that cannot be estimated is NaN.

References: Morris, M. (1991), Technometrics 33(2):161-174; Saltelli, A. et al.
(2010), Comput. Phys. Commun. 181:259-270; SALib (Herman & Usher 2017, J. Open Source
Softw. 2(9):97).
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from flowdivider.errors import ParameterError, SolverError

#: default sample sizes: Morris trajectories, Sobol' base samples
DEFAULT_N = {"morris": 20, "sobol": 256}
#: Morris grid levels (SALib's default; delta = levels / (2 (levels - 1)))
MORRIS_LEVELS = 4


@dataclass(frozen=True, eq=False)
class Problem:
    """The parameters varied: names, nominal values and bounds [SI].

    Attributes
    ----------
    names : tuple of str
        Parameter names, the columns of every sample ``X``.
    nominal : ndarray
        ``x0``, the nominal value of each parameter (finite, non-zero) [SI].
    bounds : ndarray, shape (D, 2)
        ``(low, high)`` of each parameter, containing ``x0`` [SI].
    rel_step : float
        ``h`` in (0, 1): the OAT step, and the default bounds ``x0 (1 +- h)``.
    """

    names: tuple[str, ...]
    nominal: np.ndarray
    bounds: np.ndarray
    rel_step: float

    def __post_init__(self) -> None:
        for name in ("nominal", "bounds"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def around(cls, x0: Mapping[str, float], rel_step: float,
               bounds: Mapping[str, tuple[float, float]] | None = None) -> Problem:
        """Bounds ``x0 (1 +- rel_step)``, replaced by ``bounds`` where given (checked)."""
        out = {p: tuple(sorted((v * (1 - rel_step), v * (1 + rel_step))))
               for p, v in x0.items()}
        for p, b in (bounds or {}).items():
            out[p] = _checked_bounds(p, b, x0)
        names = tuple(x0)
        return cls(names=names, nominal=np.array([x0[p] for p in names], float),
                   bounds=np.array([out[p] for p in names], float).reshape(len(names), 2),
                   rel_step=float(rel_step))

    @property
    def width(self) -> np.ndarray:
        """``x_hi - x_lo`` of each parameter [SI]."""
        return self.bounds[:, 1] - self.bounds[:, 0]

    def salib(self) -> dict[str, Any]:
        """The problem as SALib's dictionary (``num_vars``, ``names``, ``bounds``)."""
        return {"num_vars": len(self.names), "names": list(self.names),
                "bounds": [[float(lo), float(hi)] for lo, hi in self.bounds]}

    def rows(self, X: np.ndarray) -> list[dict[str, float]]:
        """The rows of ``X`` as ``name -> value`` dictionaries."""
        return [{p: float(v) for p, v in zip(self.names, row, strict=True)} for row in X]


def _checked_bounds(p: str, b: Any, x0: Mapping[str, float]) -> tuple[float, float]:
    if p not in x0:
        raise ParameterError(f"bounds name {p!r}, which is not among the parameters "
                             f"{', '.join(x0)}")
    try:
        lo, hi = (float(b[0]), float(b[1]))
    except (TypeError, ValueError, IndexError):
        raise ParameterError(f"bounds[{p!r}] = {b!r} must be a (low, high) pair") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"bounds[{p!r}] = ({lo:g}, {hi:g}) must be finite with "
                             "low < high")
    if not lo <= x0[p] <= hi:
        raise ParameterError(f"bounds[{p!r}] = ({lo:g}, {hi:g}) must contain the nominal "
                             f"value {x0[p]:g}")
    return lo, hi


class Method(ABC):
    """A sensitivity method: one ``sample`` / ``analyse`` pair and its description.

    Subclasses set :attr:`name`, :attr:`measure` (what ``S`` is, for tables) and
    :attr:`default_n`, and implement :meth:`sample` and :meth:`analyse`.
    """

    name: ClassVar[str]
    #: what the sensitivity ``S`` is, in words
    measure: ClassVar[str]
    #: default sample size (``None``: the method takes none)
    default_n: ClassVar[int | None] = None
    #: whether user bounds apply (OAT always steps ``x0 (1 +- h)``)
    uses_bounds: ClassVar[bool] = True
    #: Morris grid levels (``None`` for the other methods)
    num_levels: ClassVar[int | None] = None

    def check_n(self, n: Any) -> int | None:
        """The sample size to use: ``n``, or :attr:`default_n` for ``None`` (checked)."""
        if n is None:
            return self.default_n
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ParameterError(f"n = {n!r} must be a whole number")
        return int(n)

    @abstractmethod
    def title(self, n: int | None) -> str:
        """The method in a few words, for the heading of a table."""

    @abstractmethod
    def sample(self, problem: Problem, n: int | None, seed: int) -> np.ndarray:
        """Rows of parameter values to evaluate, shape ``(rows, D)`` [SI]."""

    @abstractmethod
    def analyse(self, problem: Problem, X: np.ndarray, Y: np.ndarray, y0: np.ndarray,
                seed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Elasticity-scale sensitivities ``S`` (objectives x parameters) and the raw
        estimates, from the samples ``X``, their objective values ``Y`` (rows x
        objectives, NaN where failed) and the nominal values ``y0``.

        Raises
        ------
        SolverError
            Too few complete samples to estimate anything.
        """


class OneAtATime(Method):
    r"""One at a time, central differences (the paper's procedure).

    Each parameter ``x`` is moved to ``x (1 +- h)`` with all others at the nominal
    design, and the elasticity of each objective ``F`` is

    .. math:: S = \frac{\partial F}{\partial x}\frac{x}{|F|}
              \approx \frac{F(x(1+h)) - F(x(1-h))}{2 h\,|F(x)|}  \quad [-]

    (one-sided, ``(F(x(1+h)) - F(x))/(h|F|)`` or its mirror, when one side cannot be
    evaluated).  ``S`` is exact for power laws ``F = c x^e y^g`` up to ``O(h^2)``
    terms, which vanish for ``e`` in {0, 1, 2}: ``F = a x^2 y`` gives ``2`` and ``1``.
    ``S`` keeps its sign (``S > 0``: ``F`` grows with ``x``).  Details: ``plus``,
    ``minus`` (objective values at ``x (1 +- h)``, NaN if failed).
    """

    name = "oat"
    measure = "signed elasticity (dF/F)/(dx/x)"
    uses_bounds = False

    def check_n(self, n: Any) -> None:
        return None  # OAT has no sample size

    def title(self, n: int | None) -> str:
        return "one at a time, central differences"

    def sample(self, problem: Problem, n: int | None, seed: int) -> np.ndarray:
        """Rows ``x0`` with parameter ``j`` at ``x0_j (1 + h)``, then ``(1 - h)``."""
        D = len(problem.names)
        X = np.tile(problem.nominal, (2 * D, 1))
        for j in range(D):
            X[2 * j, j] = problem.nominal[j] * (1 + problem.rel_step)
            X[2 * j + 1, j] = problem.nominal[j] * (1 - problem.rel_step)
        return X

    def analyse(self, problem, X, Y, y0, seed):
        h = problem.rel_step
        plus, minus = Y[0::2].T.copy(), Y[1::2].T.copy()
        ref = np.abs(y0)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            central = (plus - minus) / (2 * h * ref)
            fwd = (plus - y0[:, None]) / (h * ref)
            bwd = (y0[:, None] - minus) / (h * ref)
        S = np.where(np.isfinite(central), central, np.where(np.isfinite(fwd), fwd, bwd))
        return S, {"plus": plus, "minus": minus}


class Morris(Method):
    r"""Morris (1991) elementary effects on a 4-level grid over the bounds (SALib).

    ``n`` trajectories (>= 2, default 20); ``mu_star`` (mean absolute elementary
    effect, SALib ``analyze.morris``) is normalised to the elasticity it equals for a
    linear model,

    .. math:: S = \mu^* \frac{x_0}{|F_0| (x_{hi} - x_{lo})}  \quad [-]

    Details: ``mu``, ``mu_star``, ``sigma``, ``mu_star_conf`` (objective units per unit
    of normalised input range), ``mu_normalised`` (``mu`` on the scale of ``S``) and
    ``trajectories_used``.
    """

    name = "morris"
    measure = "normalised mu_star"
    default_n = DEFAULT_N["morris"]
    num_levels = MORRIS_LEVELS

    def check_n(self, n: Any) -> int:
        n = super().check_n(n)
        if n < 2:
            raise ParameterError(f"n = {n} Morris trajectories is outside the accepted "
                                 "range [2, inf)")
        return n

    def title(self, n: int | None) -> str:
        return f"Morris elementary effects, {n} trajectories"

    def sample(self, problem: Problem, n: int | None, seed: int) -> np.ndarray:
        from SALib.sample import morris as morris_sample

        return morris_sample.sample(problem.salib(), n, num_levels=MORRIS_LEVELS,
                                    seed=seed)

    def analyse(self, problem, X, Y, y0, seed):
        from SALib.analyze import morris as morris_analyze

        D = len(problem.names)
        keep = _complete_groups(Y, D + 1, 2, "Morris", "trajectories")
        salib, Xk = problem.salib(), X[keep]
        out = _per_objective(
            lambda y: morris_analyze.analyze(salib, Xk, y, num_levels=MORRIS_LEVELS,
                                             seed=seed),
            Y[keep], ("mu", "mu_star", "sigma", "mu_star_conf"), np.nan, D)
        scale = problem.nominal[None, :] / (np.abs(y0)[:, None] * problem.width[None, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            S = out["mu_star"] * scale
            out["mu_normalised"] = out["mu"] * scale
        out["trajectories_used"] = np.array([float(keep.sum() // (D + 1))])
        return S, out


class Sobol(Method):
    r"""Sobol' total indices, Saltelli (2010) estimators (SALib), no second order.

    ``n`` base samples (a power of two >= 4, default 256) of the Saltelli design; the
    total index ``ST`` (SALib ``analyze.sobol``) is turned into the equivalent
    elasticity of a model linear in ``x``:

    .. math:: S = \frac{\sqrt{S_T \operatorname{Var} F}}{|F_0|\,\sigma_x}, \qquad
              \sigma_x = \frac{x_{hi} - x_{lo}}{\sqrt{12}\,|x_0|}  \quad [-]

    with ``sigma_x`` the standard deviation of ``dx/x0`` for a uniform input and
    ``Var F`` estimated from the ``A`` and ``B`` rows.  A constant objective has every
    index 0.  Details: ``S1``, ``ST``, ``S1_conf``, ``ST_conf``, ``variance`` and
    ``base_samples_used``.
    """

    name = "sobol"
    measure = "equivalent elasticity of ST"
    default_n = DEFAULT_N["sobol"]

    def check_n(self, n: Any) -> int:
        n = super().check_n(n)
        if n < 4 or n & (n - 1):
            raise ParameterError(f"n = {n} Sobol' base samples must be a power of two >= 4 "
                                 "(e.g. 128, 256, 512): the Sobol' sequence is balanced "
                                 "only then")
        return n

    def title(self, n: int | None) -> str:
        return f"Sobol' total indices, N = {n}"

    def sample(self, problem: Problem, n: int | None, seed: int) -> np.ndarray:
        from SALib.sample import sobol as sobol_sample

        return sobol_sample.sample(problem.salib(), n, calc_second_order=False, seed=seed)

    def analyse(self, problem, X, Y, y0, seed):
        from SALib.analyze import sobol as sobol_analyze

        D = len(problem.names)
        step = D + 2
        keep = _complete_groups(Y, step, 4, "Sobol'", "base samples")
        Yk = Y[keep]
        salib = problem.salib()

        def indices(y: np.ndarray) -> dict | None:
            if np.ptp(y) <= 1e-14 * max(1.0, float(np.max(np.abs(y)))):
                return None  # constant output: every index 0 (SALib would divide by 0)
            return sobol_analyze.analyze(salib, y, calc_second_order=False, seed=seed)

        out = _per_objective(indices, Yk, ("S1", "ST", "S1_conf", "ST_conf"), 0.0, D)
        var = np.array([float(np.var(np.r_[y[0::step], y[step - 1::step]])) for y in Yk.T])
        sigma_rel = problem.width / (math.sqrt(12.0) * np.abs(problem.nominal))
        with np.errstate(divide="ignore", invalid="ignore"):
            S = np.sqrt(np.clip(out["ST"], 0.0, None) * var[:, None]) / (
                np.abs(y0)[:, None] * sigma_rel[None, :])
        out["variance"] = var[:, None]
        out["base_samples_used"] = np.array([float(keep.sum() // step)])
        return S, out


def _complete_groups(Y: np.ndarray, size: int, need: int, what: str,
                     unit: str) -> np.ndarray:
    """Row mask of the groups of ``size`` rows (trajectories, blocks) all evaluated."""
    n = len(Y) // size
    ok = np.all(np.isfinite(Y).reshape(n, size, Y.shape[1]), axis=(1, 2))
    if ok.sum() < need:
        raise SolverError(f"{what}: only {int(ok.sum())} of {n} {unit} could be evaluated")
    return np.repeat(ok, size)


def _per_objective(analyze: Callable[[np.ndarray], Mapping | None], Y: np.ndarray,
                   keys: tuple[str, ...], fill: float, D: int) -> dict[str, np.ndarray]:
    """SALib's analysis of each objective column; ``keys`` of its result stacked
    into ``(n_objectives, D)`` arrays (``fill`` where ``analyze`` returns ``None``)."""
    out = {k: np.full((Y.shape[1], D), fill) for k in keys}
    for i in range(Y.shape[1]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            si = analyze(np.ascontiguousarray(Y[:, i]))
        if si is None:
            continue
        for k in keys:
            out[k][i] = np.asarray(si[k], float)
    return out


#: the methods by name
METHOD_REGISTRY: dict[str, Method] = {m.name: m for m in (OneAtATime(), Morris(), Sobol())}
METHODS = tuple(METHOD_REGISTRY)


def get_method(name: str) -> Method:
    """The method registered under ``name``.

    Raises
    ------
    ParameterError
        ``name`` is not registered; the message lists the choices.
    """
    try:
        return METHOD_REGISTRY[name]
    except (KeyError, TypeError):
        raise ParameterError(f"method = {name!r} is not one of "
                             f"{', '.join(METHOD_REGISTRY)}") from None


__all__ = ["DEFAULT_N", "METHODS", "METHOD_REGISTRY", "MORRIS_LEVELS", "Method", "Morris",
           "OneAtATime", "Problem", "Sobol", "get_method"]
