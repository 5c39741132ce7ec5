"""The model beside the paper's Sec. 2-4 in the reproduction report: the ideal ratio
(Eq. 6), the standard test (Fig. 5) and its error areas (Fig. 6), stability.

Each section appends its heading, figures, tables and notes to ``ctx.rep``.  Numbers
are marked by where they come from: ``paper``, ``sim`` (this simulation) or
``assumed``.
"""

from __future__ import annotations

import math

import numpy as np

from flowdivider.report.claims import claim
from flowdivider.report.context import Context
from flowdivider.report.numbers import fmt, with_unit

#: spool angles of the ratio curve and the eigenvalue sweep [-]
RATIO_PHI = np.linspace(0.1, 0.9, 17)
STABILITY_PHI = np.linspace(0.1, 0.9, 9)


def ratio_section(ctx: Context) -> None:
    """The ideal ratio (Eq. 6) against the static model, ideal and with all effects."""
    from flowdivider.model import Effects
    from flowdivider.plots.response import plot_ratio_curve
    from flowdivider.steady import ideal_flow_ratio, solve_steady

    rep, design = ctx.rep, ctx.design
    F = RATIO_PHI
    ideal = ideal_flow_ratio(F)
    st_ideal = [solve_steady(design, phi_frac=float(f), effects=Effects.ideal()).flow_ratio
                for f in F]
    st_full = [solve_steady(design, phi_frac=float(f)).flow_ratio for f in F]
    fig = plot_ratio_curve(F, [(ideal, "k-", "Eq. 6 (paper)"),
                               (st_ideal, "o", "static model, ideal effects"),
                               (st_full, "x", "static model, all effects")],
                           ctx.figs / "ratio_curve.png")
    rep.section("Ideal ratio: Eq. 6 against the model", "ratio")
    rep.figure(fig, "Flow ratio versus spool angle: the paper's Eq. 6 and the steady states "
                    "of the full static model (Table 3 design, Q_s = 1e-3 m^3/s, loads sized "
                    "for 10 MPa).")
    dev = np.max(np.abs(np.array(st_ideal) / ideal - 1)) * 100
    rep.p(f"Largest deviation of the ideal static model from Eq. 6 over phi/phi0 = 0.1-0.9: "
          f"{fmt(dev)} % (the bridges' bypass flow and their end resistance; Eq. 6 "
          "neglects both).", "sim")


def standard_section(ctx: Context) -> None:
    """The standard test (Sec. 4, Fig. 5), its error areas (Fig. 6) and metrics."""
    from flowdivider.analysis.metrics import step_metrics
    from flowdivider.deadband import steady_state
    from flowdivider.plots.metrics_plots import plot_error_shading
    from flowdivider.plots.response import plot_response
    from flowdivider.scenarios.named import standard_test
    from flowdivider.simulation import simulate

    rep, figs = ctx.rep, ctx.figs
    std = simulate(ctx.design, standard_test(), backend=ctx.cfg.backend)
    rep.section("The standard test (Sec. 4, Fig. 5)", "standard")
    rep.figure(plot_response(std, figs / "standard_test.png",
                             "Standard test, Table 3 design (simulation)"),
               "Standard test: both loads at 10 MPa, branch 1's load orifice reduced at "
               "0.4 s so its pressure becomes 15 MPa (compare the paper's Fig. 5).")
    sm = step_metrics(std.t, std.QL1, std.QL2, std.scenario.step_time, qs=std.Qs,
                      require_steady=False)
    rep.figure(plot_error_shading(std.t, std.QL1, std.QL2, sm, figs / "error_areas.png"),
               "The cumulative steady-state and dynamic errors of the standard test, "
               "shaded as in the paper's Fig. 6.")
    m = std.metrics
    band = steady_state(ctx.design).stick_band_percent
    rep.table(["metric", "value", "definition"], [
        ["%E_ss", f"{fmt(m['ess_percent'])} %", "Eq. 8"],
        ["record", f"{fmt(std.t[-1])} s, {'steady' if m['steady'] else 'NOT STEADY'}",
         "extended until steady (spool at rest, no drift of %E_ss)"],
        ["E_CU", with_unit(m["ecu"], "m^3"), "Eq. 10, t_cum = 0.2 s"],
        ["E_CUSS", with_unit(m["ecuss"], "m^3"), "Eq. 11"],
        ["E_CUDY", f"{with_unit(m['ecudy'], 'm^3')}; {fmt(m['ecudy_percent'])} %",
         "Eq. 12 as printed; Eq. 13"],
        ["E_CUDY, Guo's order", with_unit(-m["ecudy"], "m^3"),
         "Eq. 12 with Q_L2 - Q_L1 (Eq. 9's order)"],
        ["settling time", f"{fmt(m['settling_time'])} s", "+-0.5 % of Q_s band"],
        ["pressure loss", with_unit(m["pressure_loss"], "Pa"), "P_s - max(P_L1, P_L2)"],
        ["friction dead band before the step", f"{fmt(band[0])} .. {fmt(band[1])} %",
         "signed error at the static equilibria holding -F, +F (fd.steady_state, 50:50, "
         "both loads 10 MPa)"],
    ], left_cols=1, classes=["", "sim", ""], name="standard_metrics",
        title="Metrics of the standard test (SI, engineering units in brackets)")


