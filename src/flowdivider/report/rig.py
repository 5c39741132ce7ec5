"""The experiments of the paper's Sec. 5 in the reproduction report.

The rig tests (Figs. 9-10, Tables 4-5, Fig. 13) simulated with the documented defaults
and stick-slip (LuGre) friction; each row beside its friction dead band (the static
equilibria holding the breakaway force, :func:`flowdivider.studies.calibrate.
rig_dead_band`); ``E_CUDY`` in both sign conventions; the paper's trends.  Every
sentence about the tables' signs and trends is generated from their numbers and
recorded as a :class:`~flowdivider.report.claims.Claim`.  Which assumed parameter the
disagreement depends on, and the calibration, are in
:mod:`flowdivider.report.calibration`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from flowdivider.report.claims import claim, sign_of
from flowdivider.report.context import Context
from flowdivider.report.html import Report
from flowdivider.report.numbers import fmt, fmt_paper
from flowdivider.studies.paperdata import FIG9, FIG13, TABLE4, TABLE5, TRENDS, RigRow

#: assumed spool angle reached by "fully counter-clockwise" in Fig. 13 (not given)
FIG13_PHI_FRAC = 0.35
#: smallest relative rise of the flow ratio that counts as Fig. 13's change [-]
FIG13_MIN_CHANGE = 0.05
#: the two rig tables (claims refer to them by these names)
RIG_TABLES = ("rig_table4", "rig_table5")
#: columns of the rig tables
SIM_ESS, PAPER_ESS = "simulated %E_ss", "paper %E_ss"
E_MINUS, E_PLUS, E_FREE = "e at -F [%]", "e at +F [%]", "friction-free e [%]"
STOPS, PAPER_CU = "spool stops at", "paper E_CUDY [L]"
SIM_CU, GUO_CU = "sim. Eq. 12 as printed [L]", "sim. Guo order [L]"


@dataclass(frozen=True)
class RigOutcome:
    """Simulated rows of Tables 4 and 5 (``RowResult``), their dead bands (``RigBand``)
    and the trends reproduced."""

    table4: tuple
    table5: tuple
    trends: dict
    bands4: tuple = ()
    bands5: tuple = ()


def rig_section(ctx: Context) -> RigOutcome:
    """Fig. 9-10, Tables 4-5 and Fig. 13 simulated with the documented defaults."""
    from flowdivider.studies.calibrate import DEFAULTS, rig_dead_band, simulate_row

    rep, backend = ctx.rep, ctx.cfg.backend
    rep.section("The experiments of Section 5, simulated", "rig")
    rep.raw('<p class="note"><span class="assumed">Assumed for the rig</span> (the paper gives '
            f"none of these): plumbing volumes x{DEFAULTS['volume_factor']:g}, pilot-line "
            f"resistance {DEFAULTS['pilot_fraction']:g} R_g, LuGre friction with breakaway "
            "F = F_s + 2 F_seal = 4 + 2 x 2 = 8 N (lands and the two shaft glands), load "
            "settings 5 MPa before the step, counterbalance response 50 ms. Each run's "
            "record is extended until the response is steady (spool at rest, no drift of "
            "%E_ss); the record used and the verdict are listed.</p>")
    _fig9(ctx)
    t4 = tuple(simulate_row(r, backend=backend) for r in TABLE4)
    t5 = tuple(simulate_row(r, backend=backend) for r in TABLE5)
    b4 = tuple(rig_dead_band(r) for r in TABLE4)
    b5 = tuple(rig_dead_band(r) for r in TABLE5)
    rep.p("Friction holds the spool anywhere in a dead band of ratios. Its edges are the "
          "static equilibria with the friction force held at -F and +F (the breakaway "
          "level); the friction-free equilibrium lies inside. Errors in the band columns "
          "are signed, e = [(Q_L1 - Q_L1d) - (Q_L2 - Q_L2d)] / Q_s (positive: branch 1 "
          "gets too much); %E_ss (Eq. 8) is |e| at 50:50.")
    _rig_table(rep, RIG_TABLES[0], "Table 4: effect of the fixed-orifice drop (Q_s = "
               "4.99e-4 m^3/s, 29.9 L/min; dP_L = 1630 kPa)", "dP_fixed [kPa]", TABLE4,
               [r.dP_fixed for r in TABLE4], t4, b4)
    _rig_table(rep, RIG_TABLES[1], "Table 5: effect of the load pressure difference (Q_s = "
               "4.96e-4 m^3/s, 29.8 L/min; dP_fixed = 534 kPa)", "dP_L [kPa]", TABLE5,
               [r.dP_L for r in TABLE5], t5, b5)
    _band_text(rep, t4, t5, b4 + b5)
    _ecudy_reading(rep, t4 + t5)
    r13 = _fig13(ctx)
    trends = _trends(rep, t4, t5, r13)
    return RigOutcome(table4=t4, table5=t5, trends=trends, bands4=b4, bands5=b5)


def _fig9(ctx: Context) -> None:
    """The step test of Figs. 9-10 beside the numbers the paper's text quotes."""
    from flowdivider.plots.response import plot_response
    from flowdivider.scenarios.named import rig_test
    from flowdivider.simulation import simulate

    rep = ctx.rep
    fig9 = simulate(ctx.design, rig_test(dP_fixed=FIG9.dP_fixed, dP_L=FIG9.dP_L, Qs=FIG9.Qs),
                    backend=ctx.cfg.backend)
    rep.figure(plot_response(fig9, ctx.figs / "rig_fig9.png", "Rig step test (simulation)"),
               "The rig test of Figs. 9-10 simulated: Q_s = 4.99e-4 m^3/s, dP_fixed = "
               "427 kPa, branch-1 load bypassed at 0.5 s (dP_L = 1640 kPa).")
    m = fig9.metrics
    rep.p(f"Fig. 9 test: paper %E_ss = {fmt_paper(FIG9.ess_percent)} %, E_CUDY = "
          f"{fmt_paper(FIG9.ecudy_L)} L; simulated %E_ss = {fmt(m['ess_percent'])} % "
          f"({'steady' if m['steady'] else 'NOT STEADY'} after a "
          f"{fmt(fig9.t[-1])} s record), E_CUDY = {fmt(m['ecudy'] * 1e3)} L by Eq. 12 as "
          f"printed, {fmt(-m['ecudy'] * 1e3)} L in Guo's order.")


