r"""The House of Quality (paper Sec. 4, Tables 1-2), computed instead of judged.

The paper filled its parameter-versus-objective matrix "by systematically varying
each parameter and examining the result of the output of the simulation" and scored
each cell 0-4 (4: strong effect).  :func:`house_of_quality` does that with the
project's model, three ways:

``method="oat"`` (one at a time, the paper's procedure)
    Each parameter ``x`` is moved to ``x (1 +- h)`` (``h = rel_step``) with all others
    at the nominal design, and the normalised sensitivity (elasticity) of each
    objective ``F`` is the central difference

    .. math:: S = \frac{\partial F}{\partial x}\frac{x}{|F|}
              \approx \frac{F(x(1+h)) - F(x(1-h))}{2 h\,|F(x)|}  \quad [-]

    (one-sided, ``(F(x(1+h)) - F(x))/(h|F|)`` or its mirror, when one side cannot be
    evaluated).  ``S`` is exact for power laws ``F = c x^e y^g`` up to ``O(h^2)``
    terms, which vanish for ``e`` in {0, 1, 2}: ``F = a x^2 y`` gives ``2`` and ``1``.
    ``S`` keeps its sign (``S > 0``: ``F`` grows with ``x``).  ``1 + 2 D`` evaluations.
``method="morris"`` (Morris 1991 elementary effects, SALib)
    ``n`` trajectories (default 20) on a 4-level grid over the bounds; ``mu_star``
    (mean absolute elementary effect, SALib ``analyze.morris``) is normalised to the
    elasticity it equals for a linear model,
    ``S = mu_star x0 / (|F0| (x_hi - x_lo))``.  ``n (D + 1)`` evaluations.
``method="sobol"`` (Sobol' total indices, Saltelli 2010 estimators, SALib)
    ``n`` base samples (a power of two, default 256) of the Saltelli design without
    second-order terms; the total index ``ST`` (SALib ``analyze.sobol``) is turned
    into the equivalent elasticity of a model linear in ``x``:
    ``S = sqrt(ST Var F) / (|F0| sigma_x)`` with ``sigma_x = (x_hi - x_lo)/(sqrt(12) x0)``
    the standard deviation of ``dx/x0`` for a uniform input.  ``n (D + 2)`` evaluations.

Bounds default to ``x0 (1 +- h)``; the same ``h`` sets the OAT step, so the three
methods look at the same neighbourhood of the design and their ``S`` are on one scale
(exactly equal for a linear model).

The objectives
--------------
``steady_state_error`` (``%E_ss``, Eq. 8), ``dynamic_error`` (``|E_CUDY|``, Eq. 12) and
``pressure_loss`` (drop in the more loaded branch) from the standard test, as in
:func:`flowdivider.studies.objectives.evaluate_design`.  ``stability`` is a demand ("D" in
Table 1): more of it is worth nothing, so the meaningful quality is the *margin* to
instability.  It is measured by the least damping ratio of the linearisation,
``zeta_min = min_k (-Re lambda_k / |lambda_k|)`` [-], which is 0 on the stability
boundary, is dimensionless and says how oscillatory the worst mode is (the "signs of
instability" the paper looks for).  The spectral abscissa ``max Re lambda`` is not
used: it is set by the slowest real mode (a few 1/s for the Table 3 design), not by
the oscillatory spool mode that goes unstable.  Because ``zeta_min`` of a lightly
damped valve is small (0.043 for Table 3), its elasticities are large; the default
row-relative scoring makes that scale irrelevant.

Scoring (:func:`score_matrix`)
------------------------------
The 0-4 scores are ordinal strengths, and sensitivities of a physical model span
orders of magnitude (1e-6 to 10 here), so the bins are logarithmic: half a decade per
score.

``rule="relative"`` (default)
    Within each objective row, ``q = |S| / max_row |S|``; score 4 for
    ``q >= 10^-0.5``, 3 for ``q >= 10^-1``, 2 for ``q >= 10^-1.5``, 1 for
    ``q >= 10^-2``, else 0.  A House of Quality ranks the parameters *for each
    objective* (Andersson 2001; the paper uses it to decide which parameters to drop),
    the paper's Table 1 has a 4 in every row, and the row scaling puts OAT, Morris and
    Sobol, and objectives in different units, on one footing.  0 means "below 1 % of
    the strongest effect on this objective".
``rule="absolute"``
    The same half-decade ladder anchored at unit elasticity: 4 for ``|S| >= 1`` (the
    objective changes at least in proportion to the parameter), 3 for
    ``|S| >= 10^-0.5``, 2 for ``|S| >= 0.1``, 1 for ``|S| >= 10^-1.5``, else 0.

Under either rule ``|S| < floor`` (default ``1e-3``) scores 0: the fast and reference
integrators agree on the objectives to about 1e-4 relative, i.e. to ~1e-3 in ``S`` for
a 10 % step, so smaller values are not distinguishable from integration error.  A
row whose largest ``|S|`` is below the floor scores 0 everywhere.

Failures
--------
A variant refused by :class:`~flowdivider.design.ValveDesign` (e.g. ``h_g >= b``) or
whose evaluation fails is reported in ``HouseOfQuality.failures`` with its message;
it never stops the run.  OAT falls back to the one-sided difference; Morris drops the
trajectories and Sobol the base samples (blocks of ``D + 2`` rows) that contain a
failure.  A cell that cannot be estimated has ``S = NaN`` (``None`` in JSON), scores 0
and is listed in ``missing``.  Only a failing nominal design stops the run
(:class:`~flowdivider.errors.SolverError`).

References: Andersson, J. (2001), *Multiobjective optimization in engineering design*
(the paper's House of Quality); Morris, M. (1991), Technometrics 33(2):161-174;
Saltelli, A. et al. (2010), Comput. Phys. Commun. 181:259-270; SALib (Herman & Usher
2017, J. Open Source Softw. 2(9):97).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import math
import multiprocessing
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError, SolverError
from flowdivider.studies.objectives import OBJECTIVE_NAMES
from flowdivider.studies.paperdata import HOQ_PARAMETERS, HOQ_WEIGHTS, TABLE1, TABLE2_PARAMETERS

METHODS = ("oat", "morris", "sobol")
RULES = ("relative", "absolute")
BACKENDS = ("fast", "scipy")
#: lower edges for scores 4, 3, 2, 1 (half-decade bins): ratio to the row maximum
RELATIVE_EDGES = (10**-0.5, 10**-1.0, 10**-1.5, 10**-2.0)
#: lower edges for scores 4, 3, 2, 1 on |S| itself (unit elasticity scores 4)
ABSOLUTE_EDGES = (1.0, 10**-0.5, 10**-1.0, 10**-1.5)
#: |S| below this is integration noise and scores 0 [-]
NOISE_FLOOR = 1e-3
#: default sample sizes: Morris trajectories, Sobol' base samples
DEFAULT_N = {"morris": 20, "sobol": 256}
#: Morris grid levels (SALib's default; delta = levels / (2 (levels - 1)))
MORRIS_LEVELS = 4
#: the paper's symbols, for tables and figures
SYMBOLS = {"r": "r", "b": "b", "delta": "δ", "dPt": "ΔPt", "PoPt": "Po/Pt", "Fo": "Fo",
           "trim": "trim"}
_EDGE_TOL = 1e-9


# ----------------------------------------------------------------------- scoring
def score_matrix(sensitivities: Any, rule: str = "relative", *,
                 edges: Sequence[float] | None = None,
                 floor: float = NOISE_FLOOR) -> np.ndarray:
    """Bin normalised sensitivities to the House of Quality's 0-4 scores.

    Parameters
    ----------
    sensitivities : array_like, shape (n_objectives, n_parameters)
        Normalised sensitivities ``S`` [-] (signed or not: ``|S|`` is scored).
        NaN cells (not estimable) score 0.
    rule : {"relative", "absolute"}
        ``relative``: ``q = |S| / max_row |S|`` against :data:`RELATIVE_EDGES`;
        ``absolute``: ``|S|`` against :data:`ABSOLUTE_EDGES` (see the module text).
    edges : sequence of 4 floats, optional
        Lower edges of scores 4, 3, 2, 1 (decreasing, > 0), replacing the rule's.
    floor : float
        ``|S| < floor`` scores 0 [-].

    Returns
    -------
    ndarray of int, same shape: score = number of edges ``e`` with value ``>= e``.
    """
    if rule not in RULES:
        raise ParameterError(f"rule = {rule!r} is not one of {', '.join(RULES)}")
    e = np.asarray(edges if edges is not None
                   else (RELATIVE_EDGES if rule == "relative" else ABSOLUTE_EDGES), float)
    if e.shape != (4,) or not np.all(np.isfinite(e)) or np.any(e <= 0) \
            or np.any(np.diff(e) >= 0):
        raise ParameterError(f"edges = {list(e)} must be 4 strictly decreasing numbers > 0")
    if not (math.isfinite(floor) and floor >= 0):
        raise ParameterError(f"floor = {floor!r} must be a finite number >= 0")
    S = np.abs(np.asarray(sensitivities, dtype=float))
    if S.ndim != 2:
        raise ParameterError(f"sensitivities must be a 2-D matrix, got shape {S.shape}")
    known = np.isfinite(S)
    A = np.where(known, S, 0.0)
    if rule == "relative":
        top = A.max(axis=1, keepdims=True) if A.size else A
        with np.errstate(divide="ignore", invalid="ignore"):
            value = np.where(top > 0, A / np.where(top > 0, top, 1.0), 0.0)
    else:
        value = A
    scores = (value[..., None] >= e * (1 - _EDGE_TOL)).sum(axis=-1)
    scores[(A < floor) | ~known] = 0
    return scores.astype(int)


def rule_description(rule: str, edges: Sequence[float] | None = None,
                     floor: float = NOISE_FLOOR) -> str:
    """One line stating the binning rule (for tables and JSON)."""
    e = tuple(edges) if edges is not None else (
        RELATIVE_EDGES if rule == "relative" else ABSOLUTE_EDGES)
    what = "|S| / max|S| of the row" if rule == "relative" else "|S|"
    steps = ", ".join(f"{s} if >= {v:.3g}" for s, v in zip((4, 3, 2, 1), e, strict=True))
    return f"{rule}: score of {what}: {steps}, else 0; |S| < {floor:g} scores 0"


# ------------------------------------------------------------- evaluation functions
@dataclass(frozen=True)
class ValveFunction:
    """The valve's four objectives as a picklable ``values -> tuple`` (for the workers).

    ``values`` maps parameter names to SI values, applied to ``base`` with
    :meth:`ValveDesign.with_values` (so the design's validation applies: a refused
    variant raises :class:`ParameterError`).  Returns ``(%E_ss [%], |E_CUDY| [m^3],
    pressure loss [Pa], zeta_min [-])`` from
    :func:`flowdivider.studies.objectives.evaluate_design`; a failed evaluation raises
    :class:`SolverError` with its message.
    """

    base: ValveDesign = field(default_factory=ValveDesign)
    backend: str = "fast"

    def __call__(self, values: Mapping[str, float]) -> tuple[float, ...]:
        from flowdivider.studies.objectives import evaluate_design

        design = self.base.with_values(**values)
        ev = evaluate_design(design, backend=self.backend)
        if not ev.ok:
            raise SolverError(ev.message or "evaluation failed")
        return tuple(float(getattr(ev, n)) for n in OBJECTIVE_NAMES)


@dataclass(frozen=True)
class PowerLaw:
    r"""A stand-in objective with known elasticities: ``F_k = c_k prod_i x_i^{e_ki}``.

    The elasticity of ``F_k`` with respect to ``x_i`` is ``e_ki`` everywhere (for
    ``x_i > 0``), so OAT, Morris and Sobol can be checked against exact answers.

    Parameters
    ----------
    names : tuple of str
        Parameter names ``x_i``.
    exponents : tuple of tuples
        ``e_ki``, one row per objective.
    coefficients : tuple of float, optional
        ``c_k`` (default 1).
    """

    names: tuple[str, ...]
    exponents: tuple[tuple[float, ...], ...]
    coefficients: tuple[float, ...] | None = None

    def __call__(self, values: Mapping[str, float]) -> tuple[float, ...]:
        x = np.array([float(values[n]) for n in self.names])
        c = self.coefficients or (1.0,) * len(self.exponents)
        with np.errstate(invalid="ignore", divide="ignore"):  # NaN/inf are reported
                return tuple(float(ck * np.prod(x ** np.asarray(ek, float)))
                         for ck, ek in zip(c, self.exponents, strict=True))


# ----------------------------------------------------------------- parallel mapping
def _evaluate_one(func: Callable[[Mapping[str, float]], Any], values: dict[str, float],
                  n_obj: int) -> tuple[tuple[float, ...] | None, str]:
    """``func(values)`` -> (objective values, "") or (None, message); never raises."""
    try:
        raw = np.asarray(func(values), dtype=float).reshape(-1)
    except Exception as exc:  # noqa: BLE001 - a failed evaluation is a result
        return None, f"{type(exc).__name__}: {exc}"
    if raw.size != n_obj:
        return None, f"objective function returned {raw.size} values, expected {n_obj}"
    if not np.all(np.isfinite(raw)):
        return None, f"objective function returned non-finite values {raw.tolist()}"
    return tuple(float(v) for v in raw), ""


def _evaluate_chunk(func, rows: list[dict[str, float]], n_obj: int) -> list:
    return [_evaluate_one(func, r, n_obj) for r in rows]


class _Progress:
    def __init__(self, total: int, enabled: bool, interval: float = 5.0) -> None:
        self.total, self.enabled, self.interval = total, enabled, interval
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self.last = self.t0

    def add(self, results: list) -> None:
        self.done += len(results)
        self.failed += sum(1 for v, _ in results if v is None)
        now = time.monotonic()
        if self.enabled and (now - self.last >= self.interval or self.done == self.total):
            self.last = now
            print(f"sensitivity: {self.done}/{self.total} evaluations"
                  + (f", {self.failed} failed" if self.failed else "")
                  + f", elapsed {now - self.t0:.0f} s", file=sys.stderr, flush=True)


def evaluate_many(func: Callable[[Mapping[str, float]], Any],
                  rows: Sequence[Mapping[str, float]], n_obj: int, *,
                  workers: int | None = None, progress: bool = False) -> list:
    """Evaluate ``func`` at each row; ``[(values or None, message), ...]`` in row order.

    ``workers=1`` runs in this process; ``> 1`` on a local
    :class:`concurrent.futures.ProcessPoolExecutor` (forkserver start, so ``func``
    must be picklable); ``None`` uses ``os.cpu_count()`` processes.  A failing
    evaluation (exception, wrong length, non-finite value, dead worker) is returned as
    ``(None, message)``.
    """
    w = _check_workers(workers)
    rows = [dict(r) for r in rows]
    prog = _Progress(len(rows), progress)
    if w == 1 or len(rows) <= 1:
        out = []
        for r in rows:
            res = _evaluate_one(func, r, n_obj)
            out.append(res)
            prog.add([res])
        return out
    size = max(1, min(64, len(rows) // (4 * w)))
    chunks = [(i, rows[i:i + size]) for i in range(0, len(rows), size)]
    results: list = [None] * len(rows)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with cf.ProcessPoolExecutor(max_workers=min(w, len(chunks)), mp_context=ctx) as pool:
        futures = {pool.submit(_evaluate_chunk, func, c, n_obj): (i, c) for i, c in chunks}
        for fut in cf.as_completed(futures):
            i, c = futures[fut]
            try:
                part = fut.result()
            except Exception as exc:  # noqa: BLE001 - dead worker, unpicklable func
                part = [(None, f"{type(exc).__name__}: {exc}")] * len(c)
            results[i:i + len(c)] = part
            prog.add(part)
    return results


def _check_workers(workers: Any) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) \
            or workers < 1:
        raise ParameterError(f"workers = {workers!r} must be a whole number >= 1 (or None)")
    return int(workers)


# --------------------------------------------------------------------- the result
@dataclass(frozen=True)
class Failure:
    """One evaluation that could not be made: the parameter values and why."""

    values: dict[str, float]
    message: str

    def to_dict(self) -> dict:
        return {"values": dict(self.values), "message": self.message}


@dataclass(frozen=True)
class Agreement:
    """Computed scores against the paper's (Table 1) over the cells both have.

    ``spearman``: Spearman rank correlation over all cells (``scipy.stats.spearmanr``),
    ``None`` when undefined (a constant set of scores); ``p_value`` its two-sided p;
    ``within_one`` / ``exact``: fraction of cells with ``|computed - paper| <= 1`` / 0;
    ``per_objective``: the rank correlation of each row (``None`` if undefined).
    """

    n_cells: int
    spearman: float | None
    p_value: float | None
    within_one: float
    exact: float
    mean_abs_difference: float
    per_objective: dict[str, float | None]

    def to_dict(self) -> dict:
        return {"n_cells": self.n_cells, "spearman": self.spearman, "p_value": self.p_value,
                "within_one": self.within_one, "exact": self.exact,
                "mean_abs_difference": self.mean_abs_difference,
                "per_objective": dict(self.per_objective)}


def _spearman(a: Sequence[float], b: Sequence[float]) -> tuple[float | None, float | None]:
    from scipy.stats import spearmanr

    if len(a) < 2 or len(set(a)) < 2 or len(set(b)) < 2:
        return None, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = spearmanr(a, b)
    rho, p = float(res.statistic), float(res.pvalue)
    return (rho if math.isfinite(rho) else None), (p if math.isfinite(p) else None)


def paper_scores(objectives: Sequence[str], parameters: Sequence[str],
                 table: Mapping[str, Sequence[int]] = TABLE1,
                 table_parameters: Sequence[str] = HOQ_PARAMETERS,
                 ) -> tuple[tuple[int | None, ...], ...]:
    """The paper's scores for these rows and columns (``None`` where it has none)."""
    out = []
    for o in objectives:
        row = table.get(o)
        out.append(tuple(row[list(table_parameters).index(p)]
                         if row is not None and p in table_parameters else None
                         for p in parameters))
    return tuple(out)


