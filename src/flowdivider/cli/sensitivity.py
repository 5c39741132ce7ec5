"""``flowdivider sensitivity``: the House of Quality (paper Table 1), computed.

::

    flowdivider sensitivity [--method oat|morris|sobol] [--design FILE] [--set NAME=VALUE ...]
                            [--parameters r,b,...] [--rel-step F] [--rule relative|absolute]
                            [--backend fast|scipy] [--workers N] [--seed S] [--n N]
                            [--out DIR] [--json]

JSON keys: ``objectives`` (``steady_state_error``, ``dynamic_error``, ``pressure_loss``,
``stability``), ``parameters`` (the paper's names), ``scores`` (objectives x
parameters, integers 0-4), ``sensitivities``, ``paper_table1``, ``agreement`` and the
rest of :meth:`flowdivider.studies.sensitivity.HouseOfQuality.to_dict`; ``files`` lists what
was written.  With ``--out DIR``: ``hoq.csv``, ``hoq.png`` and ``hoq.json`` there.
Failed evaluations are reported in the result (``failures``), not as an error.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flowdivider.cli._common import (
    add_design_args,
    load_design,
    positive_float,
    positive_int,
    seed,
    write_json,
)
from flowdivider.errors import ParameterError


def register(subparsers, parents) -> None:
    from flowdivider.studies.paperdata import HOQ_PARAMETERS
    from flowdivider.studies.sensitivity import BACKENDS, DEFAULT_N, METHODS, RULES

    p = subparsers.add_parser(
        "sensitivity", parents=parents,
        help="House of Quality: parameter sensitivities scored 0-4, against Table 1",
        description="Vary the design parameters around a design (one at a time, Morris "
                    "elementary effects or Sobol' total indices), score the normalised "
                    "sensitivity of each objective 0-4 and compare with the paper's "
                    "House of Quality (Table 1).")
    p.add_argument("--method", choices=METHODS, default="oat",
                   help="oat: +-rel-step central differences (the paper's procedure); "
                        "morris: elementary effects; sobol: total indices (default oat)")
    add_design_args(p)
    p.add_argument("--parameters", metavar="NAMES", default=",".join(HOQ_PARAMETERS),
                   help="comma-separated design parameters to vary (default: "
                        f"{','.join(HOQ_PARAMETERS)})")
    p.add_argument("--rel-step", type=positive_float, default=0.1, metavar="F",
                   help="relative step / half-width of the bounds, in (0, 1) (default 0.1)")
    p.add_argument("--rule", choices=RULES, default="relative",
                   help="scoring: half-decade bins of |S| relative to the row maximum, or "
                        "of |S| itself (default relative)")
    p.add_argument("--backend", choices=BACKENDS, default="fast",
                   help="simulation backend (default fast)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes (default: every core)")
    p.add_argument("--seed", type=seed, default=1, metavar="S",
                   help="seed of the Morris/Sobol' samples (default 1)")
    p.add_argument("--n", type=positive_int, default=None, metavar="N",
                   help=f"Morris trajectories (default {DEFAULT_N['morris']}) or Sobol' base "
                        f"samples, a power of two (default {DEFAULT_N['sobol']})")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write hoq.csv, hoq.png and hoq.json here")
    p.add_argument("--progress", action="store_true", help="progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.studies.sensitivity import house_of_quality

    if not 0.0 < args.rel_step < 1.0:
        raise ParameterError(f"--rel-step {args.rel_step:g} is outside the accepted range "
                             "(0, 1)")
    names = tuple(s.strip() for s in args.parameters.split(",") if s.strip())
    if not names:
        raise ParameterError("--parameters must name at least one design parameter")
    if args.n is not None and args.method == "oat":
        raise ParameterError("--n applies to --method morris or sobol, not oat")
    design = load_design(args)
    hoq = house_of_quality(design, method=args.method, parameters=names,
                           rel_step=args.rel_step, backend=args.backend,
                           workers=args.workers, seed=args.seed, n=args.n, rule=args.rule,
                           progress=args.progress)
    out = hoq.to_dict()
    text = hoq.to_text()
    files: list[str] = []
    if args.out:
        from flowdivider.plots.hoq_plots import plot_hoq

        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        files.append(str(hoq.to_csv(d / "hoq.csv")))
        files.append(str(plot_hoq(hoq, d / "hoq.png")))
        jpath = d / "hoq.json"
        files.append(str(jpath))
        out["files"] = files
        write_json(jpath, out)
        text += "\nfiles: " + ", ".join(files)
    else:
        out["files"] = files
    return out, text
