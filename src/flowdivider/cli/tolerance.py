"""``flowdivider tolerance``: a manufacturing-tolerance Monte Carlo of a design.

::

    flowdivider tolerance [--samples N] [--seed S] [--tol NAME=+-VALUE ...] [--no-default-tol]
                          [--dist normal|uniform] [--goal OBJ=VALUE ...] [--design FILE]
                          [--set NAME=VALUE ...] [--phi-frac F] [--temperature C]
                          [--backend fast|scipy] [--no-static] [--out DIR] [--json]

JSON keys: ``samples``, ``failed``, ``metrics`` (name -> ``mean``, ``std``, ``p05``,
``p50``, ``p95``, ...), ``yield_percent``, ``drivers`` and the rest of
:meth:`flowdivider.studies.tolerance.ToleranceStudy.to_dict`; ``files`` lists what was
written.  With ``--out DIR``: ``tolerance.json``, ``samples.csv`` (one row per part:
its field values, metrics and status) and ``tolerance.png`` (histograms).
"""

from __future__ import annotations

import argparse
import difflib
import math
import re
from pathlib import Path

from flowdivider.cli._common import (
    add_design_args,
    fraction,
    load_design,
    quantity,
    seed,
    table,
    write_json,
)
from flowdivider.errors import ParameterError

#: ``+-VALUE`` or ``±VALUE``, the band's half-width
_BAND = re.compile(r"^\s*(?:\+-|\+/-|±)\s*(.+?)\s*$")
#: a percentage: ``10%``, ``10 %``, ``10percent``
_PERCENT = re.compile(r"^([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(?:%|percent)$")
#: display units of the text table (SI unit -> factor, shown unit)
_DISPLAY = {"%": (1.0, "%"), "m^3": (1e-6, "mL"), "Pa": (1e6, "MPa"), "s": (1.0, "s")}
#: display units of the tolerance bands (field unit -> factor, shown unit)
_FIELD_DISPLAY = {"m": (1e-6, "um"), "rad": (math.pi / 180.0, "deg"), "-": (0.01, "%")}
#: metrics shown in the text table, in order
_SHOWN = ("ess_percent", "error_percent", "ess_static_percent", "error_static_percent",
          "ess_run_percent", "dynamic_error", "settling_time", "pressure_loss")
#: goal objective -> (unit dimension of a --goal value, SI unit shown)
_GOAL_UNITS = {"steady_state_error": (None, "%"), "dynamic_error": ("volume", "m^3"),
               "pressure_loss": ("pressure", "Pa")}


def _samples(text: str) -> int:
    from flowdivider.studies.tolerance import MAX_SAMPLES, MIN_SAMPLES

    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not MIN_SAMPLES <= v <= MAX_SAMPLES:
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the accepted range [{MIN_SAMPLES}, {MAX_SAMPLES}]")
    return v