def _fig13(ctx: Context) -> list[float]:
    """Fig. 13: the spool centred and rotated; returns the two final flow ratios."""
    from flowdivider.plots.response import plot_load_flows
    from flowdivider.scenarios.named import rig_test
    from flowdivider.simulation import simulate

    f13 = [simulate(ctx.design, rig_test(dP_fixed=FIG13["dP_fixed"], dP_L=FIG13["dP_L"],
                                         Qs=FIG13["Qs"], phi_frac=f), backend=ctx.cfg.backend)
           for f in (0.5, FIG13_PHI_FRAC)]
    path = plot_load_flows(f13, ("centred", f"rotated (phi/phi0 = {FIG13_PHI_FRAC})"),
                           ctx.figs / "rig_fig13.png")
    ctx.rep.figure(path, "Rotating the spool changes the ratio (compare Fig. 13): Q_s = "
                         "4.96e-4 m^3/s, dP_fixed = 553 kPa, dP_L = 1649 kPa; the rotated "
                         f"angle {FIG13_PHI_FRAC} is assumed (the paper says 'fully "
                         "counter-clockwise').")
    return [res.final["flow_ratio"] for res in f13]


def _strict(vals: Sequence[float], direction: int, min_step: float = 0.0) -> bool:
    """Each value beyond the one before in ``direction`` by more than ``min_step``
    (relative)."""
    v = list(vals)
    return all((b - a) * direction > min_step * abs(a)
               for a, b in zip(v[:-1], v[1:], strict=True))


def trend_flags(t4: Sequence, t5: Sequence, r13: Sequence[float] | None = None) -> dict:
    """The paper's Sec. 5 trends, each checked against simulated rows (``RowResult``)."""
    out = {
        "ess_falls_with_dp_fixed": _strict([r.ess_percent for r in t4], -1),
        "ecudy_falls_with_dp_fixed": _strict([abs(r.ecudy) for r in t4], -1),
        "ess_grows_with_dp_l": _strict([r.ess_percent for r in t5], +1),
    }
    if r13 is not None:
        out["rotation_changes_ratio_as_eq6"] = _strict(r13, +1, FIG13_MIN_CHANGE)
    return out


def _seq(vals: Sequence[float], digits: int = 3) -> str:
    return " / ".join(fmt(v, digits) for v in vals)


