"""``flowdivider compare``: designs side by side through one scenario.

::

    flowdivider compare A.toml B.toml ... [--scenario NAME] [--set NAME=VALUE ...]
                        [--phi-frac F] [--qs Q] [--temperature C] [--backend NAME]
                        [--out DIR] [--json]

Each design file is loaded (a file that cannot be: exit 2 naming it), ``--set`` is
applied to every design, and :func:`flowdivider.studies.compare.compare_designs` runs
them all through the scenario.  The text is a table with one column per design (named
by its file's stem, made unique if repeated) and one row per quantity, with its unit;
the design parameters that differ close it.  JSON (SI): ``scenario``,
``scenario_options``, ``designs`` (list of ``{"name", "file", "metrics", "stable", ...}``,
:meth:`flowdivider.studies.compare.DesignResult.to_dict`) and ``differing_parameters``.
``--out DIR`` writes ``load_flows.png`` (every design's load flows on one figure, the
scenario and spool angle in its title) and ``comparison.json``.

An unstable design, or one that cannot be run, is a result of the comparison (exit 0,
its ``messages`` say what failed); only when no design can be run at all is the exit
status 1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flowdivider.cli._common import (
    check_input_file,
    fraction,
    quantity,
    table,
    write_json,
)
from flowdivider.errors import ParameterError
from flowdivider.units import LITRE, MM, MPA


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = sub.add_parser("compare", parents=parents,
                       help="designs side by side through one scenario",
                       description="Run several design files through one scenario and "
                                   "show their metrics, stability, pressure loss and "
                                   "stick band side by side.")
    p.add_argument("files", nargs="+", metavar="FILE.toml", help="design files (TOML)")
    p.add_argument("--scenario", default="standard", metavar="NAME",
                   help="standard (paper Sec. 4, default), rig (Sec. 5), ratio-step, sync "
                        "(two cylinders in step, its defaults)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="override a parameter of every design: SI, or with a unit "
                        "(r=13.3mm); repeatable")
    p.add_argument("--phi-frac", type=fraction("phi_frac"), metavar="F",
                   help="spool angle phi/phi0 of the scenario, in (0, 1), or 35%%")
    p.add_argument("--qs", type=quantity("flow", positive=True), metavar="Q",
                   help="source flow [m^3/s, or 60L/min] (default: the scenario's)")
    p.add_argument("--temperature", type=quantity("temperature"), metavar="C",
                   help="oil temperature of the runs [degC, or 313K] (default 40; it "
                        "never re-sizes a design)")
    p.add_argument("--backend", default="fast", metavar="NAME", help="fast (default) or scipy")
    p.add_argument("--out", metavar="DIR",
                   help="write load_flows.png and comparison.json here")
    # the options of simulate's scenario builder that compare does not offer
    p.set_defaults(func=run, path_kinds={"files": "input"}, t_end=None, dp_fixed=None,
                   dp_l=None, phi_frac_after=None)


def load_designs(files: list[str], assignments: list[str]) -> list[tuple[str, object]]:
    """``(file stem, design)`` per file, ``assignments`` (``--set``) applied to each.

    A file that cannot be read or parsed is a :class:`ParameterError` naming it.
    """
    from flowdivider.design import ValveDesign

    out = []
    for f in files:
        check_input_file(f, "design file")
        try:
            d = ValveDesign.from_toml(f)
        except ParameterError as e:  # InputFileError names the file; anything else too
            msg = str(e)
            raise ParameterError(msg if repr(f) in msg or f in msg else f"{f}: {msg}") from None
        out.append((Path(f).stem, d.with_overrides(assignments)))
    return out


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.cli.simulate import build_scenario
    from flowdivider.scenarios.scenario import SCENARIO_NAMES
    from flowdivider.simulation import BACKENDS
    from flowdivider.studies.compare import compare_designs

    if args.backend not in BACKENDS:
        raise ParameterError(f"--backend {args.backend!r} is not one of {', '.join(BACKENDS)}")
    if args.scenario not in SCENARIO_NAMES:
        raise ParameterError(f"--scenario {args.scenario!r} is not one of "
                             f"{', '.join(SCENARIO_NAMES)}")
    designs = load_designs(list(args.files), args.set)
    scenario = build_scenario(args)
    cmp = compare_designs(designs, scenario, backend=args.backend,
                          keep_series=bool(args.out))
    result = cmp.to_dict()
    for d, f in zip(result["designs"], args.files, strict=True):
        d["file"] = f
    lines = _text(cmp)
    if args.out:
        result["files"] = _write(Path(args.out), cmp, result)
        lines.append("wrote " + ", ".join(result["files"]))
    if not any(d.metrics for d in cmp.designs):
        args.exit_status = 1
        args.exit_message = ("no design could be run through the scenario: "
                             + "; ".join(f"{d.name}: {d.messages[0]}" for d in cmp.designs
                                         if d.messages))
    return result, "\n".join(lines)


def _write(out: Path, cmp, result: dict) -> list[str]:
    """load_flows.png (the designs that ran) and comparison.json."""
    from flowdivider.plots.response import plot_load_flows

    out.mkdir(parents=True, exist_ok=True)
    ran = [d for d in cmp.designs if d.result is not None]
    files = []
    if ran:
        files.append(str(plot_load_flows([d.result for d in ran], [d.name for d in ran],
                                         out / "load_flows.png", size=(8.0, 4.8),
                                         title=f"Load flows: {cmp.title()}")))
    files.append(str(out / "comparison.json"))
    write_json(out / "comparison.json", {**result, "files": files})
    return files


def _num(v, scale: float = 1.0, spec: str = ".4g") -> str:
    return "-" if v is None else format(v / scale, spec)


def _yes(v, yes: str = "yes", no: str = "NO") -> str:
    return "-" if v is None else (yes if v else no)


def _band(b) -> str:
    return "-" if b is None else f"[{b[0]:+.4f}, {b[1]:+.4f}]"


#: metric rows: (label, key, unit, scale SI -> unit)
_METRIC_ROWS = (
    ("%E_ss (Eq. 8)", "ess_percent", "%", 1.0),
    ("E_CU (Eq. 10)", "ecu", "L", LITRE),
    ("E_CUSS (Eq. 11)", "ecuss", "L", LITRE),
    ("E_CUDY (Eq. 12)", "ecudy", "L", LITRE),
    ("%E_CUDY (Eq. 13)", "ecudy_percent", "%", 1.0),
    ("settling time", "settling_time", "s", 1.0),
    ("pressure loss, end of run", "pressure_loss", "MPa", MPA),
    ("sync error, largest", "sync_error_max", "mm", MM),
    ("sync error, end of stroke", "sync_error_end", "mm", MM),
)


def rows(cmp) -> list[tuple[str, ...]]:
    """The side-by-side table: ``(quantity, unit, value per design ...)``."""
    ds = cmp.designs
    out = []
    for label, key, unit, scale in _METRIC_ROWS:
        if any(key in d.metrics for d in ds) or key in ("ess_percent", "pressure_loss"):
            out.append((label, unit, *(_num(d.metrics.get(key), scale) for d in ds)))
    moving = cmp.scenario.cylinders is not None  # cylinders never settle: no verdict
    out += [
        ("steady at the end of the run", "",
         *(("n/a (cylinders move)" if moving else _yes(d.steady)) for d in ds)),
        ("no sustained oscillation (run)", "", *(_yes(d.simulation_stable) for d in ds)),
        ("stable (eigenvalues)", "", *(_yes(d.stable) for d in ds)),
        ("stable (Routh-Hurwitz)", "", *(_yes(d.routh_hurwitz_stable) for d in ds)),
        ("largest eigenvalue real part", "1/s", *(_num(d.spectral_abscissa) for d in ds)),
        ("static %E_ss, friction free", "%",
         *(_num(d.static_ess_percent, spec=".4f") for d in ds)),
        ("stick band, signed error", "%", *(_band(d.stick_band_percent) for d in ds)),
        ("pressure loss, static steady state", "MPa",
         *(_num(d.steady_pressure_loss, MPA) for d in ds)),
        ("dPt (design parameter)", "MPa", *(_num(d.dPt, MPA) for d in ds)),
    ]
    info = ds[0].design.field_info() if ds else {}
    for n in cmp.differing_parameters():
        unit = info[n]["unit"]
        out.append((f"{n} (design parameter)", "" if unit == "-" else unit,
                    *(format(getattr(d.design, n), ".6g") for d in ds)))
    return out


def _text(cmp) -> list[str]:
    from flowdivider.units import LPM

    sc = cmp.scenario
    qs = "the designs' nominal flow" if sc.Qs is None else f"Q_s = {sc.Qs / LPM:.4g} L/min"
    lines = [f"{cmp.title()}: {sc.description}",
             f"stability and static steady state at {qs}, oil {sc.temperature:g} degC",
             "",
             table(rows(cmp), ("quantity", "unit", *cmp.names))]
    diff = cmp.differing_parameters()
    if len(cmp.designs) > 1:
        lines += ["", ("design parameters that differ: " + ", ".join(diff)) if diff else
                  "the designs have the same parameters"]
    for d in cmp.designs:
        lines += [f"{d.name}: {m}" for m in d.messages]
    return lines
