"""Complex-RF: Box's complex method with randomisation and forgetting (Krus & Andersson).

A direct-search minimiser over ``n`` bounded parameters that keeps ``k`` points
(the "complex"), repeatedly reflecting the worst one through the centroid of the
others.  Written out here (no maintained Python package implements it) following
the project's design notes (``design/algorithms.md``):

1. ``k`` points uniformly at random inside the bounds (seeded); evaluate.
2. Forgetting constant, once: ``K_f = 1 - (alpha/2)**(gamma/k)``.
3. Each iteration, until converged or out of budget:

   * forgetting: add ``(f_max - f_min) K_f`` to every stored value, so that old,
     lucky values age and the complex keeps moving on noisy objectives;
   * worst point ``x_w``, centroid ``x_c`` of the others, relative spread
     ``d = max_j (max_p x_pj - min_p x_pj) / (ub_j - lb_j)``, and reflect::

         x_new = x_c + alpha (x_c - x_w) + beta (ub - lb) d (r - 0.5),  r ~ U(0, 1)^n

     clamped to the bounds;
   * while ``x_new`` is still the worst (its value not below the worst of the
     others), retract it halfway to a target sliding from the centroid to the
     best point, ``m = 0, 1, ...`` retractions already made::

         a = 1 - exp(-m / 5)
         x_new = (x_new + (1 - a) x_c + a x_best) / 2 + beta (1 - a) (ub - lb) d (r - 0.5)

     each retraction costs an evaluation.

Failed and infeasible evaluations (value ``>= infeasible``, by default the
evaluator's :data:`~flowdivider.optimize.evaluate.PENALTY`, which an objective that
raises, returns NaN or raises :class:`~flowdivider.optimize.evaluate.Infeasible`
gets) are handled as Box (1965) handles implicit-constraint violations: such a point is
never accepted (it is retracted towards the others), a complex point that failed
is the first to be replaced, and failed values are left out of the forgetting
spread (a penalty of 1e10 would otherwise age every point by ~1e8 per iteration
and let fresh failures replace old ones).  While no point of the complex is
feasible, candidates are drawn uniformly in the bounds.  The convergence tests
apply once every point is feasible.

Constants and their sources
---------------------------
``alpha = 1.3``
    Reflection coefficient; Box (1965), "A new method of constrained optimization
    and a comparison with other methods", Computer Journal 8:42-52.
``beta = 0.3``
    Randomisation factor; Krus & Andersson (2003), "Optimizing optimization for
    design optimization", ASME DETC2003/DAC-48803 (also Hopsan's default "rfak").
``gamma = 0.3``
    Forgetting factor, giving ``K_f = 1 - (alpha/2)**(gamma/k)``; same source.
``exp(-m / 5)``
    The retraction target slide; Hopsan's ``OptimizationWorkerComplexRF``
    (Linkoping University).  Hopsan keeps the randomisation constant while
    retracting; here it shrinks with ``(1 - a)`` as ``algorithms.md`` asks, so
    that the retracted point settles onto the best point.
``k = 2 n``
    Box's recommendation (at least ``n + 1``).
``xtol = 1e-4``
    Converged when ``d < xtol`` (spread relative to the bounds).
``ftol = 1e-9``
    Converged when the raw (un-aged) values of the complex spread less than
    ``ftol * max(1, |f_best|)``.

Parallel evaluation
-------------------
``ask()`` returns the ``k`` starting points at once, then ``batch`` candidates per
call: the reflection followed by the next ``batch - 1`` retractions, computed in
advance (a retraction depends on the previous candidate and on the complex, not
on its value).  ``tell()`` accepts the first candidate of the chain that is not
the worst.  Every candidate draws its random numbers from its own generator,
seeded by ``(seed, iteration, retraction)``, so the sequence of accepted points is
the same for every ``batch``; a larger batch only spends extra evaluations
(speculative retractions) to save wall time when retractions happen.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError
from flowdivider.optimize.checks import as_bounds, as_count, as_seed
from flowdivider.optimize.evaluate import PENALTY
from flowdivider.validate import in_range

ALPHA = 1.3
BETA = 0.3
GAMMA = 0.3
RETRACTION_SCALE = 5.0
XTOL = 1e-4
FTOL = 1e-9
MAX_RETRACTIONS = 40
_SPAWN_TAG = 0x43524600  # "CRF": keeps Complex-RF streams apart from other users of a seed


class ComplexRF:
    """Complex-RF minimiser with an ask/tell interface.

    Parameters
    ----------
    bounds : sequence of (low, high)
        Box constraints of the ``n`` parameters.
    seed : int
        Seed of every random draw (``numpy.random.SeedSequence`` entropy).
    k : int, optional
        Number of points in the complex, ``>= n + 1``; default ``2 n``.
    alpha, beta, gamma : float
        Reflection coefficient (> 1 typical, here > 0), randomisation factor (>= 0),
        forgetting factor (>= 0, 0 disables forgetting).  See the module docstring.
    xtol, ftol : float
        Convergence tolerances (>= 0; 0 disables the criterion).
    batch : int
        Candidates per ``ask()`` after the start: 1 is the classic sequential
        method; more adds speculative retractions for parallel workers.
    max_retractions : int
        Stop ("stalled") when a new point is still the worst after this many
        retractions.
    infeasible : float
        Values at or above it are failed evaluations (see the module docstring).

    Examples
    --------
    >>> from flowdivider.optimize.testfunctions import sphere
    >>> opt = ComplexRF([(-5, 5)] * 2, seed=1)
    >>> while not opt.done and opt.evaluations < 300:
    ...     X = opt.ask()
    ...     opt.tell(X, [sphere(x) for x in X])
    >>> bool(opt.best_f < 1e-4)
    True
    """

    name = "complex"

    def __init__(
        self,
        bounds: Any,
        *,
        seed: int = 1,
        k: int | None = None,
        alpha: float = ALPHA,
        beta: float = BETA,
        gamma: float = GAMMA,
        xtol: float = XTOL,
        ftol: float = FTOL,
        batch: int = 1,
        max_retractions: int = MAX_RETRACTIONS,
        infeasible: float = PENALTY,
    ) -> None:
        self.lb, self.ub = as_bounds(bounds)
        self.n = n = self.lb.size
        self.seed = as_seed(seed)
        self.k = as_count("k", 2 * n if k is None else k, low=n + 1)
        self.alpha = in_range("alpha", alpha, 0.0, math.inf, low_open=True)
        self.beta = in_range("beta", beta, 0.0)
        self.gamma = in_range("gamma", gamma, 0.0)
        self.xtol = in_range("xtol", xtol, 0.0)
        self.ftol = in_range("ftol", ftol, 0.0)
        self.batch = as_count("batch", batch)
        self.max_retractions = as_count("max_retractions", max_retractions)
        self.infeasible = in_range("infeasible", infeasible)
        #: forgetting constant K_f = 1 - (alpha/2)^(gamma/k)
        self.kf = 1.0 - (self.alpha / 2.0) ** (self.gamma / self.k)
        self.width = self.ub - self.lb

        self.points: np.ndarray | None = None  # (k, n)
        self.raw: np.ndarray | None = None  # values as evaluated
        self.aged: np.ndarray | None = None  # values with forgetting added
        self.iteration = 0
        self.retractions = 0  # retractions made so far (each cost an evaluation)
        self.evaluations = 0  # values told
        self.status = "running"
        self.message = ""
        self._pending: np.ndarray | None = None
        # state of the current iteration
        self._worst = -1
        self._centroid: np.ndarray | None = None
        self._spread = 0.0
        self._next_m = 0  # next chain member: 0 reflection, j >= 1 j-th retraction
        self._last: np.ndarray | None = None  # last chain candidate asked

    def describe(self) -> str:
        """The settings, as text (for run configurations)."""
        return (f"seed={self.seed}, k={self.k}, alpha={self.alpha!r}, beta={self.beta!r}, "
                f"gamma={self.gamma!r}, xtol={self.xtol!r}, ftol={self.ftol!r}, "
                f"batch={self.batch}, max_retractions={self.max_retractions}, "
                f"infeasible={self.infeasible!r}")

    # ------------------------------------------------------------------ protocol
    @property
    def done(self) -> bool:
        """True once converged or stalled."""
        return self.status != "running"

    @property
    def best_x(self) -> np.ndarray | None:
        """Point of the complex with the lowest evaluated (raw) value."""
        if self.raw is None:
            return None
        return self.points[int(np.argmin(self.raw))].copy()

    @property
    def best_f(self) -> float:
        """Lowest raw value in the complex (``inf`` before the first tell)."""
        return math.inf if self.raw is None else float(np.min(self.raw))

    def ask(self) -> np.ndarray:
        """Candidates to evaluate next, shape ``(m, n)`` (empty when done).

        Asking again before ``tell`` returns the same candidates.
        """
        if self.done:
            return np.empty((0, self.n))
        if self._pending is None:
            if self.points is None:
                self._pending = self.lb + self.width * self._rng(0).random((self.k, self.n))
            else:
                if self._next_m == 0:
                    self._start_iteration()
                self._pending = self._chain(self._next_m, self.batch)
        return self._pending.copy()

    def tell(self, X: Any, F: Any) -> None:
        """Give the values ``F`` of the candidates ``X`` returned by the last ``ask``."""
        X = np.asarray(X, dtype=float)
        F = np.asarray(F, dtype=float).reshape(-1)
        if (
            self._pending is None
            or X.shape != self._pending.shape
            or not np.array_equal(X, self._pending)
        ):
            raise ParameterError("X passed to tell() must be the batch returned by ask()")
        if F.size != len(X):
            raise ParameterError(f"F has {F.size} values for {len(X)} candidates")
        bad = np.flatnonzero(~np.isfinite(F))
        if bad.size:
            raise ParameterError(
                f"F[{bad[0]}] = {F[bad[0]]} must be finite (penalise failed evaluations)"
            )
        self._pending = None
        self.evaluations += len(F)
        if self.points is None:
            self.points, self.raw, self.aged = X.copy(), F.copy(), F.copy()
            self._check_convergence()
            return
        others = np.delete(self._ranking(), self._worst)
        threshold = float(np.max(others))
        for x, f in zip(X, F, strict=True):
            if f < threshold and f < self.infeasible:
                self._accept(x, f)
                return
            self._next_m += 1
            if self._next_m > self.max_retractions:
                self.retractions += self.max_retractions
                self.status = "stalled"
                self.message = (
                    f"the new point was still the worst after {self.max_retractions} retractions"
                )
                return

    # ------------------------------------------------------------------ internals
    def _rng(self, *key: int) -> np.random.Generator:
        # the seed is the entropy and the draw's identity the spawn key: streams are
        # independent of each other and of ``default_rng(seed)`` (used by pymoo;
        # ``default_rng([seed, 0])`` would equal it, trailing zeros do not count)
        ss = np.random.SeedSequence(self.seed, spawn_key=(_SPAWN_TAG, *key))
        return np.random.Generator(np.random.PCG64(ss))

    def _feasible(self) -> np.ndarray:
        assert self.raw is not None
        return self.raw < self.infeasible

    def _ranking(self) -> np.ndarray:
        """Aged values, with failed points ranked worst (``inf``)."""
        assert self.aged is not None
        return np.where(self._feasible(), self.aged, math.inf)

    def _start_iteration(self) -> None:
        assert self.aged is not None and self.points is not None
        ok = self._feasible()
        spread = float(np.ptp(self.aged[ok])) if ok.sum() >= 2 else 0.0
        self.aged = self.aged + spread * self.kf  # forgetting
        self._worst = int(np.argmax(self._ranking()))
        self._centroid = np.delete(self.points, self._worst, axis=0).mean(axis=0)
        self._spread = _relative_spread(self.points, self.width)

    def _chain(self, start: int, count: int) -> np.ndarray:
        """Chain members ``start .. start+count-1`` (0 = reflection)."""
        assert self.points is not None and self.aged is not None
        xc = self._centroid
        best = self.points[int(np.argmin(self._ranking()))]
        search = not self._feasible().any()
        members = []
        prev = self._last
        for m in range(start, min(start + count, self.max_retractions + 1)):
            r = self._rng(self.iteration + 1, m).random(self.n)
            noise = self.beta * self.width * self._spread * (r - 0.5)
            if search:  # nothing feasible yet: random search
                x = self.lb + self.width * r
            elif m == 0:
                x = xc + self.alpha * (xc - self.points[self._worst]) + noise
            else:
                a = 1.0 - math.exp(-(m - 1) / RETRACTION_SCALE)
                x = (prev + (1.0 - a) * xc + a * best) / 2.0 + (1.0 - a) * noise
            x = np.clip(x, self.lb, self.ub)
            members.append(x)
            prev = x
        self._last = prev
        return np.array(members).reshape(-1, self.n)

    def _accept(self, x: np.ndarray, f: float) -> None:
        assert self.points is not None and self.raw is not None and self.aged is not None
        w = self._worst
        self.points[w] = x
        self.raw[w] = f
        self.aged[w] = f
        self.retractions += self._next_m
        self.iteration += 1
        self._next_m = 0
        self._last = None
        self._check_convergence()

    def _check_convergence(self) -> None:
        assert self.points is not None and self.raw is not None
        if not self._feasible().all():
            return
        d = _relative_spread(self.points, self.width)
        fspread = float(np.max(self.raw) - np.min(self.raw))
        scale = max(1.0, abs(float(np.min(self.raw))))
        if d < self.xtol:
            self.status = "converged"
            self.message = f"parameter spread d = {d:.3g} < xtol = {self.xtol:g}"
        elif fspread <= self.ftol * scale:
            self.status = "converged"
            self.message = (
                f"objective spread {fspread:.3g} <= ftol * max(1, |f_best|) = "
                f"{self.ftol * scale:.3g}"
            )


def _relative_spread(points: np.ndarray, width: np.ndarray) -> float:
    """``d = max_j (max_p x_pj - min_p x_pj) / (ub_j - lb_j)`` [-]."""
    return float(np.max((points.max(axis=0) - points.min(axis=0)) / width))
