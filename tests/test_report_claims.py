"""Every statement the report makes about its own tables holds for the numbers printed
in those tables (issue 13, item 9).

The report generates its sentences about rankings, signs and trends from the numbers
and records each as a :class:`flowdivider.report.claims.Claim` naming the table it
reads.  This file checks claims with its own reader of the *displayed* cells (the first
number in a cell, as a reader sees it), independent of the code that wrote them:

* the checker is first shown to tell a true claim from a false one for every kind, on
  a hand-made table (else a clean result below would prove nothing);
* the sentence of issue 13 that contradicted the sensitivity table ("a larger PoPt
  buys accuracy") is refuted by the checker, and the generated trade-off sentence
  holds, on the very numbers of that report;
* every claim of the real sections (stability, House of Quality, a small optimisation,
  the rig tests and their disagreement) holds for the tables they print, and each
  printed claim appears in the page (the cylinders-in-step and tolerance sections:
  ``tests/test_report_sync_tolerance.py``); under ``-m slow`` the same for the whole
  ``reproduce --quick`` report, read from its ``reproduce.json``.
"""

from __future__ import annotations

import html
import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from flowdivider.report.claims import KINDS, Claim, claim
from flowdivider.report.html import Report

NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def num(cell: str) -> float:
    m = NUMBER.search(cell)
    return float(m.group(0)) if m else math.nan


def sgn(v: float) -> int:
    return (v > 0) - (v < 0)


class View:
    """The rows of the claim's tables, concatenated, as displayed: each row a mapping
    from column header to cell (tables of one claim may differ in other columns)."""

    def __init__(self, c: dict, tables: dict):
        self.rows = [dict(zip(tables[t]["header"], r, strict=True)) for t in c["tables"]
                     for r in tables[t]["rows"]]
        self.a = c["args"]
        self.sel = self.a.get("rows") or range(len(self.rows))

    def cell(self, row: int, column: str) -> str:
        return self.rows[row][column]

    def col(self, column: str | None = None) -> list[float]:
        return [num(self.cell(i, column or self.a["column"])) for i in self.sel]

    def v(self, key: str = "column", row: str = "row") -> float:
        return num(self.cell(self.a[row], self.a[key]))


def _strict(x: list[float], d: int, step: float = 0.0) -> bool:
    return all((b - a) * d > step * abs(a) for a, b in zip(x[:-1], x[1:], strict=True))


CHECKS = {
    "sign": lambda w: sgn(w.v()) == w.a["sign"],
    "abs_below": lambda w: abs(w.v()) < w.a["limit"],
    "all_sign": lambda w: all(sgn(x) == w.a["sign"] for x in w.col()),
    "count_sign": lambda w: sum(sgn(x) == w.a["sign"] for x in w.col()) == w.a["count"],
    "same_sign": lambda w: all(sgn(x) == sgn(y) for x, y in
                               zip(w.col(), w.col(w.a["other"]), strict=True)),
    "all_abs_below": lambda w: all(abs(x) < w.a["limit"] for x in w.col()),
    "all_abs_above": lambda w: all(abs(x) > w.a["limit"] for x in w.col()),
    "all_equal": lambda w: all(w.cell(i, w.a["column"]) == w.a["value"] for i in w.sel),
    "largest_abs_in_column": lambda w: max(
        w.sel, key=lambda i: abs(num(w.cell(i, w.a["column"])))) == w.a["row"],
    "top_abs_in_row": lambda w: sorted(
        w.a["among"], key=lambda c: -abs(num(w.cell(w.a["row"], c))))[:len(w.a["columns"])]
    == w.a["columns"],
    "monotonic": lambda w: _strict(w.col(), w.a["direction"]),
    "monotonic_cell": lambda w: _strict(
        [num(s) for s in w.cell(w.a["row"], w.a["column"]).split(" / ")], w.a["direction"],
        w.a["min_step"]),
    "greater": lambda w: w.v() > num(w.cell(w.a["other_row"], w.a["column"])),
    "agree": lambda w: max(w.col()) - min(w.col()) <= w.a["rel"] * max(min(w.col()),
                                                                        w.a["floor"]),
    "above": lambda w: w.v() > w.a["limit"],
    "at_edge": lambda w: w.v() <= w.a["tol"] or w.v() >= 100 - w.a["tol"],
}


def check(c: dict, tables: dict) -> bool:
    """Whether the property the claim names holds in the displayed tables."""
    return bool(CHECKS[c["kind"]](View(c, tables)))


