"""Computed House of Quality scores against the paper's (Table 1, Table 2).

:func:`compare_scores` measures the agreement of a computed 0-4 matrix with the
paper's over the cells both have: the Spearman rank correlation (the scores are
ordinal), the share of cells within one score and the share equal.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flowdivider.studies.paperdata import HOQ_PARAMETERS, TABLE1, TABLE2_PARAMETERS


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



def compare_table2(scores: Any, objectives: Sequence[str],
                   parameters: Sequence[str]) -> Agreement | None:
    """:func:`compare_scores` over the columns of Table 2's five parameters only."""
    cols = [j for j, p in enumerate(parameters) if p in TABLE2_PARAMETERS]
    return compare_scores(np.asarray(scores)[:, cols], objectives,
                          [parameters[j] for j in cols])


__all__ = ["Agreement", "compare_scores", "compare_table2", "paper_scores"]