def stability_section(ctx: Context) -> None:
    """Stability at the nominal point and over a sweep of spool angles."""
    from flowdivider.analysis.stability import stability
    from flowdivider.plots.stability_plots import plot_eigenvalues

    rep, design = ctx.rep, ctx.design
    st = stability(design)
    rep.section("Stability (linearisation, eigenvalues, Routh-Hurwitz)", "stability")
    ev = sorted(st.eigenvalues, key=lambda z: abs(z))
    rep.table(["Re lambda [1/s]", "Im lambda [rad/s]", "damping ratio", "time constant [s]"],
              [[fmt(z.real, 4), f"{'+' if z.imag >= 0 else '-'}{fmt(abs(z.imag), 4)}",
                fmt(-z.real / abs(z)), fmt(-1 / z.real if z.real < 0 else math.inf)]
               for z in ev], classes=["sim", "sim", "sim", "sim"], name="eigenvalues",
              title="Eigenvalues of the model linearised at the nominal point (phi/phi0 = "
                    "0.5)")
    sweep = [stability(design, phi_frac=float(f)) for f in STABILITY_PHI]
    every = all(r.stable for r in sweep)
    rep.figure(plot_eigenvalues(sweep, ctx.figs / "eigenvalues.png",
                                title="Eigenvalues of the linearised model, phi/phi0 0.1-0.9"),
               "Eigenvalues of the Table 3 design linearised at phi/phi0 = 0.1 ... 0.9 "
               "(Q_s = 1e-3 m^3/s, loads sized for 10 MPa)"
               + ("; all in the left half-plane." if every else
                  "; some in the right half-plane."))
    agree_all = all(r.agree for r in sweep)
    sweep_says = "every point is stable" if every else "some points are NOT stable"
    rep.p(f"Over that sweep {sweep_says} and the eigenvalue and Routh-Hurwitz verdicts "
          f"{'agree' if agree_all else 'DISAGREE'} everywhere.", "sim")
    said = ("stable: every real part in the table is negative" if st.stable else
            "UNSTABLE: a real part in the table is not negative")
    verdict = claim(f"At the nominal point the eigenvalues say {said}", "eigenvalues",
                    "all_sign", holds=bool(st.stable), column="Re lambda [1/s]", sign=-1)
    rep.p(f"{rep.claim(verdict)}; Routh-Hurwitz on the characteristic polynomial: "
          f"{'stable' if st.routh_hurwitz_stable else 'UNSTABLE'} (the two "
          f"{'agree' if st.agree else 'DISAGREE'}).", "sim")


__all__ = ["RATIO_PHI", "STABILITY_PHI", "ratio_section", "stability_section",
           "standard_section"]