def assert_claims_hold(claims: list[dict], tables: dict) -> None:
    wrong = [c for c in claims if check(c, tables) != c["holds"]]
    assert not wrong, "claims that contradict their table:\n" + "\n".join(
        f"  {c['kind']} {c['args']} holds={c['holds']}: {c['text']!r}" for c in wrong)


def as_dicts(rep: Report) -> tuple[list[dict], dict]:
    return ([c.to_dict() for c in rep.resolved_claims()],
            {k: t.to_dict() for k, t in rep.tables.items()})


# ---------------------------------------------------------------------------------------
# the checker tells a true claim from a false one, kind by kind (hand-made table)
# ---------------------------------------------------------------------------------------

HAND = {"t": {"title": "", "header": ["name", "a", "b", "pos", "seq", "txt"], "rows": [
    ["x", "+2.00", "-1.00 (-1 mm)", "0", "1 / 2 / 3", "+F edge"],
    ["y", "-3.00", "-0.00500", "50.0", "3 / 2.9", "+F edge"],
    ["z", "+0.500", "+4.00", "100", "1 / 1.04", "-F edge"]]}}

# (kind, args, truth on HAND): every kind once true and once false
CASES = [
    ("sign", dict(row=0, column="a", sign=1), True),
    ("sign", dict(row=1, column="a", sign=1), False),
    ("abs_below", dict(row=1, column="b", limit=0.01), True),
    ("abs_below", dict(row=0, column="b", limit=0.01), False),
    ("all_sign", dict(column="b", sign=-1, rows=[0, 1]), True),
    ("all_sign", dict(column="b", sign=-1), False),
    ("count_sign", dict(column="a", sign=1, count=2), True),
    ("count_sign", dict(column="a", sign=1, count=3), False),
    ("same_sign", dict(column="a", other="b", rows=[1, 2]), True),
    ("same_sign", dict(column="a", other="b"), False),
    ("all_abs_below", dict(column="b", limit=1.5, rows=[0, 1]), True),
    ("all_abs_below", dict(column="b", limit=1.5), False),
    ("all_abs_above", dict(column="a", limit=0.4), True),
    ("all_abs_above", dict(column="a", limit=0.5), False),
    ("all_equal", dict(column="txt", value="+F edge", rows=[0, 1]), True),
    ("all_equal", dict(column="txt", value="+F edge"), False),
    ("largest_abs_in_column", dict(column="a", row=1), True),
    ("largest_abs_in_column", dict(column="a", row=0), False),
    ("top_abs_in_row", dict(row=0, columns=["a", "b"], among=["a", "b"]), True),
    ("top_abs_in_row", dict(row=0, columns=["b", "a"], among=["a", "b"]), False),
    ("monotonic", dict(column="pos", direction=1), True),
    ("monotonic", dict(column="a", direction=1), False),
    ("monotonic_cell", dict(row=0, column="seq", direction=1, min_step=0.0), True),
    ("monotonic_cell", dict(row=2, column="seq", direction=1, min_step=0.05), False),
    ("greater", dict(row=0, other_row=2, column="a"), True),
    ("greater", dict(row=1, other_row=2, column="a"), False),
    ("agree", dict(column="b", rel=0.1, floor=0.01, rows=[1, 1]), True),
    ("agree", dict(column="b", rel=0.1, floor=0.01), False),
    ("above", dict(row=2, column="b", limit=1.0), True),
    ("above", dict(row=1, column="b", limit=1.0), False),
    ("at_edge", dict(row=2, column="pos", tol=0.1), True),
    ("at_edge", dict(row=1, column="pos", tol=0.1), False),
]


def test_the_checker_knows_every_kind_the_report_uses():
    assert set(CHECKS) == set(KINDS)
    assert {k for k, _, _ in CASES} == set(KINDS)


@pytest.mark.parametrize("kind, args, truth", CASES)
def test_the_checker_tells_true_from_false(kind, args, truth):
    c = claim("hand case", "t", kind, **args).to_dict()
    assert check(c, HAND) is truth


def test_an_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="kind"):
        Claim("x", ("t",), "bigger")


# ---------------------------------------------------------------------------------------
# issue 13's contradiction, on the numbers of that report
# ---------------------------------------------------------------------------------------

PARAMS = ("r", "b", "delta", "dPt", "PoPt", "Fo", "trim")
OBJECTIVES = ("steady_state_error", "dynamic_error", "pressure_loss", "stability")
# the sensitivity table of the report the user read (reproduce --quick, Table 3 design)
S_ISSUE13 = np.array([[-2.05, -0.00777, -0.0339, -1.54, 2.42, -0.0208, 0.000299],
                      [2.99, -1.08, -0.00179, -1.63, 6.17, 0.315, -6.35e-05],
                      [-0.00723, 0.0024, -2.91e-05, 1.02, 0.535, 0.00246, 3.18e-06],
                      [-2.95, 1.06, -0.0407, -0.0839, -0.0326, 0.00102, -2.53e-07]])


