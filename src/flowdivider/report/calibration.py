"""Where the rig simulation disagrees with the paper, and the calibration against it.

Two sections of the reproduction report: how far the documented defaults are from
Tables 4-5 and which assumed rig parameter the disagreement depends on (elasticities
of the simulated Fig. 9 test); and the least-squares calibration of friction and pilot
line against Tables 4-5 with Table 5's middle row held out.  Rankings and trends are
generated from the tables' numbers and recorded as claims.
"""

from __future__ import annotations

import numpy as np

from flowdivider.report.claims import claim
from flowdivider.report.context import Context
from flowdivider.report.numbers import fmt, fmt_paper
from flowdivider.report.rig import PAPER_ESS, RIG_TABLES, SIM_ESS, RigOutcome, trend_flags
from flowdivider.studies.paperdata import FIG9, TABLE4, TABLE5

#: |elasticity| below which an assumed parameter "hardly moves" a metric [-]
SMALL_ELASTICITY = 0.1
#: |elasticity| of %E_ss below which %E_ss "does not depend" on a parameter [-]
NO_EFFECT = 0.01
INFLUENCE_TABLE = "assumed_influence"
ESS_COL, CU_COL = "elasticity of %E_ss", "elasticity of |E_CUDY|"


def disagreement_section(ctx: Context, rig: RigOutcome) -> None:
    """How far the defaults are from the rig, and which assumption matters most."""
    from flowdivider.studies.calibrate import assumed_parameter_influence

    rep = ctx.rep
    infl = assumed_parameter_influence(FIG9, backend=ctx.cfg.backend)
    rep.section("Where the model disagrees, and why", "disagreement")
    keys = list(infl)
    worst_ess = max(keys, key=lambda k: abs(infl[k]["ess_percent"]))
    worst_cu = max(keys, key=lambda k: abs(infl[k]["ecudy"]))
    small_cu = all(abs(v["ecudy"]) < SMALL_ELASTICITY for v in infl.values())
    sims = rig.table4 + rig.table5
    paper = TABLE4 + TABLE5
    ratio_ess = np.mean([s.ess_percent / r.ess_percent for s, r in zip(sims, paper,
                                                                       strict=True)])
    ratio_cu = np.mean([abs(s.ecudy) / abs(r.ecudy) for s, r in zip(sims, paper,
                                                                     strict=True)])
    c_ess = claim(f"%E_ss depends most on {worst_ess}", INFLUENCE_TABLE,
                  "largest_abs_in_column", column=ESS_COL, row=keys.index(worst_ess))
    c_cu = claim(f"|E_CUDY| on {worst_cu} (largest |elasticity| "
                 f"{fmt(abs(infl[worst_cu]['ecudy']), 2)})", INFLUENCE_TABLE,
                 "largest_abs_in_column", column=CU_COL, row=keys.index(worst_cu))
    extra = [claim(f"none of the assumed parameters moves |E_CUDY| much (every |elasticity| "
                   f"below {SMALL_ELASTICITY:g})", INFLUENCE_TABLE, "all_abs_below",
                   column=CU_COL, limit=SMALL_ELASTICITY)] if small_cu else []
    text = (f"With the documented defaults the simulated %E_ss is on average "
            f"{fmt(ratio_ess)} times the measured one and |E_CUDY| {fmt(ratio_cu)} times. "
            "Elasticities of the simulated Fig. 9 test to each assumed rig parameter "
            "(d ln F / d ln p) say which assumption matters most: "
            f"{rep.claim(c_ess)}, {rep.claim(c_cu)}"
            + (f"; {rep.claim(*extra)}." if extra else "."))
    if "volume_factor" in infl:
        e = infl["volume_factor"]["ess_percent"]
        none = abs(e) < NO_EFFECT
        vf = claim("The plumbing volumes (volume_factor) act on the dynamics only: a stuck "
                   f"spool's %E_ss does not depend on them (elasticity {fmt(e)})." if none
                   else f"The plumbing volumes (volume_factor) move %E_ss too (elasticity "
                   f"{fmt(e)}).", INFLUENCE_TABLE, "abs_below", holds=none,
                   row=keys.index("volume_factor"), column=ESS_COL, limit=NO_EFFECT)
        text += " " + rep.claim(vf)
    rep.p(text)
    rep.table(["assumed parameter", ESS_COL, CU_COL],
              [[k, fmt(v["ess_percent"]), fmt(v["ecudy"])] for k, v in infl.items()],
              classes=["assumed", "sim", "sim"], name=INFLUENCE_TABLE,
              title="Elasticity of the simulated Fig. 9 test to each assumed rig parameter")
    _spread_text(ctx, sims, paper)