def compare_scores(scores: Any, objectives: Sequence[str], parameters: Sequence[str],
                   table: Mapping[str, Sequence[int]] = TABLE1,
                   table_parameters: Sequence[str] = HOQ_PARAMETERS) -> Agreement | None:
    """:class:`Agreement` of a computed score matrix with the paper's (default Table 1).

    ``None`` when no cell is in both.
    """
    s = np.asarray(scores)
    ref = paper_scores(objectives, parameters, table, table_parameters)
    pairs = [(int(s[i, j]), ref[i][j]) for i in range(len(objectives))
             for j in range(len(parameters)) if ref[i][j] is not None]
    if not pairs:
        return None
    a = [p[0] for p in pairs]
    b = [p[1] for p in pairs]
    d = np.abs(np.array(a) - np.array(b))
    rho, p = _spearman(a, b)
    per = {}
    for i, o in enumerate(objectives):
        cells = [(int(s[i, j]), ref[i][j]) for j in range(len(parameters))
                 if ref[i][j] is not None]
        if cells:
            per[o] = _spearman([c[0] for c in cells], [c[1] for c in cells])[0]
    return Agreement(n_cells=len(pairs), spearman=rho, p_value=p,
                     within_one=float(np.mean(d <= 1)), exact=float(np.mean(d == 0)),
                     mean_abs_difference=float(np.mean(d)), per_objective=per)


