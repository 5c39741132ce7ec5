"""Sections 6-8 of the reproduction report: the experiments of the paper's Sec. 5.

The rig tests (Figs. 9-10, Tables 4-5, Fig. 13) simulated with the documented defaults
and stick-slip (LuGre) friction; each row beside its friction dead band (the static
equilibria holding the breakaway force, :func:`flowdivider.studies.calibrate.
rig_dead_band`); ``E_CUDY`` in both sign conventions; which assumed parameter the
disagreement depends on; and the calibration of friction and pilot line against
Tables 4-5 with Table 5's middle row held out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flowdivider.report.context import Context
from flowdivider.report.html import Report, fmt
from flowdivider.studies.paperdata import FIG9, FIG13, TABLE4, TABLE5, TRENDS, RigRow

#: assumed spool angle reached by "fully counter-clockwise" in Fig. 13 (not given)
FIG13_PHI_FRAC = 0.35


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
    """6. Fig. 9-10, Tables 4-5 and Fig. 13 simulated with the documented defaults."""
    from flowdivider.studies.calibrate import DEFAULTS, rig_dead_band, simulate_row

    rep, backend = ctx.rep, ctx.cfg.backend
    rep.h2("6. The experiments of Section 5, simulated", "rig")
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
    _rig_table(rep, "Table 4: effect of the fixed-orifice drop (Q_s = 4.99e-4 m^3/s, "
               "dP_L = 1630 kPa)", "dP_fixed [kPa]", TABLE4, [r.dP_fixed for r in TABLE4],
               t4, b4)
    _rig_table(rep, "Table 5: effect of the load pressure difference (Q_s = 4.96e-4 m^3/s, "
               "dP_fixed = 534 kPa)", "dP_L [kPa]", TABLE5, [r.dP_L for r in TABLE5], t5, b5)
    _band_text(rep, t4 + t5, b4 + b5)
    _ecudy_reading(rep, t4 + t5)
    r13 = _fig13(ctx)
    trends = _trends(rep, t4, t5, r13)
    return RigOutcome(table4=t4, table5=t5, trends=trends, bands4=b4, bands5=b5)


def _fig9(ctx: Context) -> None:
    """The step test of Figs. 9-10 beside the numbers the paper's text quotes."""
    from flowdivider.plots.response import plot_response
    from flowdivider.scenarios.scenario import rig_test
    from flowdivider.simulation import simulate

    rep = ctx.rep
    fig9 = simulate(ctx.design, rig_test(dP_fixed=FIG9.dP_fixed, dP_L=FIG9.dP_L, Qs=FIG9.Qs),
                    backend=ctx.cfg.backend)
    rep.figure(plot_response(fig9, ctx.figs / "rig_fig9.png", "Rig step test (simulation)"),
               "The rig test of Figs. 9-10 simulated: Q_s = 4.99e-4 m^3/s, dP_fixed = "
               "427 kPa, branch-1 load bypassed at 0.5 s (dP_L = 1640 kPa).")
    m = fig9.metrics
    rep.p(f"Fig. 9 test: paper %E_ss = {FIG9.ess_percent} %, E_CUDY = {FIG9.ecudy_L} L; "
          f"simulated %E_ss = {fmt(m['ess_percent'])} % "
          f"({'steady' if m['steady'] else 'NOT STEADY'} after a "
          f"{fmt(fig9.t[-1])} s record), E_CUDY = {fmt(m['ecudy'] * 1e3)} L by Eq. 12 as "
          f"printed, {fmt(-m['ecudy'] * 1e3)} L in Guo's order.", raw=False)


def _fig13(ctx: Context) -> list[float]:
    """Fig. 13: the spool centred and rotated; returns the two final flow ratios."""
    from flowdivider.plots.response import plot_load_flows
    from flowdivider.scenarios.scenario import rig_test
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


def trend_flags(t4: Sequence, t5: Sequence, r13: Sequence[float] | None = None) -> dict:
    """The paper's Sec. 5 trends, each checked against simulated rows (``RowResult``)."""
    e4 = [r.ess_percent for r in t4]
    c4 = [abs(r.ecudy) for r in t4]
    e5 = [r.ess_percent for r in t5]
    out = {
        "ess_falls_with_dp_fixed": bool(e4[0] > e4[1] > e4[2]),
        "ecudy_falls_with_dp_fixed": bool(c4[0] > c4[1] > c4[2]),
        "ess_grows_with_dp_l": bool(e5[0] < e5[1] < e5[2]),
    }
    if r13 is not None:
        out["rotation_changes_ratio_as_eq6"] = bool(r13[1] > r13[0] * 1.05)
    return out