def _trends(rep: Report, t4: Sequence, t5: Sequence, r13: Sequence[float]) -> dict:
    """The paper's Sec. 5 trends, each checked against the simulated rows, with numbers.

    Each row's "reproduced?" is a claim on its "simulated" cell (a ' / ' sequence), and
    the trend's wording a claim on its "paper" cell."""
    from flowdivider.steady import ideal_flow_ratio

    trends = trend_flags(t4, t5, r13)
    keys = ("ess_falls_with_dp_fixed", "ecudy_falls_with_dp_fixed", "ess_grows_with_dp_l",
            "rotation_changes_ratio_as_eq6")
    directions = (-1, -1, +1, sign_of(float(ideal_flow_ratio(FIG13_PHI_FRAC)) - 1.0))
    paper = ([fmt_paper(r.ess_percent) for r in TABLE4],
             [fmt_paper(abs(r.ecudy_L)) for r in TABLE4],
             [fmt_paper(r.ess_percent) for r in TABLE5], None)
    rows = [[TRENDS[0] + " (%E_ss)", _seq([r.ess_percent for r in t4])],
            [TRENDS[0] + " (|E_CUDY| [L])", _seq([abs(r.ecudy) * 1e3 for r in t4])],
            [TRENDS[1], _seq([r.ess_percent for r in t5])],
            [TRENDS[2] + f" (flow ratio centred / rotated; Eq. 6 at {FIG13_PHI_FRAC}: "
             f"{fmt(ideal_flow_ratio(FIG13_PHI_FRAC))})", _seq(r13)]]
    for i, (k, d, p) in enumerate(zip(keys, directions, paper, strict=True)):
        rows[i][1:1] = [" / ".join(p) if p else "-"]
        rows[i].append("yes" if trends[k] else "NO")
        step = FIG13_MIN_CHANGE if k.startswith("rotation") else 0.0
        # stated by the table itself (its "reproduced?" cell, its trend's wording)
        rep.claim(claim("", "trends", "monotonic_cell", holds=trends[k], row=i,
                        column="simulated (defaults)", direction=d, min_step=step))
        if p:
            rep.claim(claim("", "trends", "monotonic_cell", row=i, column="paper",
                            direction=d, min_step=0.0))
    rep.table(["trend the paper reports", "paper", "simulated (defaults)", "reproduced?"],
              rows, left_cols=1, classes=["", "paper", "sim", "sim"], name="trends",
              title="The trends of the paper's Sec. 5")
    return trends


def _rig_table(rep: Report, name: str, title: str, label: str, rows: Sequence[RigRow],
               conds: Sequence[float], sims: Sequence, bands: Sequence) -> None:
    """One of Tables 4-5: the paper's row beside the simulated one and its dead band."""
    rep.table([label, PAPER_ESS, SIM_ESS, "record [s]", "steady", E_MINUS, E_PLUS, E_FREE,
               STOPS, PAPER_CU, SIM_CU, GUO_CU],
              [[f"{c / 1e3:g}", fmt_paper(r.ess_percent), fmt(s.ess_percent), fmt(s.t_end),
                "yes" if s.steady else "NO", fmt(b.error_percent[0]),
                fmt(b.error_percent[2]), fmt(b.free_percent),
                f"{b.edge_of(s.error_percent)} edge", fmt_paper(r.ecudy_L),
                fmt(s.ecudy * 1e3), fmt(s.ecudy_guo * 1e3)]
               for c, r, s, b in zip(conds, rows, sims, bands, strict=True)],
              classes=["", "paper", "sim", "sim", "sim", "sim", "sim", "sim", "sim", "paper",
                       "sim", "sim"], name=name, title=title)


def _count_claim(column: str, sign: int, values: Sequence[float], what: str):
    """"<what> in every row" / "in k of n rows", as a count claim over both rig tables."""
    n, k = len(values), sum(sign_of(v) == sign for v in values)
    where = "in every row" if k == n else f"in {k} of {n} rows"
    return claim(f"{what} {where}", RIG_TABLES, "count_sign", column=column, sign=sign,
                 count=k), k == n