def register(subparsers, parents) -> None:
    from flowdivider.studies.tolerance import DEFAULT_TOLERANCES, DISTRIBUTIONS

    defaults = ", ".join(f"{k}=+-{_band_text(k, t.band)}" for k, t in DEFAULT_TOLERANCES.items())
    p = subparsers.add_parser(
        "tolerance", parents=parents,
        help="manufacturing tolerances: Monte Carlo of the valve as built",
        description="Draw parts within their manufacturing tolerances (Latin hypercube, "
                    "seeded), run each through the standard test on the batch path and "
                    "solve its friction-free steady state; report the spread of the "
                    "metrics, the yield against the goals and which tolerance drives "
                    "the spread.")
    p.add_argument("--samples", type=_samples, default=200, metavar="N",
                   help="parts drawn (default 200; 2 to 20000)")
    p.add_argument("--seed", type=seed, default=1, metavar="S",
                   help="seed of the sample (default 1): the same seed gives the same parts")
    p.add_argument("--tol", action="append", default=[], metavar="NAME=+-VALUE",
                   help="tolerance band of a design parameter: +-VALUE (or ±VALUE) in SI, "
                        "with a unit of its dimension (ddelta_1=+-1um, dphi_2=+-0.5deg) or "
                        "as a percentage of its nominal value (delta=+-10%%; for a "
                        "dimensionless parameter of nominal 0, such as dA_o, the "
                        "percentage is the value itself); overrides the default of that "
                        f"parameter; repeatable.  Defaults: {defaults}")
    p.add_argument("--no-default-tol", action="store_true",
                   help="start from no tolerance: only the --tol given vary")
    p.add_argument("--dist", choices=DISTRIBUTIONS, default="normal",
                   help="distribution over each band: normal, the band 3 sigma, truncated "
                        "at the band (default); uniform over the band")
    p.add_argument("--goal", action="append", default=[], metavar="OBJ=VALUE",
                   help="goal of the yield: steady_state_error [%%, a number: 0.05], "
                        "dynamic_error [m^3, or 5mL], pressure_loss [Pa, or 50bar] "
                        "(defaults: the optimisation's goals)")
    add_design_args(p)
    p.add_argument("--phi-frac", type=fraction(), metavar="F",
                   help="spool angle phi/phi0 of the standard test, in (0, 1) (or 35%%; "
                        "default 0.5)")
    p.add_argument("--temperature", type=quantity("temperature"), metavar="C",
                   help="oil temperature [degC, or 313K] (default 40)")
    p.add_argument("--backend", default="fast", metavar="NAME", help="fast (default) or scipy")
    p.add_argument("--no-static", action="store_true",
                   help="skip each part's friction-free static solve (about 9 ms a part, "
                        "more than its run on the fast path); its metrics are then empty")
    p.add_argument("--out", metavar="DIR",
                   help="write tolerance.json, samples.csv and tolerance.png here")
    p.set_defaults(func=run)


def _band_text(name: str, band: float) -> str:
    """A default band in its field's unit for the help text (1e-06 m -> 1um)."""
    from flowdivider.design import ValveDesign

    unit = ValveDesign.field_info()[name]["unit"]
    if unit == "m":
        return f"{band * 1e6:g}um" if band < 1e-4 else f"{band * 1e3:g}mm"
    if unit == "rad":
        return f"{math.degrees(band):g}deg"
    if unit == "-":
        return f"{100 * band:g}%%"
    return f"{band:g}{unit}"