def _label(o: str) -> str:
    return o.replace("_", " ")


def _weight(o: str) -> str:
    w = HOQ_WEIGHTS.get(o, "")
    return "D" if o in HOQ_WEIGHTS and w is None else str(w)


@dataclass(frozen=True, eq=False)
class HouseOfQuality:
    """A computed House of Quality (see the module text for every definition).

    Attributes
    ----------
    method : str
        ``"oat"``, ``"morris"`` or ``"sobol"``.
    objectives, parameters : tuple of str
        Row and column names.
    sensitivities : ndarray (n_objectives, n_parameters)
        Normalised sensitivities ``S`` [-]: signed elasticities (OAT), normalised
        ``mu_star`` (Morris) or the equivalent elasticity of ``ST`` (Sobol'); NaN where
        not estimable (listed in ``missing``).
    scores : ndarray of int
        0-4, by :func:`score_matrix` with ``rule``, ``edges`` and ``floor``.
    nominal : dict
        Parameter values of the nominal design [SI].
    bounds : dict
        ``name -> (low, high)`` explored (OAT: ``x0 (1 -+ h)``) [SI].
    base_objectives : dict
        Objective values at the nominal design.
    details : dict of ndarray
        The raw estimates: OAT ``plus``, ``minus`` (objective values, NaN if failed);
        Morris ``mu``, ``mu_star``, ``sigma``, ``mu_star_conf`` (objective units per
        unit of normalised input range) and ``mu_normalised``; Sobol' ``S1``, ``ST``,
        ``S1_conf``, ``ST_conf``, ``variance``.
    paper_table1 : tuple of tuples
        Table 1's score of each cell (``None`` where the paper has none).
    agreement : Agreement or None
        Against Table 1; ``agreement_table2`` against Table 2's five parameters.
    failures : tuple of Failure
        Evaluations that could not be made (design refused, solver failed).
    missing : tuple of (objective, parameter)
        Cells whose sensitivity could not be estimated.
    n_evaluations : int
        Objective evaluations run, nominal included.
    elapsed : float
        Wall time [s].
    settings : dict
        ``rel_step``, ``backend``, ``seed``, ``n``, ``workers``, ``num_levels``.
    """

    method: str
    objectives: tuple[str, ...]
    parameters: tuple[str, ...]
    sensitivities: np.ndarray
    scores: np.ndarray
    rule: str
    edges: tuple[float, ...]
    floor: float
    nominal: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    base_objectives: dict[str, float]
    details: dict[str, np.ndarray]
    paper_table1: tuple[tuple[int | None, ...], ...]
    agreement: Agreement | None
    agreement_table2: Agreement | None
    failures: tuple[Failure, ...]
    missing: tuple[tuple[str, str], ...]
    n_evaluations: int
    elapsed: float
    settings: dict[str, Any]

    @property
    def weights(self) -> dict[str, int | str | None]:
        """Table 1's objective weights; ``"D"`` for a demand (stability)."""
        return {o: ("D" if o in HOQ_WEIGHTS and HOQ_WEIGHTS[o] is None
                    else HOQ_WEIGHTS.get(o)) for o in self.objectives}

    def score(self, objective: str, parameter: str) -> int:
        return int(self.scores[self.objectives.index(objective),
                               self.parameters.index(parameter)])

    def sensitivity(self, objective: str, parameter: str) -> float:
        return float(self.sensitivities[self.objectives.index(objective),
                                        self.parameters.index(parameter)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: interface keys ``objectives``, ``parameters``, ``scores`` and more."""
        def mat(a: np.ndarray) -> list:
            return [[float(v) if math.isfinite(v) else None for v in row]
                    for row in np.asarray(a, float)]

        return {
            "method": self.method,
            "objectives": list(self.objectives),
            "parameters": list(self.parameters),
            "scores": [[int(v) for v in row] for row in self.scores],
            "sensitivities": mat(self.sensitivities),
            "paper_table1": [list(r) for r in self.paper_table1],
            "agreement": self.agreement.to_dict() if self.agreement else None,
            "agreement_table2": (self.agreement_table2.to_dict()
                                 if self.agreement_table2 else None),
            "weights": self.weights,
            "rule": {"name": self.rule, "edges": list(self.edges), "floor": self.floor,
                     "description": rule_description(self.rule, self.edges, self.floor)},
            "nominal": dict(self.nominal),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "base_objectives": dict(self.base_objectives),
            "details": {k: mat(np.atleast_2d(v)) for k, v in self.details.items()},
            "failures": [f.to_dict() for f in self.failures],
            "n_failed": len(self.failures),
            "missing": [list(m) for m in self.missing],
            "n_evaluations": self.n_evaluations,
            "elapsed": self.elapsed,
            "settings": dict(self.settings),
        }

    def to_csv(self, path: str | Path) -> Path:
        """One row per cell: ``objective, weight, parameter, sensitivity, score, paper_score``."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        with p.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["objective", "weight", "parameter", "sensitivity", "score",
                        "paper_score"])
            for i, o in enumerate(self.objectives):
                for j, par in enumerate(self.parameters):
                    s = float(self.sensitivities[i, j])
                    ref = self.paper_table1[i][j]
                    w.writerow([o, _weight(o), par, repr(s) if math.isfinite(s) else "",
                                int(self.scores[i, j]), "" if ref is None else ref])
        return p

    def to_text(self) -> str:
        """The matrix the paper's way (computed / Table 1), sensitivities, agreement."""
        from flowdivider.text import table

        h = self.settings.get("rel_step")
        what = {"oat": "one at a time, central differences",
                "morris": f"Morris elementary effects, {self.settings.get('n')} trajectories",
                "sobol": f"Sobol' total indices, N = {self.settings.get('n')}"}[self.method]
        span = (f"steps x0 (1 +- {h:g})" if self.method == "oat"
                else f"bounds x0 (1 +- {h:g}) unless given")
        lines = [f"House of Quality ({what}; {span}; backend "
                 f"{self.settings.get('backend')})",
                 "scores computed / paper Table 1; rule "
                 + rule_description(self.rule, self.edges, self.floor), ""]
        head = ("", "weight") + tuple(SYMBOLS.get(p, p) for p in self.parameters)
        rows = []
        for i, o in enumerate(self.objectives):
            cells = []
            for j in range(len(self.parameters)):
                ref = self.paper_table1[i][j]
                c = str(int(self.scores[i, j]))
                if (o, self.parameters[j]) in self.missing:
                    c = "?"
                cells.append(c + " / " + ("-" if ref is None else str(ref)))
            rows.append((_label(o), _weight(o), *cells))
        lines.append(table(rows, head))
        kind = {"oat": "signed elasticity (dF/F)/(dx/x)",
                "morris": "normalised mu_star", "sobol": "equivalent elasticity of ST"}
        lines += ["", f"normalised sensitivities S [-] ({kind[self.method]}):"]
        srows = []
        for i, o in enumerate(self.objectives):
            srows.append((_label(o), *(f"{v:+.3g}" if math.isfinite(v) else "?"
                                       for v in self.sensitivities[i])))
        lines.append(table(srows, ("",) + head[2:]))
        lines.append("nominal objectives: " + ", ".join(
            f"{k} = {v:.4g}" for k, v in self.base_objectives.items()))
        for name, ag in (("Table 1", self.agreement), ("Table 2", self.agreement_table2)):
            if ag is None:
                continue
            rho = "undefined" if ag.spearman is None else f"{ag.spearman:+.3f}"
            pv = "" if ag.p_value is None else f" (p = {ag.p_value:.2g})"
            per = ", ".join(f"{_label(k)} {'-' if v is None else format(v, '+.2f')}"
                            for k, v in ag.per_objective.items())
            lines.append(f"agreement with {name} over {ag.n_cells} cells: Spearman "
                         f"{rho}{pv}; within +-1: {ag.within_one:.0%}; exact: "
                         f"{ag.exact:.0%}; per objective: {per}")
        lines.append(f"{self.n_evaluations} evaluations, {len(self.failures)} failed, "
                     f"{self.elapsed:.1f} s")
        for f in self.failures[:10]:
            vals = ", ".join(f"{k} = {v:.4g}" for k, v in f.values.items())
            lines.append(f"  failed: {vals}: {f.message[:120]}")
        if len(self.failures) > 10:
            lines.append(f"  ... and {len(self.failures) - 10} more")
        return "\n".join(lines)


