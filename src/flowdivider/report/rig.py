"""Sections 6-8 of the reproduction report: the experiments of the paper's Sec. 5.

The rig tests (Figs. 9-10, Tables 4-5, Fig. 13) simulated with the documented
defaults, which assumed parameter the disagreement depends on, and the calibration of
those parameters against Tables 4-5 with one row held out.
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
    """Simulated rows of Tables 4 and 5 (``RowResult``) and the trends reproduced."""

    table4: tuple
    table5: tuple
    trends: dict


def rig_section(ctx: Context) -> RigOutcome:
    """6. Fig. 9-10, Tables 4-5 and Fig. 13 simulated with the documented defaults."""
    from flowdivider.studies.calibrate import DEFAULTS, simulate_row

    rep, backend = ctx.rep, ctx.cfg.backend
    rep.h2("6. The experiments of Section 5, simulated", "rig")
    rep.raw('<p class="note"><span class="assumed">Assumed for the rig</span> (the paper gives '
            f"none of these): plumbing volumes x{DEFAULTS['volume_factor']:g}, pilot-line "
            f"resistance {DEFAULTS['pilot_fraction']:g} R_g, friction F_c = F_s = 8 N, "
            "load settings 5 MPa before the step, counterbalance response 50 ms. "
            "E_CUDY is Eq. 12 as written (positive when branch 1 gets too much flow); the "
            "paper prints negative values, so magnitudes are compared.</p>")
    _fig9(ctx)
    t4 = tuple(simulate_row(r, backend=backend) for r in TABLE4)
    t5 = tuple(simulate_row(r, backend=backend) for r in TABLE5)
    _rig_table(rep, "Table 4: effect of the fixed-orifice drop (Q_s = 4.99e-4 m^3/s, "
               "dP_L = 1630 kPa)", "dP_fixed [kPa]", TABLE4, [r.dP_fixed for r in TABLE4], t4)
    _rig_table(rep, "Table 5: effect of the load pressure difference (Q_s = 4.96e-4 m^3/s, "
               "dP_fixed = 534 kPa)", "dP_L [kPa]", TABLE5, [r.dP_L for r in TABLE5], t5)
    r13 = _fig13(ctx)
    trends = _trends(rep, t4, t5, r13)
    return RigOutcome(table4=t4, table5=t5, trends=trends)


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
    rep.p(f"Fig. 9 test: paper %E_ss = {FIG9.ess_percent} %, E_CUDY = {FIG9.ecudy_L} L; "
          f"simulated %E_ss = {fmt(fig9.metrics['ess_percent'])} %, E_CUDY = "
          f"{fmt(fig9.metrics['ecudy'] * 1e3)} L.", raw=False)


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


def _trends(rep: Report, t4: Sequence, t5: Sequence, r13: Sequence[float]) -> dict:
    """The paper's Sec. 5 trends, each checked against the simulated rows."""
    from flowdivider.steady import ideal_flow_ratio

    e4 = [r.ess_percent for r in t4]
    c4 = [abs(r.ecudy) for r in t4]
    e5 = [r.ess_percent for r in t5]
    trends = {
        "ess_falls_with_dp_fixed": bool(e4[0] > e4[1] > e4[2]),
        "ecudy_falls_with_dp_fixed": bool(c4[0] > c4[1] > c4[2]),
        "ess_grows_with_dp_l": bool(e5[0] < e5[1] < e5[2]),
        "rotation_changes_ratio_as_eq6": bool(r13[1] > r13[0] * 1.05),
    }

    def yes(key: str) -> str:
        return "yes" if trends[key] else "NO"

    rep.table(["trend the paper reports", "reproduced (defaults)?"],
              [[TRENDS[0] + " (%E_ss)", yes("ess_falls_with_dp_fixed")],
               [TRENDS[0] + " (|E_CUDY|)", yes("ecudy_falls_with_dp_fixed")],
               [TRENDS[1], yes("ess_grows_with_dp_l")],
               [TRENDS[2] + f" (ratio {fmt(r13[0])} -> {fmt(r13[1])}; Eq. 6 at "
                f"{FIG13_PHI_FRAC}: {fmt(ideal_flow_ratio(FIG13_PHI_FRAC))})",
                yes("rotation_changes_ratio_as_eq6")]],
              left_cols=1, classes=["", "sim"])
    return trends


def _rig_table(rep: Report, title: str, label: str, rows: Sequence[RigRow],
               conds: Sequence[float], sims: Sequence) -> None:
    """One of Tables 4-5: the paper's row beside the simulated one."""
    rep.p(title)
    rep.table([label, "paper %E_ss", "simulated %E_ss", "difference", "paper E_CUDY [L]",
               "simulated E_CUDY [L]", "settled"],
              [[f"{c / 1e3:g}", fmt(r.ess_percent), fmt(s.ess_percent),
                fmt(s.ess_percent - r.ess_percent), fmt(r.ecudy_L), fmt(s.ecudy * 1e3),
                "yes" if s.steady else "no"]
               for c, r, s in zip(conds, rows, sims, strict=True)],
              classes=["", "paper", "sim", "sim", "paper", "sim", "sim"])