def fake_hoq(S=S_ISSUE13):
    return SimpleNamespace(objectives=OBJECTIVES, parameters=PARAMS,
                           sensitivities=np.asarray(S, float),
                           base_objectives={"steady_state_error": 0.0594,
                                            "dynamic_error": 9.44e-6,
                                            "pressure_loss": 7.34e6, "stability": 0.0412})


def sensitivity_report(hoq):
    from flowdivider.report.hoq import sensitivity_table

    rep = Report("sensitivities")
    sensitivity_table(rep, hoq)
    return rep


def test_the_old_tradeoff_sentence_contradicts_the_table():
    # "a larger fixed-orifice share PoPt and total drop dPt buy accuracy with pressure
    # loss" (the report before issue 13) asserts that raising PoPt lowers %E_ss; the
    # printed S = +2.42 says it raises it: the checker must refute the old sentence
    from flowdivider.report.hoq import SENSITIVITY_TABLE

    _, tables = as_dicts(sensitivity_report(fake_hoq()))
    old = claim("a larger PoPt buys accuracy", SENSITIVITY_TABLE, "sign", row=0,
                column="PoPt", sign=-1).to_dict()
    assert check(old, tables) is False


def test_the_generated_tradeoff_follows_the_signs():
    from flowdivider.report.hoq import tradeoff_claims

    rep = sensitivity_report(fake_hoq())
    text = rep.claim(*tradeoff_claims(fake_hoq(), ("r", "b", "dPt", "PoPt", "Fo")))
    claims, tables = as_dicts(rep)
    assert_claims_hold(claims, tables)
    # by hand from S_ISSUE13: PoPt raises all three; dPt lowers both errors (-1.54,
    # -1.63) and raises the loss (+1.02): the only one that trades accuracy for loss
    assert "Raising PoPt raises %E_ss (+2.42), |E_CUDY| (+6.17) and pressure loss" in text
    assert "Raising dPt raises pressure loss (+1.02) and lowers %E_ss (-1.54)" in text
    assert "Of these, dPt buys accuracy with pressure loss" in text
    # |S| < 0.01: b does not move %E_ss (-0.00777), so it is not said to lower it
    assert "hardly moves %E_ss (-0.00777)" in text


def test_the_tradeoff_sentence_turns_with_the_numbers():
    # flip PoPt's effect on both errors: now PoPt buys accuracy too, and the sentence
    # (not a hand edit) says so
    from flowdivider.report.hoq import tradeoff_claims

    S = S_ISSUE13.copy()
    S[0, 4], S[1, 4] = -2.42, -6.17
    rep = sensitivity_report(fake_hoq(S))
    text = rep.claim(*tradeoff_claims(fake_hoq(S), ("dPt", "PoPt")))
    assert "Of these, dPt and PoPt buy accuracy with pressure loss" in text
    assert_claims_hold(*as_dicts(rep))


def test_the_ranking_names_the_largest_effects_in_order():
    from flowdivider.report.hoq import ranking_claims

    rep = sensitivity_report(fake_hoq())
    text = rep.claim(*ranking_claims(fake_hoq()))
    assert_claims_hold(*as_dicts(rep))
    # by hand, row %E_ss: |S| 2.42 (PoPt) > 2.05 (r) > 1.54 (dPt)
    assert "%E_ss depends most on PoPt (S = +2.42: raising PoPt raises it), then on r " \
           "(-2.05) and dPt (-1.54)" in text
    # row pressure loss: only dPt and PoPt reach |S| >= 0.01
    assert "Pressure loss depends most on dPt (S = +1.02: raising dPt raises it), then on " \
           "PoPt (+0.535)." in text


# ---------------------------------------------------------------------------------------
# the real sections
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sections_report(tmp_path_factory):
    """Stability, House of Quality, a small optimisation (budget 8), the rig tests and
    the disagreement section, as reproduce runs them (about 3 s)."""
    from flowdivider.design import ValveDesign
    from flowdivider.report.calibration import disagreement_section
    from flowdivider.report.context import Context, ReproduceConfig
    from flowdivider.report.hoq import house_of_quality_section
    from flowdivider.report.model_sections import stability_section
    from flowdivider.report.optimisation import optimisation_section
    from flowdivider.report.rig import rig_section

    out = tmp_path_factory.mktemp("sections")
    rep = Report("sections")
    ctx = Context(rep=rep, design=ValveDesign.paper_optimum(),
                  cfg=ReproduceConfig(quick=True, workers=1, budget=8), out=out,
                  say=lambda _m: None)
    ctx.figs.mkdir(parents=True)
    stability_section(ctx)
    hoq = house_of_quality_section(ctx)
    opt = optimisation_section(ctx, hoq)
    rig = rig_section(ctx)
    disagreement_section(ctx, rig)
    return rep, rep.write(out / "report.html"), opt


