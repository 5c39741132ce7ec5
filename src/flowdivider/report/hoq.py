"""The House of Quality section of the reproduction report, and the sentences about
its sensitivity table.

The computed House of Quality (one parameter at a time, +-10 %) is shown as HTML
tables: the 0-4 scores beside the paper's Table 1, the signed sensitivities behind
them with each objective's nominal value and unit, and the agreement with Tables 1-2.
Which parameter each objective depends on most, and the direction of the trade-offs
the optimisation section discusses, are generated from the sensitivity table
(:func:`ranking_claims`, :func:`tradeoff_claims`), never written by hand.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from flowdivider.report.claims import Claim, claim, effect_word, join_words
from flowdivider.report.context import Context
from flowdivider.report.html import Cell, Report
from flowdivider.report.numbers import fmt, signed, with_unit

#: name of the sensitivity table (claims refer to it)
SENSITIVITY_TABLE = "hoq_sensitivities"
#: how the report names each objective, and its SI unit
OBJECTIVE_LABELS = {"steady_state_error": "%E_ss", "dynamic_error": "|E_CUDY|",
                    "pressure_loss": "pressure loss", "stability": "least damping ratio"}
OBJECTIVE_UNITS = {"steady_state_error": "%", "dynamic_error": "m^3",
                   "pressure_loss": "Pa", "stability": "-"}
#: |S| below which a parameter "hardly moves" an objective (1 % per 1 % is 1) [-]
NEGLIGIBLE = 0.01
#: how many parameters the ranking sentence names per objective
TOP = 3


def objective_value(name: str, value: float) -> str:
    """An objective's value with its unit (``%E_ss`` in %, volumes in m^3 and mL)."""
    unit = OBJECTIVE_UNITS.get(name, "-")
    return f"{fmt(value)} %" if unit == "%" else with_unit(value, unit)


def house_of_quality_section(ctx: Context) -> Any:
    """The computed House of Quality beside the paper's Table 1; returns the
    :class:`~flowdivider.studies.hoq.result.HouseOfQuality`."""
    from flowdivider.plots.hoq_plots import plot_hoq
    from flowdivider.studies.hoq.scoring import rule_description
    from flowdivider.studies.sensitivity import house_of_quality

    rep, cfg = ctx.rep, ctx.cfg
    rep.section("House of Quality beside the paper's Table 1", "hoq")
    hoq = house_of_quality(ctx.design, method="oat", backend=cfg.backend, workers=cfg.workers)
    step = hoq.settings.get("rel_step", 0.1)
    rep.figure(plot_hoq(hoq, ctx.figs / "hoq.png"),
               f"Computed House of Quality (one-at-a-time, +-{100 * step:g} %) beside the "
               "paper's Table 1.")
    rep.p(f"Each parameter moved by +-{100 * step:g} % around the Table 3 design, one at a "
          f"time ({hoq.n_evaluations} evaluations, {len(hoq.failures)} failed). Scores "
          f"by the {rule_description(hoq.rule, hoq.edges, hoq.floor)}. Each cell: "
          "computed / paper; shaded where the two differ by more than one.", "sim")
    _score_table(rep, hoq)
    sensitivity_table(rep, hoq)
    rep.p(rep.claim(*ranking_claims(hoq)), "sim")
    _agreement_table(rep, hoq)
    return hoq


def _score_table(rep: Report, hoq: Any) -> None:
    rows = []
    for i, o in enumerate(hoq.objectives):
        w = hoq.weights.get(o)
        cells: list[object] = [OBJECTIVE_LABELS.get(o, o), "-" if w is None else str(w)]
        for j, p in enumerate(hoq.parameters):
            ref = hoq.paper_table1[i][j]
            c = "?" if (o, p) in hoq.missing else str(int(hoq.scores[i, j]))
            off = ref is not None and c != "?" and abs(int(c) - ref) > 1
            cells.append(Cell(f"{c} / {'-' if ref is None else ref}", "off" if off else ""))
        rows.append(cells)
    rep.table(["objective", "weight (Table 1)", *hoq.parameters], rows, left_cols=1,
              classes=["", "paper"] + ["sim"] * len(hoq.parameters), name="hoq_scores",
              title="Scores 0-4: computed / paper Table 1 (D: a demand, not weighted)")


def sensitivity_table(rep: Report, hoq: Any) -> None:
    """The signed sensitivities with each objective's unit and Table 3 value, kept as
    :data:`SENSITIVITY_TABLE` (the table :func:`ranking_claims` and
    :func:`tradeoff_claims` refer to)."""
    rows = []
    for i, o in enumerate(hoq.objectives):
        s = [signed(v) if math.isfinite(v) else "?" for v in hoq.sensitivities[i]]
        rows.append([OBJECTIVE_LABELS.get(o, o), OBJECTIVE_UNITS.get(o, "-"),
                     objective_value(o, hoq.base_objectives.get(o, math.nan)), *s])
    rep.table(["objective", "unit", "Table 3 design", *hoq.parameters], rows, left_cols=2,
              classes=["", "", "sim"] + ["sim"] * len(hoq.parameters),
              name=SENSITIVITY_TABLE,
              title="Normalised sensitivities S = (dF/F)/(dx/x) [-]: + means raising the "
                    "parameter raises the objective")


