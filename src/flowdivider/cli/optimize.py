"""``flowdivider optimize``: goal-attainment optimisation of a design (paper Eq. 15).

On stderr (with ``--progress``, the default) the total budget is stated before any
work; the text output gives the objectives with their units and the winning
algorithm; a Ctrl-C ends with one line giving the command that resumes the run
(:func:`interrupt_message`, used by :func:`flowdivider.cli.main.main`).  Messages of
the library that name its Python arguments (``out = ...``, ``resume=True``) are
re-worded with the flags (:func:`flag_names`).
"""

from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
from pathlib import Path

from flowdivider.cli._common import (
    add_design_args,
    load_design,
    positive_int,
    quantity,
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = sub.add_parser("optimize", parents=parents,
                       help="goal-attainment optimisation (GA, Complex-RF or both)",
                       description="Minimise the paper's Eq. 15 (max |lambda|) over the "
                                   "design parameters with a GA, Complex-RF, or both side "
                                   "by side; every evaluation is logged under --out.")
    p.add_argument("--algorithm", default="both", metavar="NAME", help="ga, complex or both")
    p.add_argument("--budget", type=int, default=400, metavar="N",
                   help="evaluations per algorithm (default 400; --algorithm both "
                        "runs two, so twice the budget in total)")
    p.add_argument("--seed", type=int, default=1, metavar="S")
    p.add_argument("--workers", type=int, metavar="W",
                   help="worker processes for --backend scipy (default: all local cores; "
                        "more than the cores are capped, with a warning); the fast backend "
                        "evaluates each round's designs as one batch on threads in this "
                        "process, whatever W (the same results)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (the "
                        "scheduler runs pickled code: use only a trusted one on a private "
                        "network)")
    p.add_argument("--scheduler-timeout", type=quantity("time", positive=True), default=None,
                   metavar="S",
                   help="overall deadline for connecting to and hearing from --scheduler "
                        "[s] (default 30); then exit status 1")
    p.add_argument("--out", metavar="DIR", help="run directory: log, config, results, plots")
    p.add_argument("--resume", action="store_true",
                   help="continue the run logged in --out without re-evaluating")
    p.add_argument("--params", metavar="NAMES", default="r,b,dPt,PoPt,Fo",
                   help="comma-separated parameters to optimise (default: Table 2's)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="override the default bounds: SI, or each bound with a unit of "
                        "the parameter's dimension (r=10mm:20mm, dPt=5bar:1.2MPa); "
                        "repeatable")
    p.add_argument("--goal", action="append", default=[], metavar="OBJ=VALUE",
                   help="goal F*: steady_state_error [%%, e.g. 1 or 1%%], dynamic_error "
                        "[m^3, or 2.4mL], pressure_loss [Pa, or 15bar]")
    p.add_argument("--weight", action="append", default=[], metavar="OBJ=VALUE")
    p.add_argument("--form", default="absolute", metavar="FORM",
                   help="absolute (paper: max |lambda|) or signed (fgoalattain)")
    p.add_argument("--scenario", default="standard", metavar="NAME")
    p.add_argument("--temperature", type=quantity("temperature"), default=40.0, metavar="C",
                   help="oil temperature of every run [degC], in [-30, 120] (default 40; "
                        "the designs stay sized at 40 degC; part of the run's "
                        "configuration, so --resume at another temperature is refused)")
    p.add_argument("--backend", default="fast", metavar="NAME")
    p.add_argument("--pareto", type=positive_int, default=None, metavar="N",
                   help="also run NSGA-II with N evaluations for the Pareto front")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True,
                   help="progress on stderr (default on)")
    add_design_args(p)
    p.set_defaults(func=run, on_interrupt=interrupt_message)