# ------------------------------------------------------------------- the analysis
def house_of_quality(
    design: ValveDesign | None = None,
    *,
    method: str = "oat",
    parameters: Sequence[str] = HOQ_PARAMETERS,
    rel_step: float = 0.1,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    backend: str = "fast",
    workers: int | None = None,
    seed: int = 1,
    n: int | None = None,
    rule: str = "relative",
    edges: Sequence[float] | None = None,
    floor: float = NOISE_FLOOR,
    func: Callable[[Mapping[str, float]], Sequence[float]] | None = None,
    nominal: Mapping[str, float] | None = None,
    objectives: Sequence[str] = OBJECTIVE_NAMES,
    progress: bool = False,
) -> HouseOfQuality:
    """The House of Quality of a design: sensitivities, 0-4 scores, Table 1 comparison.

    Parameters
    ----------
    design : ValveDesign, optional
        The nominal design (default: the paper's Table 3 design).
    method : {"oat", "morris", "sobol"}
        See the module text.
    parameters : sequence of str
        Design parameters varied (default the paper's seven, Table 1).
    rel_step : float
        ``h`` in (0, 1): the OAT step and the default bounds ``x0 (1 +- h)``.
    bounds : mapping, optional
        ``name -> (low, high)`` for Morris/Sobol' (SI), replacing the default; the
        nominal value must lie inside.
    backend : {"fast", "scipy"}
        Simulation backend of the valve model.
    workers : int, optional
        Processes (1: this process; None: ``os.cpu_count()``).
    seed : int
        Seed of the Morris/Sobol' samples and bootstrap (>= 0).
    n : int, optional
        Morris trajectories (>= 2, default 20) or Sobol' base samples (a power of two
        >= 4, default 256); not used by OAT.
    rule, edges, floor
        Scoring, see :func:`score_matrix`.
    func : callable, optional
        Replaces the valve model: ``func(values) -> sequence of len(objectives)
        floats`` with ``values`` a dict ``name -> value``; picklable when
        ``workers > 1``.  Then ``nominal`` (or ``design``) gives the nominal values.
    nominal : mapping, optional
        Nominal parameter values (default: taken from ``design``).
    objectives : sequence of str
        Names of the objective values (default the four valve objectives).
    progress : bool
        Throttled progress lines on stderr.

    Returns
    -------
    HouseOfQuality

    Raises
    ------
    ParameterError
        A bad option (method, step, names, bounds, n, seed, workers).
    SolverError
        The nominal design cannot be evaluated, or too few Morris trajectories /
        Sobol' blocks could be.
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise ParameterError(f"method = {method!r} is not one of {', '.join(METHODS)}")
    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not one of {', '.join(BACKENDS)}")
    if isinstance(rel_step, bool) or not isinstance(rel_step, (int, float, np.floating)) \
            or not (0.0 < float(rel_step) < 1.0):
        raise ParameterError(f"rel_step = {rel_step!r} is outside the accepted range (0, 1)")
    rel_step = float(rel_step)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r} must be a whole number >= 0")
    w = _check_workers(workers)
    score_matrix(np.zeros((1, 1)), rule, edges=edges, floor=floor)  # validate early
    parameters = tuple(parameters)
    objectives = tuple(objectives)
    if not parameters:
        raise ParameterError("parameters must name at least one design parameter")
    if len(set(parameters)) != len(parameters):
        raise ParameterError(f"parameters {list(parameters)} contain a repeated name")
    if not objectives:
        raise ParameterError("objectives must name at least one objective")

    if func is None:
        design = design if design is not None else ValveDesign()
        known = ValveDesign.names()
        for p in parameters:
            if p not in known:
                raise ParameterError(f"unknown design parameter {p!r}; known: "
                                     f"{', '.join(sorted(known))}")
        if len(objectives) != len(OBJECTIVE_NAMES):
            raise ParameterError(f"objectives must be {len(OBJECTIVE_NAMES)} names for the "
                                 f"valve model, got {len(objectives)}")
        func = ValveFunction(design, backend)
    if nominal is None:
        if design is None:
            raise ParameterError("a custom func needs nominal (name -> value) or a design")
        nominal = {p: float(getattr(design, p)) for p in parameters}
    x0 = {}
    for p in parameters:
        if p not in nominal:
            raise ParameterError(f"nominal has no value for parameter {p!r}")
        v = nominal[p]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) \
                or not math.isfinite(v) or v == 0:
            raise ParameterError(f"nominal {p} = {v!r} must be a finite non-zero number "
                                 "(the sensitivity is relative to it)")
        x0[p] = float(v)
    bnd = _bounds(x0, rel_step, bounds if method != "oat" else None)
    if method != "oat":
        n = _check_n(method, n)
    settings = {"rel_step": rel_step, "backend": backend, "seed": int(seed),
                "n": n if method != "oat" else None, "workers": w,
                "num_levels": MORRIS_LEVELS if method == "morris" else None}
    n_obj = len(objectives)

    def run(rows: list[dict[str, float]]) -> list:
        return evaluate_many(func, rows, n_obj, workers=w, progress=progress)

    if method == "oat":
        S, F0, details, fails, n_eval = _oat(run, x0, parameters, rel_step, n_obj)
    elif method == "morris":
        S, F0, details, fails, n_eval = _morris(run, x0, parameters, bnd, n_obj, n, seed)
    else:
        S, F0, details, fails, n_eval = _sobol(run, x0, parameters, bnd, n_obj, n, seed)

    S = np.asarray(S, float)
    scores = score_matrix(S, rule, edges=edges, floor=floor)
    e = tuple(float(v) for v in (edges if edges is not None else
                                 (RELATIVE_EDGES if rule == "relative" else ABSOLUTE_EDGES)))
    missing = tuple((objectives[i], parameters[j]) for i, j in zip(*np.where(~np.isfinite(S)),
                                                                     strict=True))
    for a in (S, scores, *details.values()):
        a.setflags(write=False)
    return HouseOfQuality(
        method=method, objectives=objectives, parameters=parameters, sensitivities=S,
        scores=scores, rule=rule, edges=e, floor=float(floor), nominal=x0,
        bounds={p: (float(lo), float(hi)) for p, (lo, hi) in bnd.items()},
        base_objectives={o: float(v) for o, v in zip(objectives, F0, strict=True)},
        details=details, paper_table1=paper_scores(objectives, parameters),
        agreement=compare_scores(scores, objectives, parameters),
        agreement_table2=compare_scores(
            scores[:, [j for j, p in enumerate(parameters) if p in TABLE2_PARAMETERS]],
            objectives, [p for p in parameters if p in TABLE2_PARAMETERS]),
        failures=tuple(fails), missing=missing, n_evaluations=n_eval,
        elapsed=time.perf_counter() - t0, settings=settings)


def _check_n(method: str, n: Any) -> int:
    if n is None:
        return DEFAULT_N[method]
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ParameterError(f"n = {n!r} must be a whole number")
    n = int(n)
    if method == "morris" and n < 2:
        raise ParameterError(f"n = {n} Morris trajectories is outside the accepted range "
                             "[2, inf)")
    if method == "sobol" and (n < 4 or n & (n - 1)):
        raise ParameterError(f"n = {n} Sobol' base samples must be a power of two >= 4 "
                             "(e.g. 128, 256, 512): the Sobol' sequence is balanced only "
                             "then")
    return n


def _bounds(x0: dict[str, float], h: float,
            given: Mapping[str, tuple[float, float]] | None) -> dict[str, tuple[float, float]]:
    out = {p: tuple(sorted((v * (1 - h), v * (1 + h)))) for p, v in x0.items()}
    for p, b in (given or {}).items():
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
        out[p] = (lo, hi)
    return out


def _nominal(run, x0: dict[str, float]) -> tuple[np.ndarray, list[Failure]]:
    (F0, msg), = run([dict(x0)])
    if F0 is None:
        raise SolverError(f"the nominal design cannot be evaluated: {msg}")
    F0 = np.asarray(F0, float)
    return F0, []


def _oat(run, x0, parameters, h, n_obj):
    F0, fails = _nominal(run, x0)
    rows = []
    for p in parameters:
        for s in (1 + h, 1 - h):
            rows.append({**x0, p: x0[p] * s})
    res = run(rows)
    plus = np.full((n_obj, len(parameters)), np.nan)
    minus = np.full_like(plus, np.nan)
    for k, (vals, msg) in enumerate(res):
        j, side = divmod(k, 2)
        if vals is None:
            fails.append(Failure(rows[k], msg))
        else:
            (plus if side == 0 else minus)[:, j] = vals
    ref = np.abs(F0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        central = (plus - minus) / (2 * h * ref)
        fwd = (plus - F0[:, None]) / (h * ref)
        bwd = (F0[:, None] - minus) / (h * ref)
    S = np.where(np.isfinite(central), central, np.where(np.isfinite(fwd), fwd, bwd))
    S[~np.isfinite(S)] = np.nan
    return S, F0, {"plus": plus, "minus": minus}, fails, 1 + len(rows)


def _problem(parameters, bnd) -> dict:
    return {"num_vars": len(parameters), "names": list(parameters),
            "bounds": [list(bnd[p]) for p in parameters]}


def _rows(X: np.ndarray, parameters) -> list[dict[str, float]]:
    return [{p: float(v) for p, v in zip(parameters, row, strict=True)} for row in X]


def _collect(res, rows, n_obj):
    Y = np.full((len(rows), n_obj), np.nan)
    fails = []
    for k, (vals, msg) in enumerate(res):
        if vals is None:
            fails.append(Failure(rows[k], msg))
        else:
            Y[k] = vals
    return Y, fails


def _morris(run, x0, parameters, bnd, n_obj, n, seed):
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    F0, fails = _nominal(run, x0)
    problem = _problem(parameters, bnd)
    D = len(parameters)
    X = morris_sample.sample(problem, n, num_levels=MORRIS_LEVELS, seed=seed)
    rows = _rows(X, parameters)
    Y, f2 = _collect(run(rows), rows, n_obj)
    fails += f2
    ok_traj = np.all(np.isfinite(Y).reshape(n, D + 1, n_obj), axis=(1, 2))
    if ok_traj.sum() < 2:
        raise SolverError(f"Morris: only {int(ok_traj.sum())} of {n} trajectories could be "
                          f"evaluated ({len(f2)} failed evaluations; first: "
                          f"{f2[0].message if f2 else '-'}); narrow the bounds")
    keep = np.repeat(ok_traj, D + 1)
    Xk, Yk = X[keep], Y[keep]
    width = np.array([bnd[p][1] - bnd[p][0] for p in parameters])
    xs = np.array([x0[p] for p in parameters])
    out = {k: np.full((n_obj, D), np.nan) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
    for i in range(n_obj):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            si = morris_analyze.analyze(problem, Xk, np.ascontiguousarray(Yk[:, i]),
                                        num_levels=MORRIS_LEVELS, seed=seed)
        for k in out:
            out[k][i] = np.asarray(si[k], float)
    scale = xs[None, :] / (np.abs(F0)[:, None] * width[None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        S = out["mu_star"] * scale
        out["mu_normalised"] = out["mu"] * scale
    S[~np.isfinite(S)] = np.nan
    out["trajectories_used"] = np.array([float(ok_traj.sum())])
    return S, F0, out, fails, 1 + len(rows)


def _sobol(run, x0, parameters, bnd, n_obj, n, seed):
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    F0, fails = _nominal(run, x0)
    problem = _problem(parameters, bnd)
    D = len(parameters)
    X = sobol_sample.sample(problem, n, calc_second_order=False, seed=seed)
    rows = _rows(X, parameters)
    Y, f2 = _collect(run(rows), rows, n_obj)
    fails += f2
    ok_block = np.all(np.isfinite(Y).reshape(n, D + 2, n_obj), axis=(1, 2))
    if ok_block.sum() < 4:
        raise SolverError(f"Sobol': only {int(ok_block.sum())} of {n} base samples could be "
                          f"evaluated ({len(f2)} failed evaluations; first: "
                          f"{f2[0].message if f2 else '-'}); narrow the bounds")
    Yk = Y[np.repeat(ok_block, D + 2)]
    out = {k: np.zeros((n_obj, D)) for k in ("S1", "ST", "S1_conf", "ST_conf")}
    var = np.zeros(n_obj)
    step = D + 2
    for i in range(n_obj):
        y = np.ascontiguousarray(Yk[:, i])
        ab = np.r_[y[0::step], y[step - 1::step]]
        var[i] = float(np.var(ab))
        if np.ptp(y) <= 1e-14 * max(1.0, float(np.max(np.abs(y)))):
            continue  # constant output: every index 0 (SALib would divide by std = 0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            si = sobol_analyze.analyze(problem, y, calc_second_order=False, seed=seed)
        for k in out:
            out[k][i] = np.asarray(si[k], float)
    width = np.array([bnd[p][1] - bnd[p][0] for p in parameters])
    xs = np.array([x0[p] for p in parameters])
    sigma_rel = width / (math.sqrt(12.0) * np.abs(xs))
    with np.errstate(divide="ignore", invalid="ignore"):
        S = np.sqrt(np.clip(out["ST"], 0.0, None) * var[:, None]) / (
            np.abs(F0)[:, None] * sigma_rel[None, :])
    S[~np.isfinite(S)] = np.nan
    out["variance"] = var[:, None]
    out["base_samples_used"] = np.array([float(ok_block.sum())])
    return S, F0, out, fails, 1 + len(rows)


__all__ = [
    "ABSOLUTE_EDGES",
    "Agreement",
    "Failure",
    "HouseOfQuality",
    "METHODS",
    "NOISE_FLOOR",
    "PowerLaw",
    "RELATIVE_EDGES",
    "RULES",
    "ValveFunction",
    "compare_scores",
    "evaluate_many",
    "house_of_quality",
    "paper_scores",
    "rule_description",
    "score_matrix",
]
