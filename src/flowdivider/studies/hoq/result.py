"""The result of a House of Quality study: :class:`HouseOfQuality` and its outputs."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.files import jsonable
from flowdivider.studies.hoq.compare import Agreement
from flowdivider.studies.hoq.methods import get_method
from flowdivider.studies.hoq.scoring import rule_description
from flowdivider.studies.paperdata import HOQ_WEIGHTS

#: the paper's symbols, for tables and figures
SYMBOLS = {"r": "r", "b": "b", "delta": "δ", "dPt": "ΔPt", "PoPt": "Po/Pt", "Fo": "Fo",
           "trim": "trim"}


@dataclass(frozen=True)
class Failure:
    """One evaluation that could not be made: the parameter values and why."""

    values: dict[str, float]
    message: str

    def to_dict(self) -> dict:
        return {"values": dict(self.values), "message": self.message}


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
            return jsonable(np.asarray(a, float))

        return {
            "method": self.method,
            "objectives": list(self.objectives),
            "parameters": list(self.parameters),
            "scores": jsonable(self.scores),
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
        m = get_method(self.method)
        what = m.title(self.settings.get("n"))
        span = (f"bounds x0 (1 +- {h:g}) unless given" if m.uses_bounds
                else f"steps x0 (1 +- {h:g})")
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
        lines += ["", f"normalised sensitivities S [-] ({m.measure}):"]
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


__all__ = ["Failure", "HouseOfQuality", "SYMBOLS"]