def bounds_in_si(items: list[str]) -> tuple[list[str], dict[str, str]]:
    """``--bounds NAME=LO:HI`` items with each bound that carries a unit converted to SI
    (:func:`flowdivider.units.parse_quantity` with the dimension of the parameter's
    unit), and a map converted item -> item as typed (to put the user's words back into
    a message).  A unit of the wrong dimension is refused naming the bound and the
    expected dimension; anything else is left to ``parse_bounds`` to judge."""
    from flowdivider.design import ValveDesign
    from flowdivider.errors import ParameterError
    from flowdivider.units import DIMENSIONS, METADATA_DIMENSIONS, has_unit, is_quantity

    info = ValveDesign.field_info()
    out: list[str] = []
    typed: dict[str, str] = {}
    for item in items:
        name, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        dim = METADATA_DIMENSIONS.get(info[name]["unit"]) if name in info else None
        if not (sep and sep2 and dim) or not (has_unit(lo) or has_unit(hi)):
            out.append(item)
            continue
        for v in (lo, hi):
            if has_unit(v) and not is_quantity(v):
                _, _, examples, noun = DIMENSIONS[dim]
                raise ParameterError(f"--bounds {item!r}: LOW and HIGH must be numbers, "
                                     f"SI or with a unit ({name} is {noun}: {examples})")
        vals = [_si(v, dim, f"--bounds {name} {which}")
                for v, which in ((lo, "LOW"), (hi, "HIGH"))]
        si = f"{name}={vals[0]}:{vals[1]}"
        out.append(si)
        typed[si] = item
    return out, typed


def _si(text: str, dimension: str, label: str) -> str:
    """One bound as SI text (``repr``, exact), unchanged when it is a bare number."""
    from flowdivider.units import has_unit, parse_quantity

    return repr(parse_quantity(text, dimension, label)) if has_unit(text) else text


def _parse_bounds(items: list[str], names: tuple[str, ...]) -> dict[str, tuple]:
    """``parse_bounds`` of the items in SI (:func:`bounds_in_si`); its messages name
    each item as it was typed."""
    from flowdivider.errors import ParameterError
    from flowdivider.studies.valve_optimization import parse_bounds

    si, typed = bounds_in_si(items)
    try:
        return parse_bounds(si, names)
    except ParameterError as e:
        msg = str(e)
        for conv, orig in typed.items():
            msg = msg.replace(repr(conv), repr(orig))
        raise ParameterError(msg) from None


#: the unit each goal may be given in (``--goal``): %E_ss in percent points (``1`` or
#: ``1%``), E_CUDY a volume (``2.4e-6`` or ``2.4mL``), the pressure loss a pressure
#: (``1.5e6`` or ``15bar``), the damping ratio a bare number
GOAL_DIMENSIONS = {"steady_state_error": "percent", "dynamic_error": "volume",
                   "pressure_loss": "pressure", "stability": "dimensionless"}


def _pairs(items: list[str], what: str) -> dict[str, float]:
    """``NAME=VALUE`` items as a dict; a ``--goal`` value may carry its objective's
    unit (:data:`GOAL_DIMENSIONS`), a ``--weight`` is a bare number."""
    from flowdivider.errors import ParameterError
    from flowdivider.units import has_unit, parse_quantity

    out = {}
    for it in items:
        k, sep, v = it.partition("=")
        if not sep:
            raise ParameterError(f"--{what} {it!r}: expected NAME=NUMBER")
        dim = GOAL_DIMENSIONS.get(k) if what == "goal" else None
        try:
            if dim is None or not has_unit(v):
                out[k] = float(v)
            elif dim == "percent":  # percent points: 1% is 1
                out[k] = 100.0 * parse_quantity(v, "dimensionless", f"--goal {k}")
            else:
                out[k] = parse_quantity(v, dim, f"--goal {k}")
        except ParameterError:
            raise
        except ValueError:
            raise ParameterError(f"--{what} {it!r}: expected NAME=NUMBER") from None
    return out


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.errors import ParameterError, SolverError
    from flowdivider.optimize.checks import cap_workers
    from flowdivider.scenarios.scenario import SCENARIO_NAMES
    from flowdivider.simulation import BACKENDS
    from flowdivider.studies.valve_optimization import ALGORITHMS, check_box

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
    bounds = _parse_bounds(args.bounds, names)
    check_box(names, bounds, base)  # before any work (and before the lock)
    _check_numbers(args)
    workers = args.workers if args.scheduler else cap_workers(args.workers)
    if args.progress:
        print(f"optimize: {budget_line(args.algorithm, args.budget, args.pareto or 0)}",
              file=sys.stderr, flush=True)
    try:
        with _locked(args.out):  # the run, its result and its plots
            res = _run(args, names, bounds, base, workers)
    except (ParameterError, SolverError) as e:  # the library's words -> the flags
        e.args = (flag_names(str(e)),)
        raise
    return res.to_dict(), _text(args, res, names)


