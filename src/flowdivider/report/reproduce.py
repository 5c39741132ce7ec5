"""``flowdivider reproduce``: the paper rerun, simulation beside experiment, as one report.

Sections (each marks which numbers come from the paper, which from the simulation and
which parameters are assumed): the ideal ratio (Eq. 6) against the static and dynamic
models; the standard test (Fig. 5) and its error areas (Fig. 6); stability; the House
of Quality beside Table 1; the optimisation (GA and Complex-RF side by side, Pareto
front) beside Table 3; the rig experiments (Figs. 9-10, Tables 4-5, Fig. 13) with the
documented defaults and after calibration; provenance (versions, configuration).
"""

from __future__ import annotations

import json
import math
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flowdivider import __version__
from flowdivider.design import ValveDesign
from flowdivider.report.html import Report, fmt
from flowdivider.studies.paperdata import CITATION, FIG9, FIG13, TABLE3, TABLE4, TABLE5, TRENDS
from flowdivider.units import LPM

#: assumed spool angle reached by "fully counter-clockwise" in Fig. 13 (not given)
FIG13_PHI_FRAC = 0.35


@dataclass(frozen=True)
class ReproduceConfig:
    quick: bool = False
    backend: str = "fast"
    workers: int | None = None
    seed: int = 1
    budget: int | None = None  # per optimiser; default 60 (quick) / 1500

    def optimisation_budget(self) -> int:
        return self.budget or (60 if self.quick else 1500)


@dataclass(frozen=True)
class ReproduceResult:
    report: Path
    table4: list
    table5: list
    trends: dict
    calibration: dict
    optimisation: dict
    hoq: dict
    timings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"report": str(self.report), "table4": self.table4, "table5": self.table5,
                "trends": self.trends, "calibration": self.calibration,
                "optimisation": self.optimisation, "house_of_quality": self.hoq,
                "timings": self.timings}


def _log(msg: str) -> None:
    print(f"[reproduce] {msg}", file=sys.stderr, flush=True)


def _git_commit() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _versions() -> dict:
    import matplotlib
    import numba
    import scipy

    v = {"flowdivider": __version__, "git": _git_commit(),
         "python": platform.python_version(), "numpy": np.__version__,
         "scipy": scipy.__version__, "numba": numba.__version__,
         "matplotlib": matplotlib.__version__, "platform": platform.platform()}
    for mod in ("pymoo", "SALib", "dask"):
        try:
            v[mod] = __import__(mod).__version__
        except (ImportError, AttributeError):
            v[mod] = "not installed"
    return v


def _row_dict(row, sim, key: str) -> dict:
    return {key: row.dP_fixed if key == "dp_fixed" else row.dP_L,
            "Qs": row.Qs,
            "paper": {"ess_percent": row.ess_percent, "ecudy": row.ecudy},
            "simulated": {"ess_percent": sim.ess_percent, "ecudy": sim.ecudy,
                          "steady": sim.steady}}