def _agreement_table(rep: Report, hoq: Any) -> None:
    rows = []
    for label, ag in (("Table 1 (7 parameters)", hoq.agreement),
                      ("Table 2 (5 parameters)", hoq.agreement_table2)):
        if ag is None:
            continue
        per = ", ".join(f"{OBJECTIVE_LABELS.get(k, k)} {'-' if v is None else signed(v, 2)}"
                        for k, v in ag.per_objective.items())
        rows.append([label, str(ag.n_cells), "undefined" if ag.spearman is None
                     else signed(ag.spearman), fmt(ag.p_value, 2),
                     f"{100 * ag.within_one:.0f} %", f"{100 * ag.exact:.0f} %",
                     fmt(ag.mean_abs_difference), Cell(per, "wrap")])
    rep.table(["computed against", "cells", "Spearman rho", "p", "within +-1", "exact",
               "mean |difference|", "rho per objective"], rows, left_cols=1,
              classes=["", "sim", "sim", "sim", "sim", "sim", "sim", "sim l"],
              name="hoq_agreement", title="Agreement of the computed scores with the paper")


def _finite_row(hoq: Any, i: int) -> list[tuple[str, float]]:
    return [(p, float(v)) for p, v in zip(hoq.parameters, hoq.sensitivities[i], strict=True)
            if math.isfinite(v)]


def ranking_claims(hoq: Any, top: int = TOP) -> list[Claim]:
    """Per objective: the parameters it depends on most, in order, with the sign of
    each effect, as sentences recorded against the sensitivity table."""
    out = []
    for i, o in enumerate(hoq.objectives):
        row = _finite_row(hoq, i)
        if not row:
            continue
        ranked = sorted(row, key=lambda pv: -abs(pv[1]))[:top]
        ranked = [pv for pv in ranked if abs(pv[1]) >= NEGLIGIBLE] or ranked[:1]
        lab = OBJECTIVE_LABELS.get(o, o)
        (p0, s0), rest = ranked[0], ranked[1:]
        text = (f"{lab[0].upper()}{lab[1:]} depends most on {p0} (S = {signed(s0)}: "
                f"raising {p0} {effect_word(s0)} it)")
        if rest:
            text += ", then on " + join_words([f"{p} ({signed(s)})" for p, s in rest])
        out.append(claim(text + ".", SENSITIVITY_TABLE, "top_abs_in_row", row=i,
                         columns=[p for p, _ in ranked], among=[p for p, _ in row]))
        out += [claim("", SENSITIVITY_TABLE, "sign", row=i, column=p, sign=1 if s > 0 else -1)
                for p, s in ranked if s != 0]
    return out


def tradeoff_claims(hoq: Any, params: Sequence[str]) -> list[Claim]:
    """What raising each of ``params`` does to the three goal objectives at the Table 3
    design (the signs of the sensitivity table), one sentence per parameter; then which
    of them buy accuracy with pressure loss (lower both errors, raise the loss).

    Each sentence is recorded as the sign claims (``abs_below`` for a negligible
    effect) of the cells it reads, its text on the first."""
    goals = [o for o in ("steady_state_error", "dynamic_error", "pressure_loss")
             if o in hoq.objectives]
    out, buyers = [], []
    for p in params:
        if p not in hoq.parameters:
            continue
        j = hoq.parameters.index(p)
        words: dict[str, list[str]] = {"raises": [], "lowers": [], "hardly moves": []}
        cells, signs = [], {}
        for o in goals:
            i = hoq.objectives.index(o)
            s = float(hoq.sensitivities[i, j])
            if not math.isfinite(s):
                continue
            signs[o] = 0 if abs(s) < NEGLIGIBLE else (1 if s > 0 else -1)
            verb = "hardly moves" if signs[o] == 0 else effect_word(s)
            words[verb].append(f"{OBJECTIVE_LABELS[o]} ({signed(s)})")
            cells.append({"kind": "abs_below", "row": i, "column": p, "limit": NEGLIGIBLE}
                         if signs[o] == 0 else
                         {"kind": "sign", "row": i, "column": p, "sign": signs[o]})
        if not cells:
            continue
        text = f"Raising {p} " + join_words([f"{v} {join_words(w)}" for v, w in words.items()
                                              if w]) + "."
        for k, c in enumerate(cells):
            kind = c.pop("kind")
            out.append(claim(text if k == 0 else "", SENSITIVITY_TABLE, kind, **c))
        if (signs.get("steady_state_error") == -1 and signs.get("dynamic_error") == -1
                and signs.get("pressure_loss") == 1):
            buyers.append((p, hoq.objectives.index("pressure_loss")))
    if buyers:
        names = [p for p, _ in buyers]
        out.append(claim(f"Of these, {join_words(names)} buy{'s' if len(names) == 1 else ''}"
                         " accuracy with pressure loss: raising "
                         f"{'it' if len(names) == 1 else 'each'} lowers both errors and "
                         "raises the loss.", SENSITIVITY_TABLE, "sign", row=buyers[0][1],
                         column=buyers[0][0], sign=1))
    return out


__all__ = ["OBJECTIVE_LABELS", "OBJECTIVE_UNITS", "SENSITIVITY_TABLE",
           "house_of_quality_section", "objective_value", "ranking_claims", "sensitivity_table",
           "tradeoff_claims"]