#: display names of the algorithms
ALGORITHM_LABELS = {"complex": "Complex-RF", "ga": "GA"}


def budget_line(algorithm: str, budget: int, pareto: int = 0) -> str:
    """The evaluations a run will make, stated before it starts: ``budget`` is per
    algorithm, so ``both`` makes twice as many (and ``--pareto N`` N more)."""
    if algorithm == "both":
        text = (f"both algorithms (Complex-RF and GA), {budget} evaluations each: "
                f"{2 * budget} in total")
    else:
        text = f"{ALGORITHM_LABELS.get(algorithm, algorithm)}, {budget} evaluations"
    if pareto:
        total = (2 if algorithm == "both" else 1) * budget + pareto
        text += f", plus {pareto} for the NSGA-II Pareto front: {total} in total"
    return text


def _text(args: argparse.Namespace, res, names: tuple[str, ...]) -> str:
    """The human-readable result: parameters, max |lambda|, objectives with units, and
    which algorithm won."""
    lines = [f"goal-attainment optimisation ({args.algorithm}, {res.evaluations} evaluations, "
             f"oil {res.config['temperature']:g} degC)",
             f"{'parameter':10s} {'start':>12s} {'best':>12s}  unit"]
    from flowdivider.design import ValveDesign

    units = {k: v["unit"] for k, v in ValveDesign.field_info().items()}
    for n in names:
        lines.append(f"{n:10s} {res.start[n]:12.5g} {res.best[n]:12.5g}  {units.get(n, '')}")
    lines.append(f"max |lambda|: start {res.start_max_abs_lambda:.4g} -> best "
                 f"{res.max_abs_lambda:.4g}")
    lines.append("objectives of the best design:")
    lines += ["  " + line for line in objective_lines(res.objectives)]
    lines.append(winner_line(res.runs))
    return "\n".join(lines)


def objective_lines(objectives: dict[str, float]) -> list[str]:
    """One line per objective with its unit (SI, and engineering units beside)."""
    from flowdivider.units import MPA

    def num(v, scale: float = 1.0) -> str:
        return format(v / scale, ".4g") if v is not None and math.isfinite(v) else "n/a"

    o, lines = objectives, []
    if "steady_state_error" in o:
        lines.append(f"%E_ss (Eq. 8)          {num(o['steady_state_error'])} %")
    if "dynamic_error" in o:
        v = o["dynamic_error"]
        lines.append(f"|E_CUDY| (Eq. 12)      {num(v)} m^3 ({num(v, 1e-6)} mL)")
    if "pressure_loss" in o:
        v = o["pressure_loss"]
        lines.append(f"pressure loss          {num(v)} Pa ({num(v, MPA)} MPa)")
    if "stability" in o:
        lines.append(f"least damping ratio    {num(o['stability'])} [-]")
    return lines


