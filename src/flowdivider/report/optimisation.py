"""The optimisation section of the reproduction report: goal attainment (Eq. 15) with
GA and Complex-RF side by side, the NSGA-II Pareto front, the optimum beside Table 3.

Goals, weights and parameters are printed with their units (SI, engineering units
beside); the section states whether the quick budget has converged and whether the
optimum sits on a bound of the search box (:mod:`flowdivider.report.convergence`),
and what each optimised parameter trades against the others, read from the House of
Quality's sensitivity table (:func:`flowdivider.report.hoq.tradeoff_claims`).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from flowdivider import __version__
from flowdivider.design import ValveDesign
from flowdivider.errors import ParameterError
from flowdivider.files import jsonable, write_json
from flowdivider.plots.optimize_plots import ALGORITHM_LABELS
from flowdivider.report import convergence as conv
from flowdivider.report.claims import Claim, claim, join_words
from flowdivider.report.context import Context
from flowdivider.report.hoq import OBJECTIVE_LABELS, objective_value, tradeoff_claims
from flowdivider.report.html import Cell, Report
from flowdivider.report.numbers import fmt, fmt_paper, signed, with_unit

#: the reproduction's own record of what decided its optimisation run, in the run directory
STAMP_NAME = "reproduce_stamp.json"
#: what an optimisation run directory written by ``reproduce`` may hold (anything else
#: there is not ours, and is never deleted)
_RUN_FILES = ("config.json", "evaluations.jsonl", "result.json", "valve_optimization.json",
              "pareto", STAMP_NAME)
#: names of the section's tables (claims refer to them)
PARAMETER_TABLE, RUNS_TABLE = "optimum", "optimiser_runs"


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


def _run(ctx: Context, names: tuple[str, ...]):
    """The goal-attainment runs (resumed when an identical run is logged in ``out``)."""
    from flowdivider.studies.valve_optimization import optimize_valve

    cfg = ctx.cfg
    budget = cfg.optimisation_budget()
    run_dir = ctx.out / "optimisation"
    stamp = {"flowdivider": __version__, "algorithm": "both", "names": list(names),
             "backend": cfg.backend, "budget": budget, "pareto_budget": budget,
             "seed": cfg.seed, "design": repr(ValveDesign())}
    resume = prepare_run_dir(run_dir, stamp)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / STAMP_NAME, stamp)  # first: a killed rerun resumes too
    return optimize_valve(algorithm="both", names=names, backend=cfg.backend, budget=budget,
                          seed=cfg.seed, workers=cfg.workers or (1 if cfg.quick else None),
                          out=run_dir, pareto_budget=budget, resume=resume)


def optimisation_section(ctx: Context, hoq: Any = None) -> dict:
    """Goal attainment (Eq. 15) with GA and Complex-RF, the Pareto front, Table 3.

    ``hoq`` (the House of Quality section's result) gives the trade-off sentences; the
    return value is the JSON summary (interface keys ``best``, ``objectives``,
    ``lambda``, ``max_abs_lambda``, ``evaluations``, and ``convergence``).
    """
    from flowdivider.plots.optimize_plots import plot_convergence, plot_pareto
    from flowdivider.studies.objectives import DEFAULT_BOUNDS

    rep, figs = ctx.rep, ctx.figs
    rep.section("Goal-attainment optimisation (Eq. 15): GA and Complex-RF side by side",
                "optimisation")
    names = tuple(DEFAULT_BOUNDS)
    res = _run(ctx, names)
    bounds = {n: tuple(res.config.get("bounds", DEFAULT_BOUNDS)[n]) for n in names}
    rep.figure(plot_convergence(res.runs, figs / "convergence.png", names,
                                [bounds[n] for n in names]),
               "Convergence of each optimiser (best max |lambda| versus evaluations) and "
               "the best point's parameters, normalised to their bounds.")
    g = res.config["goals"]
    mark = [res.objectives[k] / g[k] for k in ("steady_state_error", "dynamic_error",
                                                 "pressure_loss")]
    rep.figure(plot_pareto(res.pareto, figs / "pareto.png", mark=mark),
               "NSGA-II Pareto front of the three goal objectives (each over its goal), "
               "the goal-attainment optimum marked.")
    _goals(ctx, res)
    check = conv.check_convergence(res.runs, names, bounds, ALGORITHM_LABELS)
    best_pos = conv.box_position([res.best[n] for n in names], names, bounds)
    _parameter_table(rep, res, names, bounds, best_pos)
    _runs_table(rep, check)
    _verdicts(rep, check, names, best_pos, bounds)
    why = ("Why the optimum differs from Table 3: the paper's goals, bounds and model "
           "details (friction, volumes, flow-force jet angle, groove depth) are not "
           "published, and Eq. 15's optimum moves with every one of them. What carries "
           "over is the direction of each parameter's effect, read at the Table 3 design "
           f"from the sensitivity table of {rep.ref('hoq')}:")
    trade = tradeoff_claims(hoq, names) if hoq is not None else []
    rep.p(why + " " + rep.claim(*trade) if trade else why.rstrip(":") + ".")
    return {"best": res.best, "objectives": res.objectives, "lambda": res.lambdas,
            "max_abs_lambda": res.max_abs_lambda,
            "table3_max_abs_lambda": res.start_max_abs_lambda,
            "evaluations": res.evaluations,
            "convergence": {"converged": check.converged, "reasons": list(check.reasons),
                            "spread": check.spread,
                            "at_bounds": [list(b) for b in conv.at_bounds(best_pos)]}}


def _goals(ctx: Context, res: Any) -> None:
    """The goals with units, their weights, and each objective of the Table 3 design
    and of the optimum with its lambda."""
    from flowdivider.studies.objectives import GOAL_NAMES, evaluate_design, goal_spec

    cfg, rep = ctx.cfg, ctx.rep
    goals, weights = res.config["goals"], res.config["weights"]
    form = res.config.get("form", "absolute")
    start = evaluate_design(ctx.design, backend=cfg.backend,
                            temperature=res.config.get("temperature"))
    spec = goal_spec(goals, weights, form)
    lam0 = spec.lambdas(start.vector()) if start.ok else [float("nan")] * len(GOAL_NAMES)
    stated = join_words([f"{OBJECTIVE_LABELS[k]} <= {goal_text(k, goals[k])}"
                         for k in GOAL_NAMES])
    w = join_words([f"{fmt_paper(weights[k])} ({OBJECTIVE_LABELS[k]})" for k in GOAL_NAMES])
    rep.p(f"Goals F* (assumed; the paper gives none): {stated}; importance weights "
          f"w from Table 2: {w}. "
          "Eq. 15: lambda_i = w_i (F_i - F_i*)/F_i*; "
          + ("the paper's absolute form minimises max |lambda_i|, so beating a goal also "
             "counts against a design." if form == "absolute" else
             "the signed form minimises max lambda_i (beating a goal is not penalised)."),
          "assumed")
    rows = []
    for k, l0 in zip(GOAL_NAMES, lam0, strict=True):
        rows.append([OBJECTIVE_LABELS[k], goal_text(k, goals[k]), fmt_paper(weights[k]),
                     objective_value(k, getattr(start, k)), signed(l0),
                     objective_value(k, res.objectives[k]), signed(res.lambdas[k])])
    rows.append(["max |lambda| (Eq. 15)", "-", "-", "-", fmt(res.start_max_abs_lambda), "-",
                 fmt(res.max_abs_lambda)])
    rep.table(["objective", "goal F*", "weight w", "Table 3 design", "lambda (Table 3)",
               "optimum (this run)", "lambda (optimum)"], rows, left_cols=1,
              classes=["", "assumed", "paper", "sim", "sim", "sim", "sim"], name="goals",
              title="Goals, and the objectives of the Table 3 design and of the optimum "
                    "(standard test)")


def goal_text(name: str, value: float) -> str:
    """A goal as configured (its own digits, not padded), with its unit."""
    from flowdivider.report.hoq import OBJECTIVE_UNITS
    from flowdivider.report.numbers import engineering

    unit = OBJECTIVE_UNITS[name]
    if unit == "%":
        return f"{value:g} %"
    eng = engineering(value, unit)
    return f"{eng[0]:g} {eng[1]} ({value:g} {unit})" if eng else f"{value:g} {unit}"


def _parameter_table(rep: Report, res: Any, names: tuple[str, ...], bounds: dict,
                     pos: dict[str, float]) -> None:
    """The optimised parameters with units: Table 3, the optimum, the box, and where
    in the box the optimum lies."""
    from flowdivider.studies.paperdata import TABLE3

    info = ValveDesign.field_info()
    edge = dict(conv.at_bounds(pos))
    rows = []
    for n in names:
        u = info[n]["unit"]
        rows.append([n, info[n]["description"], u, with_unit(TABLE3[n], u),
                     with_unit(res.best[n], u), with_unit(bounds[n][0], u),
                     with_unit(bounds[n][1], u), fmt(100 * pos[n]),
                     Cell(f"{edge[n]} bound", "bad") if n in edge else "-"])
    rep.table(["parameter", "meaning", "unit", "Table 3 (paper)", "optimum (this run)",
               "lower bound", "upper bound", "position in box [%]", "on a bound"], rows,
              left_cols=3, classes=["", "", "", "paper", "sim", "assumed", "assumed", "sim",
                                    ""], name=PARAMETER_TABLE,
              title="Optimised parameters (SI, engineering units in brackets)")


def _runs_table(rep: Report, check: conv.ConvergenceCheck) -> None:
    rows = [[ALGORITHM_LABELS.get(c.algorithm, c.algorithm), fmt(c.best), str(c.evaluations),
             c.status, fmt(100 * c.late_improvement),
             ", ".join(f"{n} ({b})" for n, b in c.at_bounds) or "-"] for c in check.runs]
    rep.table(["algorithm", "best max |lambda|", "evaluations", "stopped by",
               f"fall of the best in the last {100 * conv.TAIL_FRACTION:.0f} % [%]",
               "parameters on a bound"], rows, left_cols=1,
              classes=["", "sim", "sim", "sim", "sim", "sim"], name=RUNS_TABLE,
              title="The two optimisers on the same cost")


def _verdicts(rep: Report, check: conv.ConvergenceCheck, names: tuple[str, ...],
              pos: dict[str, float], bounds: dict) -> None:
    """Convergence and bounds, stated from the numbers (and recorded as claims)."""
    info = ValveDesign.field_info()
    pct = conv.BOUND_TOL * 100
    col = "position in box [%]"
    edge = dict(conv.at_bounds(pos))
    on: list[Claim] = []
    for i, n in enumerate(names):
        b = edge.get(n)
        text = ""
        if b:
            value = with_unit(bounds[n][0 if b == "lower" else 1], info[n]["unit"], si=False)
            text = (f"The optimum's {n} sits on its {b} bound ({value}): the search box, "
                    "not the valve, decided it.")
        on.append(claim(text, PARAMETER_TABLE, "at_edge", holds=b is not None, row=i,
                        column=col, tol=pct))
    if not edge:
        on[0] = claim(f"No parameter of the optimum lies within {pct:g} % of the box "
                      "width from a bound.", PARAMETER_TABLE, "at_edge", holds=False,
                      **on[0].args)
    rep.p(rep.claim(*on), "bad" if edge else "sim")
    rep.raw(f'<p class="{"note" if check.converged else "warn"}">' + _convergence_text(
        rep, check) + "</p>")


def _convergence_text(rep: Report, check: conv.ConvergenceCheck) -> str:
    from flowdivider.report.html import esc

    agree = claim(("The two optimisers agree" if check.agree else
                   "The two optimisers disagree") +
                  f" (best values {' and '.join(fmt(c.best) for c in check.runs)}; "
                  f"the criterion allows a spread of {100 * conv.AGREE_TOL:g} %).",
                  RUNS_TABLE, "agree", holds=check.agree, column="best max |lambda|",
                  rel=conv.AGREE_TOL, floor=conv.LAMBDA_FLOOR)
    late_col = f"fall of the best in the last {100 * conv.TAIL_FRACTION:.0f} % [%]"
    late = []
    for i, c in enumerate(check.runs):
        if c.status != "budget":
            continue
        lab = ALGORITHM_LABELS.get(c.algorithm, c.algorithm)
        did = "still fell" if c.improving else "did not fall"
        late.append(claim(f"{lab}'s best value {did} by more than "
                          f"{100 * conv.LATE_TOL:g} % in the last "
                          f"{100 * conv.TAIL_FRACTION:.0f} % of its budget.", RUNS_TABLE,
                          "above", holds=c.improving, row=i, column=late_col,
                          limit=100 * conv.LATE_TOL))
    head = ("<b>Converged</b> by the report's criterion." if check.converged else
            "<b>Not converged</b> with this budget.")
    tail = ("" if check.converged else " More evaluations (the full run, flowdivider "
            "reproduce without --quick, or a larger --budget) are needed before the "
            "optimum is read as the valve's.")
    return (f"{head} Criterion (flowdivider.report.convergence): converged when the two "
            f"optimisers' best values agree within {100 * conv.AGREE_TOL:g} % and no run "
            f"that spent its budget still improved by over {100 * conv.LATE_TOL:g} % in "
            f"its last {100 * conv.TAIL_FRACTION:.0f} %. "
            + esc(rep.claim(agree, *late)) + esc(tail))


__all__ = ["PARAMETER_TABLE", "RUNS_TABLE", "STAMP_NAME", "goal_text", "optimisation_section",
           "prepare_run_dir"]

