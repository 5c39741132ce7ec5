"""Two cylinders in step (the ``sync`` scenario) in the reproduction report.

The divider's purpose (paper Sec. 1) is to keep two actuators in step; the paper never
tests it.  Three cases run the same loads (:func:`flowdivider.scenarios.sync.sync_test`'s
defaults) through :func:`flowdivider.analysis.sync.compare_dividers`, which puts the
valve beside a conventional fixed-ratio divider, the valve with ``Effects.ideal()`` and
the perfect divider of Eq. 6 (:data:`~flowdivider.analysis.sync.DIVIDER_ROWS`):

* A: equal bores at 50:50;
* B: a smaller second bore (:data:`SMALL_BORE`) at 50:50, for contrast;
* C: the same bores with ``match_areas`` (the spool angle of Eq. 6 inverted at the
  piston area ratio).

Every sentence about the table (:data:`SYNC_TABLE`: the error ``e = y1 - y2`` at the
end of the record and its largest magnitude, per divider and case) is generated from
the displayed cells by :func:`sync_claims`, each with the claim it makes, so that it
stays true when the numbers change: which divider ends closer in step at 50:50 with
equal bores (the conventional one, on the defaults: docs/model.md Sec. 10.1), and
whether the valve's angle, which the conventional divider lacks, keeps cylinders of
unequal bore in step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from flowdivider.report.claims import Claim, claim
from flowdivider.report.context import Context
from flowdivider.report.html import Report, esc
from flowdivider.report.numbers import fmt, signed
from flowdivider.units import MM

#: name of the comparison table (claims refer to it)
SYNC_TABLE = "sync_dividers"
#: cylinder 2's bore in cases B and C [m] (cylinder 1 keeps the default 50 mm)
SMALL_BORE = 0.040
#: the cases: (key, sync_test options)
SYNC_CASES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("A", {}),
    ("B", {"bore2": SMALL_BORE}),
    ("C", {"bore2": SMALL_BORE, "match_areas": True}),
)
#: how the table names each divider (rows in :data:`~flowdivider.analysis.sync.DIVIDER_ROWS`
#: order)
DIVIDER_LABELS = {"variable": "this valve", "conventional": "conventional divider (Fig. 1)",
                  "ideal": "this valve, Effects.ideal()", "analytic": "perfect divider (Eq. 6)"}
#: a position error below this is a rounding of zero [m]
ZERO = 1e-9


@dataclass(frozen=True)
class SyncCase:
    """One case of the section: its letter and the divider comparison of its loads
    (:class:`~flowdivider.analysis.sync.SyncComparison`, or anything with ``rows`` of
    :class:`~flowdivider.analysis.sync.SyncMetrics` and a sync ``scenario``)."""

    key: str
    comparison: Any

    @property
    def scenario(self) -> Any:
        return self.comparison.scenario

    def label(self) -> str:
        """``50/40 mm bores, phi/phi0 = 0.291 (matched to the areas)``, from the scenario."""
        c = self.scenario.cylinders
        matched = " (matched to the piston areas, Eq. 6 inverted)" if c.match_areas else ""
        return (f"{c.bore1 / MM:g}/{c.bore2 / MM:g} mm bores, phi/phi0 = "
                f"{fmt(self.scenario.phi_frac)}{matched}")


def end_column(key: str) -> str:
    return f"{key}: e at end [mm]"


def max_column(key: str) -> str:
    return f"{key}: max |e| [mm]"


def _mm(v: float, sign: bool = False) -> str:
    """A position [m] in mm as displayed (3 figures; below :data:`ZERO`, ``0``)."""
    if abs(v) < ZERO:
        return "0"
    return signed(v / MM) if sign else fmt(v / MM)


def _rows() -> tuple[str, ...]:
    from flowdivider.analysis.sync import DIVIDER_ROWS

    return DIVIDER_ROWS


def sync_table(rep: Report, cases: Sequence[SyncCase]) -> dict[str, list[str]]:
    """The comparison table (:data:`SYNC_TABLE`): one row per divider, for each case the
    signed error at the end and the largest ``|e|``; returns column -> displayed cells."""
    header = ["divider"]
    for c in cases:
        header += [end_column(c.key), max_column(c.key)]
    rows = []
    for k in _rows():
        row = [DIVIDER_LABELS[k]]
        for c in cases:
            m = c.comparison.rows[k]
            row += [_mm(m.sync_error_end, sign=True), _mm(m.sync_error_max)]
        rows.append(row)
    rep.table(header, rows, classes=[""] + ["sim"] * (len(header) - 1), name=SYNC_TABLE,
              title="Position error e = y1 - y2 of the two cylinders (> 0: cylinder 1 "
                    "leads), the same loads on each divider; cases: "
                    + "; ".join(f"{c.key} {c.label()}" for c in cases))
    return {h: [r[j] for r in rows] for j, h in enumerate(header)}


def _floor2(x: float) -> float:
    """A two-figure number strictly below ``x > 0`` (155.3 -> 150, 150 -> 140, 0.0274 ->
    0.027); 0 for ``x <= 0``."""
    if not x > 0.0 or not math.isfinite(x):
        return 0.0
    q = 10.0 ** (math.floor(math.log10(x)) - 1)
    low = math.floor(x / q) * q
    return low - q if low >= x else low


#: a paragraph of the section: claims (printed as their text) and sentences that follow
#: from them
Paragraph = list[Claim | str]


def sync_claims(cases: Sequence[SyncCase], cells: dict[str, list[str]]) -> list[Paragraph]:
    """The section's paragraphs, generated from the displayed ``cells`` (column ->
    cells, :func:`sync_table`) of cases ``A`` (equal bores, 50:50) and, when given,
    ``B`` (unequal, 50:50) and ``C`` (unequal, matched angle).  Each numeric statement is
    a :class:`Claim`; the plain sentences explain a claim and are printed only when it
    holds."""
    ix = {k: i for i, k in enumerate(_rows())}
    V, C, I = ix["variable"], ix["conventional"], ix["ideal"]
    by = {c.key: c for c in cases}
    a_end = end_column("A")
    show = _Shown(cells)
    # A: equal bores at 50:50, this valve against a conventional divider
    conv_closer = show.mag(a_end, V) > show.mag(a_end, C)
    nums = f"|e| = {show.text(a_end, C)} mm against {show.text(a_end, V)} mm at the end"
    first: Paragraph = [claim(
        "With equal bores at 50:50 the conventional divider ends closer in step than this "
        f"valve ({nums})." if conv_closer else
        "With equal bores at 50:50 this valve ends at least as close in step as the "
        f"conventional divider ({nums}).",
        SYNC_TABLE, "largest_abs_in_column", holds=conv_closer, column=a_end, rows=[C, V],
        row=V)]
    if conv_closer:
        first.append("A conventional divider's spool ends feel the whole outlet pressure "
                     "difference P_a1 - P_a2, whereas the valve's bridges pass on half of it "
                     "(P_b1 - P_b2 = (P_a1 - P_a2)/2 at 50:50): the same flow force or "
                     "friction on the spool needs twice the pressure imbalance, and so a "
                     "larger flow error (docs/model.md Sec. 10.1).")
    ideal_closer = show.mag(a_end, I) < show.mag(a_end, V)
    first.append(claim(
        f"With every effect off (Effects.ideal()) the valve ends closer, at "
        f"{show.text(a_end, I)} mm." if ideal_closer else
        "Switching every effect off (Effects.ideal()) does not bring the valve closer in "
        f"step ({show.text(a_end, I)} mm).",
        SYNC_TABLE, "largest_abs_in_column", holds=ideal_closer, column=a_end, rows=[I, V],
        row=V))
    if ideal_closer:
        first.append("What remains is the spool's lag while a load changes (its end "
                     "chambers' oil passes the bridge grooves) and the oil's compressibility "
                     "in the lines, which a conventional divider has as well.")
    out = [first]
    if "B" in by and "C" in by:
        out += _unequal_paragraphs(by["B"], by["C"], show, V, C,
                                   "; with equal cylinders at 50:50 a conventional divider "
                                   "keeps them closer." if conv_closer else ".")
    return out


@dataclass(frozen=True)
class _Shown:
    """The displayed cells, read as a reader of the page reads them."""

    cells: dict[str, list[str]]

    def value(self, col: str, row: int) -> float:
        return float(self.cells[col][row])

    def mag(self, col: str, row: int) -> float:
        return abs(self.value(col, row))

    def text(self, col: str, row: int) -> str:
        """``|e|`` as displayed (the cell without its sign)."""
        return self.cells[col][row].lstrip("+-")


def _unequal_paragraphs(b: SyncCase, c: SyncCase, show: _Shown, V: int, C: int,
                        tail: str) -> list[Paragraph]:
    """Case B (unequal bores at 50:50): every divider far out of step, which cylinder
    leads; case C (the angle matched): the valve's error cut by its angle, the
    conventional divider's not; then, if all of C's claims hold, the conclusion (ending
    in ``tail``)."""
    b_end, c_end, c_max = end_column("B"), end_column("C"), max_column("C")
    every = list(range(len(show.cells[b_end])))
    vals = [show.value(b_end, i) for i in every]
    cyl = b.scenario.cylinders
    bores = f"{cyl.bore1 / MM:g} and {cyl.bore2 / MM:g} mm bores"
    least = _floor2(min(abs(x) for x in vals))
    para_b: Paragraph = [claim(
        f"With {bores} at 50:50 every divider, the perfect one included, ends more than "
        f"{least:g} mm out of step." if least > 0.0 else
        f"With {bores} at 50:50 some divider ends in step.",
        SYNC_TABLE, "all_abs_above", holds=least > 0.0, column=b_end, rows=every,
        limit=least)]
    signs = {(x > 0) - (x < 0) for x in vals}
    if len(signs) == 1 and 0 not in signs:
        s = next(iter(signs))
        leader, bore = (1, cyl.bore1) if s > 0 else (2, cyl.bore2)
        smaller = cyl.bore1 != cyl.bore2 and bore == min(cyl.bore1, cyl.bore2)
        para_b.append(claim(
            f"Cylinder {leader} ({bore / MM:g} mm) leads on every divider"
            + (": equal flows drive the smaller piston faster." if smaller else "."),
            SYNC_TABLE, "all_sign", column=b_end, rows=every, sign=s))
    phi = fmt(c.scenario.phi_frac)
    cut = show.mag(c_end, V) < show.mag(b_end, V)
    nums = (f"|e| at the end {show.text(b_end, V)} mm at 50:50, {show.text(c_end, V)} mm "
            "turned")
    worse_end = show.mag(c_end, C) > show.mag(c_end, V)
    worse_max = show.mag(c_max, C) > show.mag(c_max, V)
    para_c: Paragraph = [
        claim(f"Turned to phi/phi0 = {phi} (Eq. 6 inverted at the piston area ratio) the "
              f"valve brings them closer in step ({nums})." if cut else
              f"Turning the valve to phi/phi0 = {phi} (Eq. 6 inverted at the piston area "
              f"ratio) does not bring them closer in step ({nums}).",
              SYNC_TABLE, "top_abs_in_row", holds=cut, row=V, columns=[b_end],
              among=[c_end, b_end]),
        claim(f"On the same loads the conventional divider, whose ratio no angle changes, "
              f"ends {'farther apart' if worse_end else 'at least as close in step'} "
              f"({show.text(c_end, C)} mm against the valve's {show.text(c_end, V)} mm)",
              SYNC_TABLE, "largest_abs_in_column", holds=worse_end, column=c_end,
              rows=[V, C], row=C),
        claim(f"{'and' if worse_end == worse_max else 'but'} is "
              f"{'farther' if worse_max else 'no farther'} out of step over the stroke "
              f"(max |e| {show.text(c_max, C)} against {show.text(c_max, V)} mm).",
              SYNC_TABLE, "largest_abs_in_column", holds=worse_max, column=c_max,
              rows=[V, C], row=C)]
    if cut and worse_end and worse_max:
        para_c.append("So only the variable valve can keep cylinders of unequal bore in "
                      "step, by its angle" + tail)
    return [para_b, para_c]


def run_cases(ctx: Context) -> list[SyncCase]:
    """The :data:`SYNC_CASES` through :func:`~flowdivider.analysis.sync.compare_dividers`
    (Table 3 design, the run's backend)."""
    from flowdivider.analysis.sync import compare_dividers
    from flowdivider.scenarios.sync import sync_test

    return [SyncCase(k, compare_dividers(ctx.design, sync_test(**opts), ctx.cfg.backend))
            for k, opts in SYNC_CASES]


def write_sync(rep: Report, cases: Sequence[SyncCase]) -> list[Claim]:
    """The table and the generated paragraphs of ``cases`` (A, and B and C when given);
    returns the claims made."""
    made: list[Claim] = []
    for para in sync_claims(cases, sync_table(rep, cases)):
        made += [x for x in para if isinstance(x, Claim)]
        rep.claims_paragraph(para, "sim")
    return made


def sync_section(ctx: Context) -> dict[str, Any]:
    """The section: figures of cases A and C, the table, the sentences; returns the
    ``sync`` block of ``reproduce.json`` (case -> scenario and each divider's
    :class:`~flowdivider.analysis.sync.SyncMetrics`, SI)."""
    from flowdivider.plots.sync_plots import plot_sync

    rep = ctx.rep
    cases = run_cases(ctx)
    rep.section("Two cylinders in step (beyond the paper)", "sync")
    c0 = cases[0].scenario.cylinders
    rep.p("A flow divider exists to keep two actuators in step (paper Sec. 1); the paper "
          "does not test that. Here two load cylinders hang on its outlets (simulate "
          "--scenario sync; cylinders, loads and hoses are "
          f"<span class=\"assumed\">assumed</span>: {c0.bore1 / MM:g} mm bore, "
          f"{c0.rod / MM:g} mm rod, {c0.stroke:g} m stroke, {c0.mass:g} kg each; branch 1 "
          f"held at {c0.PL1_frac:g} PL_nom, branch 2 ramping {c0.PL2_frac:g} -> "
          f"{c0.PL2_frac_after:g} PL_nom). In step means equal travel whatever the bores: "
          "the error is e = y1 - y2. Each case runs the same loads on this valve, a "
          "conventional fixed-ratio divider (paper Fig. 1: the same orifices and spool, "
          "its ends fed from the outlets), the valve with every effect off and the "
          "perfect divider of Eq. 6 (incompressible, no spool).", raw=True)
    rep.raw("<ul>" + "".join(f"<li>Case {esc(c.key)}: {esc(c.scenario.description)}.</li>"
                             for c in cases) + "</ul>")
    for c in cases:
        if c.key in ("A", "C"):
            rep.figure(plot_sync(c.comparison, ctx.figs / f"sync_{c.key}.png",
                                 f"Case {c.key}: {c.label()}"),
                       f"Case {c.key}, {c.label()}: each divider's travels (top; y1 thick, "
                       "y2 thin) and their difference e = y1 - y2 (bottom); the dotted "
                       "lines mark branch 2's load ramp.")
    write_sync(rep, cases)
    return {c.key: {"label": c.label(), "description": c.scenario.description,
                    "phi_frac": c.scenario.phi_frac, "bore1": c.scenario.cylinders.bore1,
                    "bore2": c.scenario.cylinders.bore2,
                    "match_areas": c.scenario.cylinders.match_areas,
                    "t_end": c.scenario.t_end, "dividers": c.comparison.to_dict()}
            for c in cases}


__all__ = ["DIVIDER_LABELS", "SMALL_BORE", "SYNC_CASES", "SYNC_TABLE", "SyncCase",
           "sync_claims", "sync_section", "sync_table", "write_sync"]
