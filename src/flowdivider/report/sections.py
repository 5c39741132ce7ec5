"""Sections 1-5 of the reproduction report: the model beside the paper's Sec. 2-4.

Each section appends its heading, figures, tables and notes to ``ctx.rep`` and returns
the data the report's JSON carries (if any).  Numbers are marked by where they come
from: ``paper``, ``sim`` (this simulation) or ``assumed``.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np

from flowdivider import __version__
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.files import jsonable, write_json
from flowdivider.report.context import Context
from flowdivider.report.html import esc, fmt
from flowdivider.studies.paperdata import TABLE3

#: spool angles of the ratio curve and the eigenvalue sweep [-]
RATIO_PHI = np.linspace(0.1, 0.9, 17)
STABILITY_PHI = np.linspace(0.1, 0.9, 9)


def ratio_section(ctx: Context) -> None:
    """1. The ideal ratio (Eq. 6) against the static model, ideal and with all effects."""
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
    rep.h2("1. Ideal ratio: Eq. 6 against the model", "ratio")
    rep.figure(fig, "Flow ratio versus spool angle: the paper's Eq. 6 and the steady states "
                    "of the full static model (Table 3 design, Q_s = 1e-3 m^3/s, loads sized "
                    "for 10 MPa).")
    dev = np.max(np.abs(np.array(st_ideal) / ideal - 1)) * 100
    rep.p(f"Largest deviation of the ideal static model from Eq. 6 over phi/phi0 = 0.1-0.9: "
          f"{dev:.2f} % (the bridges' bypass flow and their end resistance; Eq. 6 neglects "
          "both).", "sim")


def standard_section(ctx: Context) -> None:
    """2. The standard test (Sec. 4, Fig. 5), its error areas (Fig. 6) and metrics."""
    from flowdivider.analysis.metrics import step_metrics
    from flowdivider.deadband import steady_state
    from flowdivider.plots.metrics_plots import plot_error_shading
    from flowdivider.plots.response import plot_response
    from flowdivider.scenarios.scenario import standard_test
    from flowdivider.simulation import simulate

    rep, figs = ctx.rep, ctx.figs
    std = simulate(ctx.design, standard_test(), backend=ctx.cfg.backend)
    rep.h2("2. The standard test (Sec. 4, Fig. 5)", "standard")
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
        ["E_CU", f"{fmt(m['ecu'] * 1e3)} L", "Eq. 10, t_cum = 0.2 s"],
        ["E_CUSS", f"{fmt(m['ecuss'] * 1e3)} L", "Eq. 11"],
        ["E_CUDY", f"{fmt(m['ecudy'] * 1e3)} L ({fmt(m['ecudy_percent'])} %)",
         "Eq. 12 as printed, Eq. 13"],
        ["E_CUDY, Guo's order", f"{fmt(-m['ecudy'] * 1e3)} L", "Eq. 12 with Q_L2 - Q_L1 "
         "(Eq. 9's order)"],
        ["settling time", f"{fmt(m['settling_time'])} s", "+-0.5 % of Q_s band"],
        ["pressure loss", f"{fmt(m['pressure_loss'] / 1e6)} MPa", "P_s - max(P_L1, P_L2)"],
        ["friction dead band before the step", f"{fmt(band[0])} .. {fmt(band[1])} %",
         "signed error at the static equilibria holding -F, +F (fd.steady_state, 50:50, "
         "both loads 10 MPa)"],
    ], left_cols=1, classes=["", "sim", ""])


def stability_section(ctx: Context) -> None:
    """3. Stability at the nominal point and over a sweep of spool angles."""
    from flowdivider.analysis.stability import stability
    from flowdivider.plots.stability_plots import plot_eigenvalues

    rep, design = ctx.rep, ctx.design
    st = stability(design)
    rep.h2("3. Stability (linearisation, eigenvalues, Routh-Hurwitz)", "stability")
    ev = sorted(st.eigenvalues, key=lambda z: abs(z))
    rep.table(["eigenvalue [1/s]", "damping ratio", "time constant [s]"],
              [[f"{z.real:.4g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4g}j",
                fmt(-z.real / abs(z)), fmt(-1 / z.real if z.real < 0 else math.inf)]
               for z in ev], classes=["sim", "sim", "sim"])
    sweep = [stability(design, phi_frac=float(f)) for f in STABILITY_PHI]
    rep.figure(plot_eigenvalues(sweep, ctx.figs / "eigenvalues.png",
                                title="Eigenvalues of the linearised model, phi/phi0 0.1-0.9"),
               "Eigenvalues of the Table 3 design linearised at phi/phi0 = 0.1 ... 0.9 "
               "(Q_s = 1e-3 m^3/s, loads sized for 10 MPa); all in the left half-plane.")
    agree_all = all(r.agree for r in sweep)
    verdict = "stable" if all(r.stable for r in sweep) else "NOT stable"
    rep.p(f"Over that sweep every point is {verdict} and the eigenvalue and Routh-Hurwitz "
          f"verdicts {'agree' if agree_all else 'DISAGREE'} everywhere.", "sim")
    rep.p(f"Eigenvalues: {'stable' if st.stable else 'UNSTABLE'}; Routh-Hurwitz on the "
          f"characteristic polynomial: {'stable' if st.routh_hurwitz_stable else 'UNSTABLE'}"
          f" (the two {'agree' if st.agree else 'DISAGREE'}).", "sim")


def house_of_quality_section(ctx: Context) -> dict:
    """4. The computed House of Quality beside the paper's Table 1."""
    from flowdivider.plots.hoq_plots import plot_hoq
    from flowdivider.studies.sensitivity import house_of_quality

    rep, cfg = ctx.rep, ctx.cfg
    rep.h2("4. House of Quality beside the paper's Table 1", "hoq")
    hoq = house_of_quality(ctx.design, method="oat", backend=cfg.backend, workers=cfg.workers)
    rep.figure(plot_hoq(hoq, ctx.figs / "hoq.png"),
               "Computed House of Quality (one-at-a-time, +-10 %) beside the paper's Table 1.")
    d = hoq.to_dict()
    rep.raw(f"<pre>{esc(hoq.to_text())}</pre>")
    ag = d.get("agreement", {})
    rep.p("Agreement with Table 1: " + ", ".join(f"{k} = {fmt(v)}" for k, v in ag.items()
                                                 if isinstance(v, (int, float))), "sim")
    return d