def _seq(vals: Sequence[float], digits: int = 3) -> str:
    return " / ".join(fmt(v, digits) for v in vals)


def _trends(rep: Report, t4: Sequence, t5: Sequence, r13: Sequence[float]) -> dict:
    """The paper's Sec. 5 trends, each checked against the simulated rows, with numbers."""
    from flowdivider.steady import ideal_flow_ratio

    trends = trend_flags(t4, t5, r13)

    def yes(key: str) -> str:
        return "yes" if trends[key] else "NO"

    p4 = [r.ess_percent for r in TABLE4]
    p5 = [r.ess_percent for r in TABLE5]
    rep.table(["trend the paper reports", "paper", "simulated (defaults)", "reproduced?"],
              [[TRENDS[0] + " (%E_ss)", _seq(p4), _seq([r.ess_percent for r in t4]),
                yes("ess_falls_with_dp_fixed")],
               [TRENDS[0] + " (|E_CUDY| [L])", _seq([abs(r.ecudy_L) for r in TABLE4]),
                _seq([abs(r.ecudy) * 1e3 for r in t4]), yes("ecudy_falls_with_dp_fixed")],
               [TRENDS[1], _seq(p5), _seq([r.ess_percent for r in t5]),
                yes("ess_grows_with_dp_l")],
               [TRENDS[2] + f" (Eq. 6 at {FIG13_PHI_FRAC}: "
                f"{fmt(ideal_flow_ratio(FIG13_PHI_FRAC))})", "-",
                f"ratio {fmt(r13[0])} -> {fmt(r13[1])}", yes("rotation_changes_ratio_as_eq6")]],
              left_cols=1, classes=["", "paper", "sim", "sim"])
    return trends


def _rig_table(rep: Report, title: str, label: str, rows: Sequence[RigRow],
               conds: Sequence[float], sims: Sequence, bands: Sequence) -> None:
    """One of Tables 4-5: the paper's row beside the simulated one and its dead band."""
    rep.p(title)
    rep.table([label, "paper %E_ss", "simulated %E_ss", "record [s]", "steady",
               "dead band e [%] (-F .. +F)", "friction-free e [%]", "spool stops at",
               "paper E_CUDY [L]", "sim. Eq. 12 as printed [L]", "sim. Guo order [L]"],
              [[f"{c / 1e3:g}", fmt(r.ess_percent), fmt(s.ess_percent), fmt(s.t_end),
                "yes" if s.steady else "NO", f"{fmt(b.error_percent[0])} .. "
                f"{fmt(b.error_percent[2])}", fmt(b.free_percent),
                f"{b.edge_of(s.error_percent)} edge", fmt(r.ecudy_L), fmt(s.ecudy * 1e3),
                fmt(s.ecudy_guo * 1e3)]
               for c, r, s, b in zip(conds, rows, sims, bands, strict=True)],
              classes=["", "paper", "sim", "sim", "sim", "sim", "sim", "sim", "paper", "sim",
                       "sim"])


def _band_text(rep: Report, sims: Sequence, bands: Sequence) -> None:
    """What the dead band says about the simulated %E_ss (edge, parts, magnitudes)."""
    edges = [b.edge_of(s.error_percent) for s, b in zip(sims, bands, strict=True)]
    gap = max(abs(s.error_percent - b.error_percent[2]) for s, b in zip(sims, bands,
                                                                       strict=True))
    paper = TABLE4 + TABLE5
    ratio = [s.ess_percent / r.ess_percent for s, r in zip(sims, paper, strict=True)]
    e5 = [s.ess_percent for s in sims[3:]]
    dpl = (" and why, with the default 8 N, it FALLS with dP_L, against the paper: the "
           "flow-force part grows with dP_L and cancels more of the friction part."
           if e5[0] > e5[1] > e5[2] else ".")
    where = (f"In every row the slowly driven spool stops at the +F edge of its dead band: "
             f"the simulated error and the static solve holding +F differ by at most "
             f"{fmt(gap, 2)} points." if all(e == "+F" for e in edges) else
             f"The spool stops at the edges {', '.join(edges)} (row by row).")
    rep.p(f"{where} After branch 1's load drops, the spool moves to throttle branch 1 and "
          "sticks as soon as the net force falls to the breakaway level, short of full "
          "compensation: friction leaves branch 1 a positive error, while the "
          "friction-free equilibrium leaves it short (negative; this is the flow forces' "
          "part: without flow forces it is within 0.01 points of Eq. 6). %E_ss is the "
          "size of their sum, which is why it falls with dP_fixed (the bridges' force per "
          f"unit flow error grows with the drop, so both parts shrink){dpl} Simulated / "
          f"paper %E_ss per row: {_seq(ratio, 2)}.")