def parse_tolerance(item: str, design) -> tuple[str, object]:
    """``NAME=+-VALUE`` -> ``(name, Tolerance)``; ParameterError naming ``--tol``."""
    from flowdivider.design import ValveDesign
    from flowdivider.studies.tolerance import Tolerance
    from flowdivider.units import METADATA_DIMENSIONS, parse_quantity

    name, sep, rest = item.partition("=")
    name = name.strip()
    band = _BAND.match(rest) if sep else None
    if not sep or band is None:
        raise ParameterError(f"--tol {item!r} must have the form NAME=+-VALUE (or "
                             "NAME=±VALUE), such as ddelta_1=+-1um or delta=+-10%")
    info = ValveDesign.field_info()
    if name not in info:
        close = difflib.get_close_matches(name, list(info), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ParameterError(f"--tol {item!r}: unknown design parameter {name!r}{hint}")
    text = band.group(1)
    unit = info[name]["unit"]
    nominal = float(getattr(design, name))
    pct = _PERCENT.match(text)
    if pct:
        value = float(pct.group(1)) / 100.0
        relative = nominal != 0.0
        if not relative and unit != "-":
            raise ParameterError(
                f"--tol {item!r}: a percentage is of the nominal value, and {name}'s is 0; "
                f"give the band with a unit of {name}'s dimension ({unit})")
    else:
        value = parse_quantity(text, METADATA_DIMENSIONS[unit], f"--tol {name}")
        relative = False
    if not math.isfinite(value) or value < 0.0:
        raise ParameterError(f"--tol {item!r}: the band must be a finite number >= 0 (a "
                             "+- half-width)")
    return name, Tolerance(value, relative=relative)


def _goals(items: list[str]) -> dict[str, float]:
    from flowdivider.units import parse_quantity

    out: dict[str, float] = {}
    for it in items:
        k, sep, v = (s.strip() for s in it.partition("="))
        if not sep or not v:
            raise ParameterError(f"--goal {it!r} must have the form OBJ=VALUE")
        if k not in _GOAL_UNITS:
            raise ParameterError(f"--goal {it!r}: unknown objective {k!r}; known: "
                                 f"{', '.join(_GOAL_UNITS)}")
        dim = _GOAL_UNITS[k][0]
        if dim is None:
            try:
                g = float(v)
            except ValueError:
                raise ParameterError(f"--goal {it!r}: {k} is a number in percent points "
                                     "(0.05 for 0.05 %)") from None
        else:
            g = parse_quantity(v, dim, f"--goal {k}")
        if not (math.isfinite(g) and g > 0.0):
            raise ParameterError(f"--goal {it!r} must be a finite number > 0")
        out[k] = g
    return out


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.scenarios.named import standard_test
    from flowdivider.simulation import BACKENDS
    from flowdivider.studies.tolerance import DEFAULT_TOLERANCES, tolerance_study

    if args.backend not in BACKENDS:
        raise ParameterError(f"--backend {args.backend!r} is not one of {', '.join(BACKENDS)}")
    design = load_design(args)
    tols = {} if args.no_default_tol else dict(DEFAULT_TOLERANCES)
    given: set[str] = set()
    for item in args.tol:
        name, tol = parse_tolerance(item, design)
        if name in given:
            raise ParameterError(f"--tol {name} given twice; keep one")
        given.add(name)
        tols[name] = tol
    goals = _goals(args.goal)
    opts = {} if args.phi_frac is None else {"phi_frac": args.phi_frac}
    try:
        study = tolerance_study(design, tols, args.samples, args.seed, standard_test(**opts),
                                goals, args.backend, dist=args.dist,
                                temperature=args.temperature, static=not args.no_static)
    except ParameterError as e:
        raise ParameterError(_flag_words(str(e))) from None
    result = study.to_dict()
    text = _text(study, result)
    files: list[str] = []
    if args.out:
        from flowdivider.files import write_text
        from flowdivider.plots.tolerance_plots import plot_tolerance

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        files.append(str(write_text(out / "samples.csv", samples_csv(study))))
        files.append(str(plot_tolerance(study, out / "tolerance.png")))
        files.append(str(out / "tolerance.json"))
        result["files"] = files
        write_json(out / "tolerance.json", result)
        text += "\nwrote " + ", ".join(files)
    else:
        result["files"] = files
    return result, text


def _flag_words(message: str) -> str:
    """The library's argument words in a message -> the command line's flags."""
    return re.sub(r"^tolerance (\w+) = ", r"--tol \1: ", message)


def samples_csv(study) -> str:
    """One row per part: ``sample``, the toleranced fields' values, every metric (SI,
    empty where missing), ``stable``, ``meets_goals`` and ``status``."""
    import numpy as np

    from flowdivider.studies.tolerance import METRICS

    status = {f["sample"]: f"{f['stage']}: {f['message']}" for f in study.failures}
    good = study.good
    head = ["sample", *study.names, *METRICS, "stable", "meets_goals", "status"]
    lines = [",".join(head)]
    for i in range(study.samples):
        vals = [f"{v:.10g}" for v in study.X[i]]
        vals += ["" if not np.isfinite(study.values[k][i]) else f"{study.values[k][i]:.10g}"
                 for k in METRICS]
        msg = status.get(i, "ok").replace('"', "'")
        vals += [str(bool(study.stable[i])).lower(), str(bool(good[i])).lower(), f'"{msg}"']
        lines.append(",".join([str(i), *vals]))
    return "\n".join(lines) + "\n"


def _fmt(v, unit: str) -> str:
    if v is None:
        return "-"
    f, _ = _DISPLAY.get(unit, (1.0, unit))
    return f"{v / f:.4g}"


def _text(study, result: dict) -> str:
    from flowdivider.studies.tolerance import GOAL_METRICS, METRICS

    tol = result["tolerances"]
    dist = ("normal, band = 3 sigma, truncated at the band" if study.distribution == "normal"
            else "uniform over the band")
    lines = [f"manufacturing tolerances: {study.samples} parts (Latin hypercube, seed "
             f"{study.seed}; {dist}), {study.scenario} test, {study.backend} backend",
             ""]
    rows = []
    for n, t in tol.items():
        f, unit = _FIELD_DISPLAY.get(t["unit"], (1.0, t["unit"]))
        rows.append([n, f"{t['nominal'] / f:.4g}", f"+-{t['band'] / f:.4g}", unit,
                     t["source"].split(":")[0]])
    lines.append(table(rows, ["tolerance", "nominal", "band", "unit", "source"])
                 + "\n  (sources in full: --json, key tolerances)"
                 if rows else "no tolerance: every part is the nominal design")
    lines.append("")
    stats = result["metrics"]
    rows = []
    for k in _SHOWN:
        s = stats[k]
        unit = _DISPLAY.get(METRICS[k][0], (1.0, METRICS[k][0]))[1]
        rows.append([k, unit, *(_fmt(s[c], s["unit"]) for c in
                                ("nominal", "mean", "std", "p05", "p50", "p95"))])
    lines.append(table(rows, ["metric", "unit", "nominal", "mean", "std", "p05", "p50", "p95"]))
    lines.append("  ess: %E_ss (Eq. 8) after the step against the nominal split; static: "
                 "friction free at PL_nom;")
    lines.append("  error: signed (> 0: branch 1 gets more); ess_run: Eq. 8 as simulate "
                 "reports it (the same split)")
    lines.append("")
    lines.append(f"failed: {study.failed} of {study.samples}"
                 + (f" (the static solve failed for {study.static_failed} parts)"
                    if study.static_failed else ""))
    for reason, count in list(result["failure_reasons"].items())[:5]:
        lines.append(f"  {count} x {result['failure_examples'].get(reason, reason)}"
                     + (" (the first; the others alike)" if count > 1 else ""))
    goals = result["goals"]
    passes = result["goal_pass_percent"]
    parts = []
    for g, v in goals.items():
        unit = METRICS[GOAL_METRICS[g]][0]
        f, shown = _DISPLAY.get(unit, (1.0, unit))
        parts.append(f"{g} <= {v / f:g} {shown}: {passes[g]:.1f} %")
    parts.append(f"stable: {passes['stability']:.1f} %")
    lines.append(f"yield: {result['yield_percent']:.1f} % +- "
                 f"{result['yield_stderr_percent']:.1f} (every goal and stable; "
                 + "; ".join(parts) + ")")
    missed = [k for k, v in result["nominal_meets"].items() if k != "every_goal" and not v]
    if missed:
        lines.append(f"  the nominal design itself misses {', '.join(missed)}: set the "
                     "goals the part must meet with --goal")
    lines.append("")
    floor = result["driver_method"]["driver_threshold"]
    alpha = result["driver_method"]["driver_alpha"]
    if not (floor is not None and math.isfinite(floor)):
        lines.append(f"drivers: too few parts ({study.samples - study.failed}) for a "
                     "variance share; give --samples 30 or more")
        return "\n".join(lines)
    lines.append("drivers (first-order variance share S1, Spearman rho; shown when S1 "
                 f"exceeds {floor:.2f}, an F test at {100 * alpha:g} %):")
    rows = []
    for k in _SHOWN:
        ranked = [d for d in result["drivers"][k] if d["first_order"] is not None]
        shown = [f"{d['name']} {d['first_order']:.2f}, bias removed "
                 f"{d['first_order_adjusted']:.2f} ({_rho(d['spearman'])})"
                 for d in ranked if d["first_order"] > floor][:3]
        rows.append([k, ", ".join(shown) or "none significant"])
    lines.append(table(rows, ["metric", "drivers"]))
    return "\n".join(lines)


def _rho(v) -> str:
    return "rho -" if v is None else f"rho {v:+.2f}"