#: the reproduction's own record of what decided its optimisation run, in the run directory
STAMP_NAME = "reproduce_stamp.json"
#: what an optimisation run directory written by ``reproduce`` may hold (anything else
#: there is not ours, and is never deleted)
_RUN_FILES = ("config.json", "evaluations.jsonl", "result.json", "valve_optimization.json",
              "pareto", STAMP_NAME)


def prepare_run_dir(run_dir: Path, stamp: dict) -> bool:
    """Whether the optimisation in ``run_dir`` resumes; clears it when it must start afresh.

    A rerun of ``reproduce`` onto the same ``--out`` resumes the logged run when the
    stamp ``run_dir/reproduce_stamp.json`` (package version, algorithm, parameters,
    backend, budgets, seed, base design) equals ``stamp``: a finished identical run is
    answered from its log and costs no new evaluation.  When it differs (or is missing
    or unreadable: a run of an older version) the old run directory is removed and a
    new run starts, provided it holds only what an optimisation run writes
    (:data:`_RUN_FILES`, lock and temporary files); otherwise :class:`ParameterError`
    naming the directory, and nothing is deleted.
    """
    if not run_dir.exists():
        return False
    if not run_dir.is_dir():
        raise ParameterError(f"{str(run_dir)!r} exists and is not a directory; remove it "
                             "or give another --out")
    try:
        old = json.loads((run_dir / STAMP_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = None
    if old == jsonable(stamp):
        return True
    foreign = [p.name for p in run_dir.iterdir()
               if p.name not in _RUN_FILES and not p.name.startswith(".")
               and not p.name.endswith((".lock", ".tmp"))]
    if foreign:
        raise ParameterError(f"{str(run_dir)!r} holds files that reproduce did not write "
                             f"({', '.join(sorted(foreign)[:3])}); move them or give another "
                             "--out")
    shutil.rmtree(run_dir)
    return False


def optimisation_section(ctx: Context) -> dict:
    """5. Goal attainment (Eq. 15) with GA and Complex-RF, the Pareto front, Table 3."""
    from flowdivider.plots.optimize_plots import plot_convergence, plot_pareto
    from flowdivider.studies.objectives import DEFAULT_BOUNDS, DEFAULT_GOALS, DEFAULT_WEIGHTS
    from flowdivider.studies.valve_optimization import optimize_valve

    rep, cfg, figs = ctx.rep, ctx.cfg, ctx.figs
    rep.h2("5. Goal-attainment optimisation (Eq. 15): GA and Complex-RF side by side",
           "optimisation")
    names = tuple(DEFAULT_BOUNDS)
    bounds = [DEFAULT_BOUNDS[n] for n in names]
    budget = cfg.optimisation_budget()
    run_dir = ctx.out / "optimisation"
    stamp = {"flowdivider": __version__, "algorithm": "both", "names": list(names),
             "backend": cfg.backend, "budget": budget, "pareto_budget": budget,
             "seed": cfg.seed, "design": repr(ValveDesign())}
    resume = prepare_run_dir(run_dir, stamp)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / STAMP_NAME, stamp)  # first: a killed rerun resumes too
    res = optimize_valve(algorithm="both", names=names, backend=cfg.backend, budget=budget,
                         seed=cfg.seed, workers=cfg.workers or (1 if cfg.quick else None),
                         out=run_dir, pareto_budget=budget, resume=resume)
    rep.figure(plot_convergence(res.runs, figs / "convergence.png", names, bounds),
               "Convergence of each optimiser (best max |lambda| versus evaluations) and "
               "the best point's parameters, normalised to their bounds.")
    g = res.config["goals"]
    mark = [res.objectives["steady_state_error"] / g["steady_state_error"],
            res.objectives["dynamic_error"] / g["dynamic_error"],
            res.objectives["pressure_loss"] / g["pressure_loss"]]
    rep.figure(plot_pareto(res.pareto, figs / "pareto.png", mark=mark),
               "NSGA-II Pareto front of the three goal objectives (each over its goal), "
               "the goal-attainment optimum marked.")
    rows = [[n, fmt(TABLE3[n]), fmt(res.best[n]), fmt(DEFAULT_BOUNDS[n][0]),
             fmt(DEFAULT_BOUNDS[n][1])] for n in names]
    rep.table(["parameter", "Table 3 (paper)", "optimum (this run)", "lower bound",
               "upper bound"], rows, classes=["", "paper", "sim", "assumed", "assumed"])
    cmp = ", ".join(f"{k}: best {v.fun:.3g} after {v.evaluations} evaluations"
                    for k, v in res.runs.items())
    rep.p(f"Goals (assumed; the paper gives none): {DEFAULT_GOALS}; weights from Table 2: "
          f"{DEFAULT_WEIGHTS}. max |lambda| of the Table 3 design: "
          f"{fmt(res.start_max_abs_lambda)}; of the optimum: {fmt(res.max_abs_lambda)} "
          f"({cmp}).", "sim")
    rep.p("Why they differ: the paper's goals, bounds and model details (friction, "
          "volumes, flow-force jet angle, groove depth) are not published, and Eq. 15's "
          "optimum moves with every one of them; what carries over is the direction of "
          "the trade-off: a larger fixed-orifice share PoPt and total drop dPt buy accuracy "
          "with pressure loss.")
    return {"best": res.best, "objectives": res.objectives, "lambda": res.lambdas,
            "max_abs_lambda": res.max_abs_lambda,
            "table3_max_abs_lambda": res.start_max_abs_lambda,
            "evaluations": res.evaluations}