def _spread_text(ctx: Context, sims, paper) -> None:
    """How much %E_ss changes across Table 4, simulated and measured."""
    rep = ctx.rep
    spread_sim = sims[0].ess_percent / sims[2].ess_percent
    spread_paper = paper[0].ess_percent / paper[2].ess_percent

    def across(col: str, f: float, who: str) -> str:
        word = "falls" if f > 1 else "rises"
        c = claim(f"{who} {word} by a factor {fmt(f if f > 1 else 1 / f, 2)}", RIG_TABLES[0],
                  "greater", holds=f > 1, row=0, other_row=2, column=col)
        return rep.claim(c)

    drop = TABLE4[2].dP_fixed / TABLE4[0].dP_fixed
    # "roughly": the simulated factor within 30 % of the drop's
    scales = abs(spread_sim / drop - 1.0) < 0.3
    how = (f"both parts of the model's error scale roughly with 1/dP_fixed (the drop "
           f"rises by a factor {fmt(drop, 2)})" if scales else
           f"the model's error does not scale with 1/dP_fixed (the drop rises by a factor "
           f"{fmt(drop, 2)})")
    rep.p(f"Across Table 4 (154 to 1459 kPa) {across(SIM_ESS, spread_sim, 'the simulated %E_ss')}"
          f", {across(PAPER_ESS, spread_paper, 'the measured one')}: {how}, while the rig "
          "keeps about "
          f"{fmt_paper(paper[2].ess_percent)} % at 1459 kPa. A part that does not scale with "
          "dP_fixed, e.g. a mismatch of the two external fixed orifices (Eq. 6: a 1.4 % "
          "mismatch of Cd A gives 0.7 %), would explain it; the paper gives no data on it "
          "and it is not fitted.")