def test_every_claim_of_the_sections_holds_for_its_table(sections_report):
    rep, _, _ = sections_report
    claims, tables = as_dicts(rep)
    kinds = {c["kind"] for c in claims}
    # the statements issue 13 asked for are among them: rankings, signs, trends,
    # the optimum against its bounds, the two optimisers against each other
    assert {"top_abs_in_row", "sign", "monotonic", "monotonic_cell", "count_sign",
            "same_sign", "largest_abs_in_column", "at_edge", "agree"} <= kinds
    assert_claims_hold(claims, tables)


def test_every_printed_claim_is_on_the_page(sections_report):
    rep, path, _ = sections_report
    page = html.unescape(path.read_text())
    texts = [c.text for c in rep.resolved_claims() if c.text]
    assert texts
    for t in texts:
        assert t in page, t


def test_the_convergence_verdict_matches_its_table(sections_report):
    # budget 8 per optimiser cannot converge; the JSON says why, the page says it too
    _, path, opt = sections_report
    conv = opt["convergence"]
    page = html.unescape(path.read_text())
    assert ("Not converged" in page) is (not conv["converged"])
    for b in conv["at_bounds"]:
        assert f"The optimum's {b[0]} sits on its {b[1]} bound" in page


def test_the_house_of_quality_is_html_tables(sections_report):
    # issue 13 item 1: it was an unstyled <pre> running past the page edge
    rep, path, _ = sections_report
    page = path.read_text()
    hoq = page[page.index('id="hoq"'):page.index('id="optimisation"')]
    assert "<pre>" not in hoq
    assert hoq.count('<div class="scroll"><table>') == 3
    assert rep.tables["hoq_scores"].header[2:] == ("r", "b", "delta", "dPt", "PoPt", "Fo",
                                                   "trim")


def test_goals_and_parameters_carry_units(sections_report):
    # issue 13 items 2-3: goals with units, parameters with a unit column (the design's
    # field metadata) and engineering units beside SI
    from flowdivider.design import ValveDesign

    rep, path, _ = sections_report
    goals = {r[0]: r[1] for r in rep.tables["goals"].rows}
    assert goals["%E_ss"] == "0.05 %"
    assert goals["|E_CUDY|"] == "5 mL (5e-06 m^3)"
    assert goals["pressure loss"] == "5 MPa (5e+06 Pa)"
    page = html.unescape(path.read_text())
    assert "%E_ss <= 0.05 %" in page and "{'steady_state_error'" not in page
    t = rep.tables["optimum"]
    info = ValveDesign.field_info()
    units = {r[0]: r[t.header.index("unit")] for r in t.rows}
    assert units == {n: info[n]["unit"] for n in ("r", "b", "dPt", "PoPt", "Fo")}
    table3 = {r[0]: r[t.header.index("Table 3 (paper)")] for r in t.rows}
    assert table3["r"] == "0.0133 m (13.3 mm)" and table3["dPt"] == "7.91e+06 Pa (7.91 MPa)"


# ---------------------------------------------------------------------------------------
# the whole report (-m slow)
# ---------------------------------------------------------------------------------------


@pytest.mark.slow  # a full quick reproduction, about 10 s
def test_every_claim_of_the_quick_report_holds(tmp_path):
    from flowdivider.report import ReproduceConfig, reproduce

    res = reproduce(tmp_path / "report", config=ReproduceConfig(quick=True), progress=None)
    saved = json.loads((tmp_path / "report" / "reproduce.json").read_text())
    assert saved["claims"] and saved["tables"]
    assert_claims_hold(saved["claims"], saved["tables"])
    page = html.unescape(res.report.read_text())
    for c in saved["claims"]:
        assert c["text"] in page, c["text"]  # "" (a table's own cell) is in every page
    # the sections beyond the paper (cylinders in step, tolerances) are checked too
    named = {t for c in saved["claims"] for t in c["tables"]}
    assert {"sync_dividers", "tolerance_metrics", "tolerance_yield",
            "tolerance_drivers"} <= named