def reproduce(out: str | Path = "report", *, config: ReproduceConfig | None = None,
              progress: Callable[[str], None] | None = _log) -> ReproduceResult:
    """Run every section and write ``out/report.html`` (and its figures and data)."""
    from flowdivider.analysis.metrics import step_metrics
    from flowdivider.analysis.stability import stability
    from flowdivider.model import Effects
    from flowdivider.plots.metrics_plots import plot_error_shading
    from flowdivider.plots.response import new_figure, plot_response, save
    from flowdivider.scenarios.scenario import rig_test, standard_test
    from flowdivider.simulation import simulate
    from flowdivider.steady import ideal_flow_ratio, solve_steady
    from flowdivider.studies.calibrate import (
        DEFAULTS,
        assumed_parameter_influence,
        calibrate,
        simulate_row,
    )

    cfg = config or ReproduceConfig()
    say = progress or (lambda _m: None)
    out = Path(out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    design = ValveDesign.paper_optimum()
    rep = Report("flowdivider: the variable-ratio flow divider paper, reproduced")
    mode = " (quick mode: small optimisation budgets)" if cfg.quick else ""
    rep.p(f"Reproduces {CITATION}. Generated {time.strftime('%Y-%m-%d %H:%M:%S %Z')} by "
          f"flowdivider {__version__}{mode}.")
    rep.raw('<p class="note">Colour key: <span class="paper">numbers from the paper</span>, '
            '<span class="sim">numbers from this simulation</span>, '
            '<span class="assumed">assumed parameters (the paper does not give them)</span>. '
            "All simulations use the Table 3 design with the fixed values (delta = 3 um, "
            "t_rim = 0.8 mm) and the assumed defaults listed in docs/model.md.</p>")

    # ------------------------------------------------------------------ 1. ideal ratio
    t0 = time.perf_counter()
    say("ideal ratio curve (Eq. 6) against the static model")
    F = np.linspace(0.1, 0.9, 17)
    ideal = ideal_flow_ratio(F)
    st_ideal = [solve_steady(design, phi_frac=float(f), effects=Effects.ideal()).flow_ratio
                for f in F]
    st_full = [solve_steady(design, phi_frac=float(f)).flow_ratio for f in F]
    fig, ax = new_figure(1, 1, (7, 4.2))
    a = ax[0, 0]
    a.semilogy(F, ideal, "k-", label="Eq. 6 (paper)")
    a.semilogy(F, st_ideal, "o", mfc="none", label="static model, ideal effects")
    a.semilogy(F, st_full, "x", label="static model, all effects")
    a.set_xlabel("spool angle  phi/phi0 [-]")
    a.set_ylabel("flow ratio  Q_L1/Q_L2 [-]")
    a.grid(True, which="both", alpha=0.3)
    a.legend()
    rep.h2("1. Ideal ratio: Eq. 6 against the model", "ratio")
    rep.figure(save(fig, figs / "ratio_curve.png"),
               "Flow ratio versus spool angle: the paper's Eq. 6 and the steady states of "
               "the full static model (Table 3 design, Q_s = 1e-3 m^3/s, loads sized for 10 MPa).")
    dev = np.max(np.abs(np.array(st_ideal) / ideal - 1)) * 100
    rep.p(f"Largest deviation of the ideal static model from Eq. 6 over phi/phi0 = 0.1-0.9: "
          f"{dev:.2f} % (the bridges' bypass flow and their end resistance; Eq. 6 neglects "
          "both).", "sim")
    timings["ratio"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 2. standard test
    t0 = time.perf_counter()
    say("standard test (Fig. 5) and its error areas (Fig. 6)")
    std = simulate(design, standard_test(), backend=cfg.backend)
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
    rep.table(["metric", "value", "definition"], [
        ["%E_ss", f"{fmt(m['ess_percent'])} %", "Eq. 8"],
        ["E_CU", f"{fmt(m['ecu'] * 1e3)} L", "Eq. 10, t_cum = 0.2 s"],
        ["E_CUSS", f"{fmt(m['ecuss'] * 1e3)} L", "Eq. 11"],
        ["E_CUDY", f"{fmt(m['ecudy'] * 1e3)} L ({fmt(m['ecudy_percent'])} %)", "Eq. 12, 13"],
        ["settling time", f"{fmt(m['settling_time'])} s", "+-0.5 % of Q_s band"],
        ["pressure loss", f"{fmt(m['pressure_loss'] / 1e6)} MPa", "P_s - max(P_L1, P_L2)"],
    ], left_cols=1, classes=["", "sim", ""])
    timings["standard"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 3. stability
    t0 = time.perf_counter()
    say("stability at the nominal point")
    st = stability(design)
    rep.h2("3. Stability (linearisation, eigenvalues, Routh-Hurwitz)", "stability")
    ev = sorted(st.eigenvalues, key=lambda z: abs(z))
    rep.table(["eigenvalue [1/s]", "damping ratio", "time constant [s]"],
              [[f"{z.real:.4g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4g}j",
                fmt(-z.real / abs(z)), fmt(-1 / z.real if z.real < 0 else math.inf)]
               for z in ev], classes=["sim", "sim", "sim"])
    from flowdivider.plots.stability_plots import plot_eigenvalues

    sweep = [stability(design, phi_frac=float(f)) for f in np.linspace(0.1, 0.9, 9)]
    rep.figure(plot_eigenvalues(sweep, figs / "eigenvalues.png",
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
    timings["stability"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 4. House of Quality
    t0 = time.perf_counter()
    say("House of Quality (one-at-a-time sensitivities)")
    hoq_d = _house_of_quality_section(rep, design, cfg, figs)
    timings["house_of_quality"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 5. optimisation
    t0 = time.perf_counter()
    say(f"optimisation: GA and Complex-RF side by side, budget {cfg.optimisation_budget()} each")
    opt_d = _optimisation_section(rep, cfg, out, figs)
    timings["optimisation"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 6. the rig
    t0 = time.perf_counter()
    say("rig experiments: Fig. 9-10, Tables 4-5, Fig. 13")
    rep.h2("6. The experiments of Section 5, simulated", "rig")
    rep.raw('<p class="note"><span class="assumed">Assumed for the rig</span> (the paper gives '
            f"none of these): plumbing volumes x{DEFAULTS['volume_factor']:g}, pilot-line "
            f"resistance {DEFAULTS['pilot_fraction']:g} R_g, friction F_c = F_s = 8 N, "
            "load settings 5 MPa before the step, counterbalance response 50 ms. "
            "E_CUDY is Eq. 12 as written (positive when branch 1 gets too much flow); the "
            "paper prints negative values, so magnitudes are compared.</p>")
    fig9 = simulate(design, rig_test(dP_fixed=FIG9.dP_fixed, dP_L=FIG9.dP_L, Qs=FIG9.Qs),
                    backend=cfg.backend)
    rep.figure(plot_response(fig9, figs / "rig_fig9.png", "Rig step test (simulation)"),
               "The rig test of Figs. 9-10 simulated: Q_s = 4.99e-4 m^3/s, dP_fixed = "
               "427 kPa, branch-1 load bypassed at 0.5 s (dP_L = 1640 kPa).")
    rep.p(f"Fig. 9 test: paper %E_ss = {FIG9.ess_percent} %, E_CUDY = {FIG9.ecudy_L} L; "
          f"simulated %E_ss = {fmt(fig9.metrics['ess_percent'])} %, E_CUDY = "
          f"{fmt(fig9.metrics['ecudy'] * 1e3)} L.", raw=False)
    t4 = [simulate_row(r, backend=cfg.backend) for r in TABLE4]
    t5 = [simulate_row(r, backend=cfg.backend) for r in TABLE5]
    _rig_table(rep, "Table 4: effect of the fixed-orifice drop (Q_s = 4.99e-4 m^3/s, "
               "dP_L = 1630 kPa)", "dP_fixed [kPa]", [r.dP_fixed for r in TABLE4], t4)
    _rig_table(rep, "Table 5: effect of the load pressure difference (Q_s = 4.96e-4 m^3/s, "
               "dP_fixed = 534 kPa)", "dP_L [kPa]", [r.dP_L for r in TABLE5], t5)
    e4 = [r.ess_percent for r in t4]
    c4 = [abs(r.ecudy) for r in t4]
    e5 = [r.ess_percent for r in t5]
    # Fig. 13: spool centred and rotated
    f13 = [simulate(design, rig_test(dP_fixed=FIG13["dP_fixed"], dP_L=FIG13["dP_L"],
                                     Qs=FIG13["Qs"], phi_frac=f), backend=cfg.backend)
           for f in (0.5, FIG13_PHI_FRAC)]
    fig, ax = new_figure(1, 1, (7, 4))
    a = ax[0, 0]
    for res, lab in zip(f13, ("centred", f"rotated (phi/phi0 = {FIG13_PHI_FRAC})"),
                        strict=True):
        a.plot(res.t, res.QL1 / LPM, label=f"Q_L1, {lab}")
        a.plot(res.t, res.QL2 / LPM, "--", label=f"Q_L2, {lab}")
    a.set_xlabel("time [s]")
    a.set_ylabel("load flow [L/min]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize="small")
    rep.figure(save(fig, figs / "rig_fig13.png"),
               "Rotating the spool changes the ratio (compare Fig. 13): Q_s = 4.96e-4 m^3/s, "
               f"dP_fixed = 553 kPa, dP_L = 1649 kPa; the rotated angle {FIG13_PHI_FRAC} is "
               "assumed (the paper says 'fully counter-clockwise').")
    r13 = [res.final["flow_ratio"] for res in f13]
    trends = {
        "ess_falls_with_dp_fixed": bool(e4[0] > e4[1] > e4[2]),
        "ecudy_falls_with_dp_fixed": bool(c4[0] > c4[1] > c4[2]),
        "ess_grows_with_dp_l": bool(e5[0] < e5[1] < e5[2]),
        "rotation_changes_ratio_as_eq6": bool(r13[1] > r13[0] * 1.05),
    }
    rep.table(["trend the paper reports", "reproduced (defaults)?"],
              [[TRENDS[0] + " (%E_ss)", "yes" if trends["ess_falls_with_dp_fixed"] else "NO"],
               [TRENDS[0] + " (|E_CUDY|)",
                "yes" if trends["ecudy_falls_with_dp_fixed"] else "NO"],
               [TRENDS[1], "yes" if trends["ess_grows_with_dp_l"] else "NO"],
               [TRENDS[2] + f" (ratio {fmt(r13[0])} -> {fmt(r13[1])}; Eq. 6 at "
                f"{FIG13_PHI_FRAC}: {fmt(ideal_flow_ratio(FIG13_PHI_FRAC))})",
                "yes" if trends["rotation_changes_ratio_as_eq6"] else "NO"]],
              left_cols=1, classes=["", "sim"])
    timings["rig"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 7. disagreement
    t0 = time.perf_counter()
    say("which assumed parameter the disagreement depends on")
    infl = assumed_parameter_influence(FIG9, backend=cfg.backend)
    rep.h2("7. Where the model disagrees, and why", "disagreement")
    worst_ess = max(infl, key=lambda k: abs(infl[k]["ess_percent"]))
    worst_cu = max(infl, key=lambda k: abs(infl[k]["ecudy"]))
    ratio_ess = np.mean([s.ess_percent / r.ess_percent for s, r in zip(t4 + t5, TABLE4 + TABLE5,
                                                                       strict=True)])
    ratio_cu = np.mean([abs(s.ecudy) / abs(r.ecudy) for s, r in zip(t4 + t5, TABLE4 + TABLE5,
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
    timings["disagreement"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ 8. calibration
    t0 = time.perf_counter()
    say("calibration of friction, pilot line and volumes against Tables 4-5")
    cal = calibrate(backend=cfg.backend, max_nfev=8 if cfg.quick else 40,
                    progress=lambda s: say(s))
    rep.h2("8. Calibration against Tables 4-5 (least squares, one row held out)", "calibration")
    rep.table(["assumed parameter", "default", "fitted", "std. error"],
              [[k, fmt(DEFAULTS[k]), fmt(cal.values[k]), fmt(cal.stderr[k])]
               for k in cal.values], classes=["assumed", "assumed", "sim", "sim"])
    rows_all = TABLE4 + TABLE5
    held = {id(r) for r in cal.holdout_rows}
    rep.table(["row", "condition", "paper %E_ss", "default %E_ss", "calibrated %E_ss",
               "paper E_CUDY [L]", "default |E_CUDY| [L]", "calibrated |E_CUDY| [L]", "use"],
              [[r.source, f"dP_fixed {r.dP_fixed / 1e3:g} kPa, dP_L {r.dP_L / 1e3:g} kPa",
                fmt(r.ess_percent), fmt(b.ess_percent), fmt(a.ess_percent), fmt(r.ecudy_L),
                fmt(abs(b.ecudy) * 1e3), fmt(abs(a.ecudy) * 1e3),
                "HELD OUT (prediction)" if id(r) in held else "fitted"]
               for r, b, a in zip(rows_all, cal.before, cal.after, strict=True)],
              left_cols=2, classes=["", "", "paper", "sim", "sim", "paper", "sim", "sim", ""])
    rep.p(f"least_squares on %E_ss (sigma 0.1 %): {cal.nfev} evaluations, final cost "
          f"{fmt(cal.cost)}, {cal.message}. A standard error of 'n/a' marks a parameter "
          "at its bound; a standard error larger than the value marks a parameter the five "
          "fitted rows cannot identify. E_CUDY is shown, not fitted (its printed unit is "
          "doubtful, Section 7).")
    timings["calibration"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ provenance
    timings["total"] = time.perf_counter() - t_all
    rep.h2("9. Provenance", "provenance")
    vers = _versions()
    rep.table(["component", "version"], [[k, v] for k, v in vers.items()],
              classes=["", ""], left_cols=2)
    conf = {"quick": cfg.quick, "backend": cfg.backend, "seed": cfg.seed,
            "optimisation_budget_per_algorithm": cfg.optimisation_budget(),
            "workers": cfg.workers or "all cores", "design": design.to_dict()}
    rep.raw(f"<details><summary>configuration (JSON)</summary><pre>"
            f"{json.dumps(conf, indent=1, default=str)}</pre></details>")
    rep.table(["section", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in timings.items()])
    path = rep.write(out / "report.html")
    table4 = [_row_dict(r, s, "dp_fixed") for r, s in zip(TABLE4, t4, strict=True)]
    table5 = [_row_dict(r, s, "dp_l") for r, s in zip(TABLE5, t5, strict=True)]
    result = ReproduceResult(
        report=path, table4=table4, table5=table5, trends=trends,
        calibration={"values": cal.values, "stderr": cal.stderr,
                     "holdout": [r.source + f" dP_L {r.dP_L:g}" for r in cal.holdout_rows]},
        optimisation=opt_d, hoq=hoq_d, timings=timings)
    (out / "reproduce.json").write_text(json.dumps(_jsonable(result.to_dict()), indent=1))
    say(f"wrote {path} in {timings['total']:.0f} s")
    return result


def _jsonable(x):
    from flowdivider.cli._common import jsonable

    return jsonable(x)


def _rig_table(rep: Report, title: str, label: str, conds, sims) -> None:
    rows_src = TABLE4 if label.startswith("dP_fixed") else TABLE5
    rep.p(title)
    rep.table([label, "paper %E_ss", "simulated %E_ss", "difference", "paper E_CUDY [L]",
               "simulated E_CUDY [L]", "settled"],
              [[f"{c / 1e3:g}", fmt(r.ess_percent), fmt(s.ess_percent),
                fmt(s.ess_percent - r.ess_percent), fmt(r.ecudy_L), fmt(s.ecudy * 1e3),
                "yes" if s.steady else "no"]
               for c, r, s in zip(conds, rows_src, sims, strict=True)],
              classes=["", "paper", "sim", "sim", "paper", "sim", "sim"])


def _house_of_quality_section(rep: Report, design: ValveDesign, cfg: ReproduceConfig,
                              figs: Path) -> dict:
    from flowdivider.plots.hoq_plots import plot_hoq
    from flowdivider.studies.sensitivity import house_of_quality

    rep.h2("4. House of Quality beside the paper's Table 1", "hoq")
    hoq = house_of_quality(design, method="oat", backend=cfg.backend, workers=cfg.workers)
    rep.figure(plot_hoq(hoq, figs / "hoq.png"),
               "Computed House of Quality (one-at-a-time, +-10 %) beside the paper's Table 1.")
    d = hoq.to_dict()
    rep.raw(f"<pre>{hoq.to_text()}</pre>")
    ag = d.get("agreement", {})
    rep.p("Agreement with Table 1: " + ", ".join(f"{k} = {fmt(v)}" for k, v in ag.items()
                                                 if isinstance(v, (int, float))), "sim")
    return d


def _optimisation_section(rep: Report, cfg: ReproduceConfig, out: Path, figs: Path) -> dict:
    from flowdivider.plots.optimize_plots import plot_convergence, plot_pareto
    from flowdivider.studies.objectives import DEFAULT_BOUNDS, DEFAULT_GOALS, DEFAULT_WEIGHTS
    from flowdivider.studies.valve_optimization import optimize_valve

    rep.h2("5. Goal-attainment optimisation (Eq. 15): GA and Complex-RF side by side",
           "optimisation")
    names = tuple(DEFAULT_BOUNDS)
    bounds = [DEFAULT_BOUNDS[n] for n in names]
    budget = cfg.optimisation_budget()
    res = optimize_valve(algorithm="both", names=names, backend=cfg.backend, budget=budget,
                         seed=cfg.seed, workers=cfg.workers or (1 if cfg.quick else None),
                         out=out / "optimisation", pareto_budget=budget)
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