def winner_line(runs: dict) -> str:
    """Which algorithm found the best design (the reported one), and by how much."""
    if not runs:
        return "no algorithm ran"
    if len(runs) == 1:
        (name, r), = runs.items()
        return (f"algorithm: {ALGORITHM_LABELS.get(name, name)} (max |lambda| {r.fun:.4g} "
                f"after {r.evaluations} evaluations)")
    ranked = sorted(runs.items(), key=lambda kv: kv[1].fun)  # stable: "complex" on a tie
    (w, rw), others = ranked[0], ranked[1:]
    rest = "; ".join(f"{ALGORITHM_LABELS.get(k, k)} {r.fun:.4g} after {r.evaluations}"
                     for k, r in others)
    if all(r.fun == rw.fun for _, r in others):
        return (f"winner: a tie at max |lambda| {rw.fun:.4g} ({rest}); "
                f"{ALGORITHM_LABELS.get(w, w)}'s design is reported")
    return (f"winner: {ALGORITHM_LABELS.get(w, w)} (max |lambda| {rw.fun:.4g} after "
            f"{rw.evaluations} evaluations; {rest})")


def _check_numbers(args: argparse.Namespace) -> None:
    """Refuse, before any work and in the flags' words, what the library would refuse
    later by its Python names: ``--seed`` below 0, a ``--goal`` or ``--weight`` on an
    unknown objective or not > 0, a ``--temperature`` outside the oil's range."""
    from flowdivider.analysis.linearization import check_temperature
    from flowdivider.errors import ParameterError
    from flowdivider.studies.objectives import GOAL_NAMES

    if args.seed < 0:
        raise ParameterError(f"--seed {args.seed} must be a whole number >= 0")
    for what in ("goal", "weight"):
        for k, v in _pairs(getattr(args, what), what).items():
            if k not in GOAL_NAMES:
                raise ParameterError(f"--{what} {k}={v:g}: unknown objective {k!r}; "
                                     f"known: {', '.join(GOAL_NAMES)}")
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"--{what} {k}={v:g} must be a finite number > 0")
    try:
        check_temperature(args.temperature)
    except ParameterError as e:
        raise ParameterError(f"--temperature: {e}") from None


#: the library's Python argument names in messages -> the flags that set them
_FLAG_WORDS = (
    (re.compile(r"\bresume ?= ?True\b"), "--resume"),
    (re.compile(r"\brequire_steady ?= ?False\b"), "--allow-unsteady"),
    (re.compile(r"(^|[\s(;])(out|scheduler|seed|budget|workers) = "), r"\1--\2 "),
    (re.compile(r"\bscheduler timeout = "), "--scheduler-timeout "),
)


def flag_names(message: str) -> str:
    """``message`` with the library's argument names replaced by the command line's
    flags (``out = 'x'`` -> ``--out 'x'``, ``resume=True`` -> ``--resume``)."""
    for pattern, repl in _FLAG_WORDS:
        message = pattern.sub(repl, message)
    return message.replace("--resume (--resume)", "--resume")


def interrupt_message(argv: list[str], args: argparse.Namespace | None = None) -> str:
    """The one line a Ctrl-C ends with: the exact command that resumes the run (the
    same arguments plus ``--resume``), or, without ``--out``, that nothing was kept."""
    out = getattr(args, "out", None)
    if not out:
        return ("interrupted; nothing was logged (no --out DIR), so the run cannot be "
                "resumed: run again with --out DIR to keep every evaluation")
    again = list(argv) if "--resume" in argv else [*argv, "--resume"]
    return (f"interrupted; every finished evaluation is logged in {out}; resume with: "
            f"flowdivider {shlex.join(again)}")


def _progress():
    """A progress line for the run (imported lazily, as every command's work)."""
    from flowdivider.optimize.progress import Progress

    class QuietOnInterrupt(Progress):
        """The optimisers' progress line, without its final "done" line when a Ctrl-C
        is unwinding the run (:func:`interrupt_message` ends it instead); after a
        completed run it starts counting afresh (the Pareto front's own run)."""

        def close(self) -> None:
            if isinstance(sys.exc_info()[1], KeyboardInterrupt):
                return
            super().close()
            Progress.__init__(self, interval=self.interval, stream=self.stream)

    return QuietOnInterrupt()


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
                         resume=args.resume,
                         progress=_progress() if args.progress else False,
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