def disagreement_section(ctx: Context, rig: RigOutcome) -> None:
    """7. How far the defaults are from the rig, and which assumption matters most."""
    from flowdivider.studies.calibrate import assumed_parameter_influence

    rep = ctx.rep
    infl = assumed_parameter_influence(FIG9, backend=ctx.cfg.backend)
    rep.h2("7. Where the model disagrees, and why", "disagreement")
    worst_ess = max(infl, key=lambda k: abs(infl[k]["ess_percent"]))
    worst_cu = max(infl, key=lambda k: abs(infl[k]["ecudy"]))
    sims = rig.table4 + rig.table5
    paper = TABLE4 + TABLE5
    ratio_ess = np.mean([s.ess_percent / r.ess_percent for s, r in zip(sims, paper,
                                                                       strict=True)])
    ratio_cu = np.mean([abs(s.ecudy) / abs(r.ecudy) for s, r in zip(sims, paper,
                                                                     strict=True)])
    rep.p(f"With the documented defaults the simulated %E_ss is on average {fmt(ratio_ess)} "
          f"times the measured one and |E_CUDY| {fmt(ratio_cu)} times. Elasticities of the "
          f"simulated Fig. 9 test to each assumed rig parameter (d ln F / d ln p) say which "
          f"assumption matters most: %E_ss depends most on <b>{worst_ess}</b>, |E_CUDY| on "
          f"<b>{worst_cu}</b>.", raw=True)
    rep.table(["assumed parameter", "elasticity of %E_ss", "elasticity of |E_CUDY|"],
              [[k, fmt(v["ess_percent"]), fmt(v["ecudy"])] for k, v in infl.items()],
              classes=["assumed", "sim", "sim"])
    rep.p("The E_CUDY gap is larger than any plausible parameter change explains: the "
          "paper's values (-0.35 to -0.71 'L') would need the full flow difference of ~1 "
          "L/s for most of a second. They are consistent with flows in L/min integrated over "
          "seconds (L min^-1 s = 1/60 L); docs/model.md records this reading. The trends, not "
          "the absolute E_CUDY values, are therefore the comparison that counts.")


def calibration_section(ctx: Context):
    """8. Least-squares calibration against Tables 4-5, one row held out.

    Returns the :class:`flowdivider.studies.calibrate.Calibration`.
    """
    from flowdivider.studies.calibrate import DEFAULTS, calibrate

    rep, say = ctx.rep, ctx.say
    cal = calibrate(backend=ctx.cfg.backend, max_nfev=8 if ctx.cfg.quick else 40,
                    progress=lambda s: say(s))
    rep.h2("8. Calibration against Tables 4-5 (least squares, one row held out)", "calibration")
    rep.table(["assumed parameter", "default", "fitted", "std. error"],
              [[k, fmt(DEFAULTS[k]), fmt(cal.values[k]), fmt(cal.stderr[k])]
               for k in cal.values], classes=["assumed", "assumed", "sim", "sim"])
    held = {id(r) for r in cal.holdout_rows}
    rep.table(["row", "condition", "paper %E_ss", "default %E_ss", "calibrated %E_ss",
               "paper E_CUDY [L]", "default |E_CUDY| [L]", "calibrated |E_CUDY| [L]", "use"],
              [[r.source, f"dP_fixed {r.dP_fixed / 1e3:g} kPa, dP_L {r.dP_L / 1e3:g} kPa",
                fmt(r.ess_percent), fmt(b.ess_percent), fmt(a.ess_percent), fmt(r.ecudy_L),
                fmt(abs(b.ecudy) * 1e3), fmt(abs(a.ecudy) * 1e3),
                "HELD OUT (prediction)" if id(r) in held else "fitted"]
               for r, b, a in zip(TABLE4 + TABLE5, cal.before, cal.after, strict=True)],
              left_cols=2, classes=["", "", "paper", "sim", "sim", "paper", "sim", "sim", ""])
    rep.p(f"least_squares on %E_ss (sigma 0.1 %): {cal.nfev} evaluations, final cost "
          f"{fmt(cal.cost)}, {cal.message}. A standard error of 'n/a' marks a parameter "
          "at its bound; a standard error larger than the value marks a parameter the five "
          "fitted rows cannot identify. E_CUDY is shown, not fitted (its printed unit is "
          "doubtful, Section 7).")
    return cal