def _band_text(rep: Report, t4: Sequence, t5: Sequence, bands: Sequence) -> None:
    """What the dead band says about the simulated %E_ss (edge, signs, trends)."""
    sims = tuple(t4) + tuple(t5)
    edges = [b.edge_of(s.error_percent) for s, b in zip(sims, bands, strict=True)]
    gap = max(abs(s.error_percent - b.error_percent[2]) for s, b in zip(sims, bands,
                                                                       strict=True))
    paper = TABLE4 + TABLE5
    ratio = [s.ess_percent / r.ess_percent for s, r in zip(sims, paper, strict=True)]
    if all(e == "+F" for e in edges):
        where = rep.claim(claim(
            "In every row the slowly driven spool stops at the +F edge of its dead band: "
            f"the simulated error and the static solve holding +F differ by at most "
            f"{fmt(gap, 2)} points.", RIG_TABLES, "all_equal", column=STOPS, value="+F edge"))
    else:
        where = f"The spool stops at the edges {', '.join(edges)} (row by row)."
    plus, plus_all = _count_claim(E_PLUS, +1, [b.error_percent[2] for b in bands],
                                  "positive")
    free, free_all = _count_claim(E_FREE, -1, [b.free_percent for b in bands], "negative")
    falls4 = _strict([s.ess_percent for s in t4], -1)
    falls5 = _strict([s.ess_percent for s in t5], -1)
    rises5_paper = _strict([r.ess_percent for r in TABLE5], +1)
    c4 = claim("it falls with dP_fixed" if falls4 else "yet it does not fall steadily with "
               "dP_fixed", RIG_TABLES[0], "monotonic", holds=falls4, column=SIM_ESS,
               direction=-1)
    c5 = claim("it FALLS with dP_L" if falls5 else "it does not fall steadily with dP_L",
               RIG_TABLES[1], "monotonic", holds=falls5, column=SIM_ESS, direction=-1)
    c5p = claim("against the paper (whose %E_ss rises with dP_L)", RIG_TABLES[1], "monotonic",
                holds=rises5_paper, column=PAPER_ESS, direction=+1)
    why4 = (f"which is why {rep.claim(c4)} (the bridges' force per unit flow error grows "
            "with the drop, so both parts shrink)" if falls4 else rep.claim(c4))
    why5 = (f" and why, with the default 8 N, {rep.claim(c5)}, {rep.claim(c5p)}: the "
            "flow-force part grows with dP_L and cancels more of the friction part."
            if falls5 and rises5_paper else f"; {rep.claim(c5)}.")
    parts = (f"friction leaves branch 1 a positive error (the +F edge's e is "
             f"{rep.claim(plus)}), while the friction-free equilibrium leaves it short (e "
             f"{rep.claim(free)}; this is the flow forces' part: without flow forces it is "
             "within 0.01 points of Eq. 6)" if plus_all and free_all else
             f"the +F edge's e is {rep.claim(plus)} and the friction-free e "
             f"{rep.claim(free)}")
    rep.p(f"{where} After branch 1's load drops, the spool moves to throttle branch 1 and "
          "sticks as soon as the net force falls to the breakaway level, short of full "
          f"compensation: {parts}. %E_ss is the size of their sum, {why4}{why5} "
          f"Simulated / paper %E_ss per row: {_seq(ratio, 2)}.")


def _ecudy_reading(rep: Report, sims: Sequence) -> None:
    """E_CUDY: Eq. 12 as printed against Guo's order, and the reading defended."""
    paper = TABLE4 + TABLE5
    pos, pos_all = _count_claim(SIM_CU, +1, [s.ecudy for s in sims], "positive")
    neg, _ = _count_claim(PAPER_CU, -1, [r.ecudy_L for r in paper], "negative")
    same = all(sign_of(s.ecudy_guo) == sign_of(r.ecudy_L)
               for s, r in zip(sims, paper, strict=True))
    guo = claim("in that order the simulated values carry the paper's sign in every row"
                if same else "in that order too the simulated values do not carry the "
                "paper's sign in every row", RIG_TABLES, "same_sign", holds=same,
                column=GUO_CU, other=PAPER_CU)
    ratio = [abs(s.ecudy) / abs(r.ecudy) for s, r in zip(sims, paper, strict=True)]
    defence = ("We defend Guo's order as the one the tables were computed with: the "
               "printed Eqs. 10-12 put Q_L1 first, but the tables' signs are those of "
               "Q_L2 - Q_L1 for a drop of branch 1's load. " if same else "")
    rep.p("E_CUDY sign. Eq. 12 as printed integrates (Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss). In "
          "these tests branch 1's load pressure drops, which transiently sends more flow to "
          f"branch 1, so Eq. 12 as printed {'is' if pos_all else 'should be'} positive "
          f"(simulated: {rep.claim(pos)}), whereas the paper prints values that are "
          f"{rep.claim(neg)}, and -0.55 L for Fig. 9. Guo's Eq. 9, which the paper says it "
          f"modified, integrates Q_L2 - Q_L1: {rep.claim(guo)}. {defence}"
          "The package keeps Eq. 12 as printed as its `ecudy` (interface contract) and "
          "reports `ecudy_guo` = -ecudy beside it. Magnitudes: simulated / paper |E_CUDY| "
          f"per row {_seq(ratio, 2)}; the paper's values would need the full flow "
          "difference of a 30 L/min divider for most of a second, so their unit remains "
          "doubtful (docs/model.md Sec. 9, items 3, 4, 14).")


__all__ = ["FIG13_PHI_FRAC", "RIG_TABLES", "RigOutcome", "rig_section", "trend_flags"]