def _ecudy_reading(rep: Report, sims: Sequence) -> None:
    """E_CUDY: Eq. 12 as printed against Guo's order, and the reading defended."""
    paper = TABLE4 + TABLE5
    n_pos = sum(s.ecudy > 0 for s in sims)
    n_neg_paper = sum(r.ecudy_L < 0 for r in paper)
    ratio = [abs(s.ecudy) / abs(r.ecudy) for s, r in zip(sims, paper, strict=True)]
    rep.p(f"E_CUDY sign. Eq. 12 as printed integrates (Q_L1 - Q_L1ss) - (Q_L2 - Q_L2ss). "
          f"In these tests branch 1's load pressure drops, which transiently sends more "
          f"flow to branch 1, so Eq. 12 as printed is positive (simulated: positive in "
          f"{n_pos} of {len(sims)} rows), whereas the paper prints negative values in "
          f"{n_neg_paper} of {len(paper)} rows and -0.55 L for Fig. 9. Guo's Eq. 9, which "
          "the paper says it modified, integrates Q_L2 - Q_L1: in that order the "
          "simulated values carry the paper's sign in every row. We defend Guo's order as "
          "the one the tables were computed with: the printed Eqs. 10-12 put Q_L1 first, "
          "but the tables' signs are those of Q_L2 - Q_L1 for a drop of branch 1's load. "
          "The package keeps Eq. 12 as printed as its `ecudy` (interface contract) and "
          "reports `ecudy_guo` = -ecudy beside it. Magnitudes: "
          f"simulated / paper |E_CUDY| per row {_seq(ratio, 2)}; the paper's values "
          "would need the full flow difference of a 30 L/min divider for most of a "
          "second, so their unit remains doubtful (docs/model.md Sec. 9, items 3, 4, 14).")


def disagreement_section(ctx: Context, rig: RigOutcome) -> None:
    """7. How far the defaults are from the rig, and which assumption matters most."""
    from flowdivider.studies.calibrate import assumed_parameter_influence

    rep = ctx.rep
    infl = assumed_parameter_influence(FIG9, backend=ctx.cfg.backend)
    rep.h2("7. Where the model disagrees, and why", "disagreement")
    worst_ess = max(infl, key=lambda k: abs(infl[k]["ess_percent"]))
    worst_cu = max(infl, key=lambda k: abs(infl[k]["ecudy"]))
    small_cu = abs(infl[worst_cu]["ecudy"]) < 0.1
    sims = rig.table4 + rig.table5
    paper = TABLE4 + TABLE5
    ratio_ess = np.mean([s.ess_percent / r.ess_percent for s, r in zip(sims, paper,
                                                                       strict=True)])
    ratio_cu = np.mean([abs(s.ecudy) / abs(r.ecudy) for s, r in zip(sims, paper,
                                                                     strict=True)])
    spread_sim = sims[0].ess_percent / sims[2].ess_percent
    spread_paper = paper[0].ess_percent / paper[2].ess_percent
    rep.p(f"With the documented defaults the simulated %E_ss is on average {fmt(ratio_ess)} "
          f"times the measured one and |E_CUDY| {fmt(ratio_cu)} times. Elasticities of the "
          f"simulated Fig. 9 test to each assumed rig parameter (d ln F / d ln p) say which "
          f"assumption matters most: %E_ss depends most on <b>{worst_ess}</b>, |E_CUDY| on "
          f"<b>{worst_cu}</b> (largest |elasticity| {fmt(abs(infl[worst_cu]['ecudy']), 2)}"
          f"{': none of the assumed parameters moves it much' if small_cu else ''}). The "
          "plumbing volumes (volume_factor) act on the dynamics only: a stuck spool's "
          "%E_ss does not depend on them.", raw=True)
    rep.table(["assumed parameter", "elasticity of %E_ss", "elasticity of |E_CUDY|"],
              [[k, fmt(v["ess_percent"]), fmt(v["ecudy"])] for k, v in infl.items()],
              classes=["assumed", "sim", "sim"])
    rep.p(f"Across Table 4 the simulated %E_ss falls by a factor {fmt(spread_sim, 2)} from "
          f"154 to 1459 kPa, the measured one by {fmt(spread_paper, 2)}: both parts of "
          "the model's error scale roughly with 1/dP_fixed, while the rig keeps about "
          "0.7 % at 1459 kPa. A part that does not scale with dP_fixed, e.g. a mismatch "
          "of the two external fixed orifices (Eq. 6: a 1.4 % mismatch of Cd A gives "
          "0.7 %), would explain it; the paper gives no data on it and it is not fitted.")