def calibration_section(ctx: Context):
    """Least-squares calibration against Tables 4-5, one row held out.

    Returns the :class:`flowdivider.studies.calibrate.Calibration`.
    """
    from flowdivider.studies.calibrate import DEFAULTS, calibrate, volume_factor_effect

    rep, say = ctx.rep, ctx.say
    cal = calibrate(backend=ctx.cfg.backend, max_nfev=8 if ctx.cfg.quick else 40,
                    progress=lambda s: say(s))
    vf = volume_factor_effect(backend=ctx.cfg.backend)
    rep.section("Calibration against Tables 4-5 (least squares, one row held out)",
                "calibration")
    rep.p(f"Fitted: {', '.join(cal.values)}. Not fitted: volume_factor, kept at its assumed "
          f"{fmt_paper(DEFAULTS['volume_factor'])}: from x1 to x20 it moves the simulated "
          f"%E_ss of the six rows by at most {fmt(vf, 2)} points, because the spool stops "
          "at the edge of its dead band, a static equilibrium; %E_ss cannot identify it.")
    rep.table(["assumed parameter", "default", "search start", "fitted", "std. error"],
              [[k, fmt_paper(DEFAULTS[k]), fmt((cal.start or {}).get(k)), fmt(cal.values[k]),
                fmt(cal.stderr[k])] for k in cal.values],
              classes=["assumed", "assumed", "sim", "sim", "sim"], name="calibrated_values",
              title="Calibrated parameters")
    held = {id(r) for r in cal.holdout_rows}
    rows = TABLE4 + TABLE5
    rep.table(["row", "condition", "paper %E_ss", "default %E_ss", "calibrated %E_ss",
               "paper E_CUDY [L]", "default E_CUDY Guo [L]", "calibrated E_CUDY Guo [L]",
               "use"],
              [[r.source, f"dP_fixed {r.dP_fixed / 1e3:g} kPa, dP_L {r.dP_L / 1e3:g} kPa",
                fmt_paper(r.ess_percent), fmt(b.ess_percent), fmt(a.ess_percent),
                fmt_paper(r.ecudy_L), fmt(b.ecudy_guo * 1e3), fmt(a.ecudy_guo * 1e3),
                "HELD OUT (prediction)" if id(r) in held else "fitted"]
               for r, b, a in zip(rows, cal.before, cal.after, strict=True)],
              left_cols=2, classes=["", "", "paper", "sim", "sim", "paper", "sim", "sim", ""],
              name="calibration", title="Tables 4-5 with the defaults and calibrated")
    for i, r in enumerate(rows):
        if id(r) in held:
            rep.p(f"Hold-out prediction, {r.source} dP_L {r.dP_L / 1e3:g} kPa: paper "
                  f"{fmt_paper(r.ess_percent)} %, calibrated model "
                  f"{fmt(cal.after[i].ess_percent)} % (defaults "
                  f"{fmt(cal.before[i].ess_percent)} %): off by "
                  f"{fmt(cal.after[i].ess_percent - r.ess_percent, 2)} points.")
    if "friction_scale" in cal.values:
        from flowdivider.design import ValveDesign

        d = ValveDesign()
        f0 = d.F_s + d.shaft_ends * d.F_seal  # breakaway of lands and glands [N]
        k, se = cal.values["friction_scale"], cal.stderr["friction_scale"]
        rep.p(f"The fitted friction_scale means a breakaway force of {fmt(f0 * k, 2)} N "
              f"(+-{fmt(f0 * se, 2)} N) for lands and glands together, against the assumed "
              f"{fmt_paper(f0)} N.")
    _fit_text(ctx, cal)
    return cal


def _fit_text(ctx: Context, cal) -> None:
    """How the fit went, and the trends of the calibrated model (claims on its table)."""
    rep = ctx.rep
    after = trend_flags(cal.after[:3], cal.after[3:])
    n4 = len(TABLE4)
    f4 = claim(f"%E_ss falls with dP_fixed: {'yes' if after['ess_falls_with_dp_fixed'] else 'NO'}",
               "calibration", "monotonic", holds=after["ess_falls_with_dp_fixed"],
               column="calibrated %E_ss", direction=-1, rows=range(n4))
    g5 = claim(f"grows with dP_L: {'yes' if after['ess_grows_with_dp_l'] else 'NO'}",
               "calibration", "monotonic", holds=after["ess_grows_with_dp_l"],
               column="calibrated %E_ss", direction=+1,
               rows=range(n4, n4 + len(TABLE5)))
    rms = float(np.sqrt(2.0 * cal.cost / max(len(cal.fitted_rows), 1))) * 0.1
    msg = cal.message.rstrip(".")
    msg = msg[:1].lower() + msg[1:]
    rep.p(f"least_squares on %E_ss (sigma 0.1 %), started from each local minimum of a "
          f"coarse grid (the best search kept): {cal.nfev} evaluations in all, final cost "
          f"{fmt(cal.cost)} (r.m.s. misfit {fmt(rms, 2)} points over the fitted rows), "
          f"{msg}. A standard error of 'n/a' marks a parameter at its "
          f"bound. Calibrated trends: {rep.claim(f4)}; {rep.claim(g5)}. E_CUDY is shown, "
          f"not fitted (its printed unit is doubtful, {rep.ref('rig')}).")


__all__ = ["calibration_section", "disagreement_section"]
