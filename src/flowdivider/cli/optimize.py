"""``flowdivider optimize``: goal-attainment optimisation of a design (paper Eq. 15)."""

from __future__ import annotations

import argparse
from pathlib import Path

from flowdivider.cli._common import add_design_args, finite_float, load_design, positive_int


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = sub.add_parser("optimize", parents=parents,
                       help="goal-attainment optimisation (GA, Complex-RF or both)",
                       description="Minimise the paper's Eq. 15 (max |lambda|) over the "
                                   "design parameters with a GA, Complex-RF, or both side "
                                   "by side; every evaluation is logged under --out.")
    p.add_argument("--algorithm", default="both", metavar="NAME", help="ga, complex or both")
    p.add_argument("--budget", type=int, default=400, metavar="N",
                   help="evaluations per algorithm (default 400)")
    p.add_argument("--seed", type=int, default=1, metavar="S")
    p.add_argument("--workers", type=int, metavar="W",
                   help="worker processes (default: all local cores; more than the cores "
                        "are capped, with a warning)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (the "
                        "scheduler runs pickled code: use only a trusted one on a private "
                        "network)")
    p.add_argument("--scheduler-timeout", type=finite_float, default=None, metavar="S",
                   help="overall deadline for connecting to and hearing from --scheduler "
                        "[s] (default 30); then exit status 1")
    p.add_argument("--out", metavar="DIR", help="run directory: log, config, results, plots")
    p.add_argument("--resume", action="store_true",
                   help="continue the run logged in --out without re-evaluating")
    p.add_argument("--params", metavar="NAMES", default="r,b,dPt,PoPt,Fo",
                   help="comma-separated parameters to optimise (default: Table 2's)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="override the default bounds (SI); repeatable")
    p.add_argument("--goal", action="append", default=[], metavar="OBJ=VALUE",
                   help="goal F*: steady_state_error [%%], dynamic_error [m^3], "
                        "pressure_loss [Pa]")
    p.add_argument("--weight", action="append", default=[], metavar="OBJ=VALUE")
    p.add_argument("--form", default="absolute", metavar="FORM",
                   help="absolute (paper: max |lambda|) or signed (fgoalattain)")
    p.add_argument("--scenario", default="standard", metavar="NAME")
    p.add_argument("--temperature", type=finite_float, default=40.0, metavar="C",
                   help="oil temperature of every run [degC], in [-30, 120] (default 40; "
                        "the designs stay sized at 40 degC; part of the run's "
                        "configuration, so --resume at another temperature is refused)")
    p.add_argument("--backend", default="fast", metavar="NAME")
    p.add_argument("--pareto", type=positive_int, default=None, metavar="N",
                   help="also run NSGA-II with N evaluations for the Pareto front")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True,
                   help="progress on stderr (default on)")
    add_design_args(p)
    p.set_defaults(func=run)


def _pairs(items: list[str], what: str) -> dict[str, float]:
    from flowdivider.errors import ParameterError

    out = {}
    for it in items:
        k, sep, v = it.partition("=")
        try:
            out[k] = float(v)
        except ValueError:
            raise ParameterError(f"--{what} {it!r}: expected NAME=NUMBER") from None
        if not sep:
            raise ParameterError(f"--{what} {it!r}: expected NAME=NUMBER")
    return out


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.errors import ParameterError
    from flowdivider.optimize.checks import cap_workers
    from flowdivider.scenarios.scenario import SCENARIO_NAMES
    from flowdivider.simulation import BACKENDS
    from flowdivider.studies.valve_optimization import ALGORITHMS, check_box, parse_bounds

    if args.algorithm not in ALGORITHMS:
        raise ParameterError(f"--algorithm {args.algorithm!r} is not one of "
                             f"{', '.join(ALGORITHMS)}")
    if args.budget <= 0:
        raise ParameterError(f"--budget {args.budget} must be a whole number >= 1")
    if args.workers is not None and args.workers <= 0:
        raise ParameterError(f"--workers {args.workers} must be a whole number >= 1")
    if args.scheduler_timeout is not None and not args.scheduler_timeout > 0:
        raise ParameterError(f"--scheduler-timeout {args.scheduler_timeout:g} must be a "
                             "number of seconds > 0")
    if args.backend not in BACKENDS:
        raise ParameterError(f"--backend {args.backend!r} is not one of {', '.join(BACKENDS)}")
    if args.scenario not in SCENARIO_NAMES:
        raise ParameterError(f"--scenario {args.scenario!r} is not one of "
                             f"{', '.join(SCENARIO_NAMES)}")
    if args.form not in ("absolute", "signed"):
        raise ParameterError(f"--form {args.form!r} is not one of absolute, signed")
    if args.resume and not args.out:
        raise ParameterError("--resume needs --out DIR (the run to continue)")
    names = tuple(n.strip() for n in args.params.split(",") if n.strip())
    base = load_design(args)
    unknown = [n for n in names if n not in base.names()]
    if unknown:
        raise ParameterError(f"--params: unknown parameter name(s) {', '.join(unknown)}")
    bounds = parse_bounds(args.bounds, names)
    check_box(names, bounds, base)  # before any work (and before the lock)
    workers = args.workers if args.scheduler else cap_workers(args.workers)
    with _locked(args.out):  # the run, its result and its plots
        res = _run(args, names, bounds, base, workers)
    d = res.to_dict()
    lines = [f"goal-attainment optimisation ({args.algorithm}, {res.evaluations} evaluations, "
             f"oil {res.config['temperature']:g} degC)",
             f"{'parameter':10s} {'start':>12s} {'best':>12s}"]
    for n in names:
        lines.append(f"{n:10s} {res.start[n]:12.5g} {res.best[n]:12.5g}")
    lines.append(f"max |lambda|: start {res.start_max_abs_lambda:.4g} -> best "
                 f"{res.max_abs_lambda:.4g}")
    for k, v in res.objectives.items():
        lines.append(f"  {k:20s} {v:.4g}")
    return d, "\n".join(lines)


def _locked(out: str | None):
    import contextlib

    from flowdivider.optimize.runlog import RunLock

    return RunLock(out) if out else contextlib.nullcontext()


def _run(args: argparse.Namespace, names: tuple[str, ...], bounds: dict, base,
         workers: int | None):
    """The optimisation and, with --out, its plots."""
    from flowdivider.studies.valve_optimization import optimize_valve

    res = optimize_valve(algorithm=args.algorithm, names=names, bounds=bounds,
                         goals=_pairs(args.goal, "goal"), weights=_pairs(args.weight, "weight"),
                         form=args.form, base=base, scenario=args.scenario,
                         backend=args.backend, budget=args.budget, seed=args.seed,
                         workers=workers, scheduler=args.scheduler, out=args.out,
                         resume=args.resume, progress=args.progress,
                         pareto_budget=args.pareto or 0, temperature=args.temperature,
                         scheduler_timeout=args.scheduler_timeout)
    if args.out:
        out = Path(args.out)  # optimize_valve wrote valve_optimization.json there
        from flowdivider.plots.optimize_plots import plot_convergence, plot_pareto

        plot_convergence(res.runs, out / "convergence.png", names, [bounds[n] for n in names])
        if res.pareto is not None:
            g = res.config["goals"]
            mark = [res.objectives["steady_state_error"] / g["steady_state_error"],
                    res.objectives["dynamic_error"] / g["dynamic_error"],
                    res.objectives["pressure_loss"] / g["pressure_loss"]]
            plot_pareto(res.pareto, out / "pareto.png", mark=mark)
    return res