def calibration_section(ctx: Context):
    """8. Least-squares calibration against Tables 4-5, one row held out.

    Returns the :class:`flowdivider.studies.calibrate.Calibration`.
    """
    from flowdivider.studies.calibrate import DEFAULTS, calibrate, volume_factor_effect

    rep, say = ctx.rep, ctx.say
    cal = calibrate(backend=ctx.cfg.backend, max_nfev=8 if ctx.cfg.quick else 40,
                    progress=lambda s: say(s))
    vf = volume_factor_effect(backend=ctx.cfg.backend)
    rep.h2("8. Calibration against Tables 4-5 (least squares, one row held out)", "calibration")
    rep.p(f"Fitted: {', '.join(cal.values)}. Not fitted: volume_factor, kept at its assumed "
          f"{fmt(DEFAULTS['volume_factor'])}: from x1 to x20 it moves the simulated %E_ss of "
          f"the six rows by at most {fmt(vf, 2)} points, because the spool stops at the "
          "edge of its dead band, a static equilibrium; %E_ss cannot identify it.")
    rep.table(["assumed parameter", "default", "search start", "fitted", "std. error"],
              [[k, fmt(DEFAULTS[k]), fmt((cal.start or {}).get(k)), fmt(cal.values[k]),
                fmt(cal.stderr[k])] for k in cal.values],
              classes=["assumed", "assumed", "sim", "sim", "sim"])
    held = {id(r) for r in cal.holdout_rows}
    rep.table(["row", "condition", "paper %E_ss", "default %E_ss", "calibrated %E_ss",
               "paper E_CUDY [L]", "default E_CUDY Guo [L]", "calibrated E_CUDY Guo [L]",
               "use"],
              [[r.source, f"dP_fixed {r.dP_fixed / 1e3:g} kPa, dP_L {r.dP_L / 1e3:g} kPa",
                fmt(r.ess_percent), fmt(b.ess_percent), fmt(a.ess_percent), fmt(r.ecudy_L),
                fmt(b.ecudy_guo * 1e3), fmt(a.ecudy_guo * 1e3),
                "HELD OUT (prediction)" if id(r) in held else "fitted"]
               for r, b, a in zip(TABLE4 + TABLE5, cal.before, cal.after, strict=True)],
              left_cols=2, classes=["", "", "paper", "sim", "sim", "paper", "sim", "sim", ""])
    after = trend_flags(cal.after[:3], cal.after[3:])
    rows = TABLE4 + TABLE5
    for i, r in enumerate(rows):
        if id(r) in held:
            rep.p(f"Hold-out prediction, {r.source} dP_L {r.dP_L / 1e3:g} kPa: paper "
                  f"{fmt(r.ess_percent)} %, calibrated model {fmt(cal.after[i].ess_percent)} "
                  f"% (defaults {fmt(cal.before[i].ess_percent)} %): off by "
                  f"{fmt(cal.after[i].ess_percent - r.ess_percent, 2)} points.")
    if "friction_scale" in cal.values:
        from flowdivider.design import ValveDesign

        d = ValveDesign()
        f0 = d.F_s + d.shaft_ends * d.F_seal  # breakaway of lands and glands [N]
        k, se = cal.values["friction_scale"], cal.stderr["friction_scale"]
        rep.p(f"The fitted friction_scale means a breakaway force of {fmt(f0 * k, 2)} N "
              f"(+-{fmt(f0 * se, 2)} N) for lands and glands together, against the assumed "
              f"{fmt(f0)} N.")
    rms = float(np.sqrt(2.0 * cal.cost / max(len(cal.fitted_rows), 1))) * 0.1
    rep.p(f"least_squares on %E_ss (sigma 0.1 %), started from each local minimum of a "
          f"coarse grid (the best search kept): {cal.nfev} evaluations in all, final cost "
          f"{fmt(cal.cost)} (r.m.s. misfit {fmt(rms, 2)} points over the fitted rows), "
          f"{cal.message.rstrip('.')}. A standard error of 'n/a' marks a parameter at its "
          "bound. Calibrated trends: %E_ss falls with "
          f"dP_fixed: {'yes' if after['ess_falls_with_dp_fixed'] else 'NO'}; grows with "
          f"dP_L: {'yes' if after['ess_grows_with_dp_l'] else 'NO'}. E_CUDY is shown, not "
          "fitted (its printed unit is doubtful, Section 7).")
    return cal
