"""``flowdivider reproduce``: the paper rerun as one self-contained HTML report."""

from __future__ import annotations

import argparse

from flowdivider.cli._common import positive_int


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = sub.add_parser("reproduce", parents=parents,
                       help="rerun the paper: figures, tables, experiments, as report.html",
                       description="Reproduce the paper (ratio curve, standard test, House of "
                                   "Quality, optimisation, the Section 5 experiments beside "
                                   "the paper's numbers, calibration) into DIR/report.html.")
    p.add_argument("--out", default="report", metavar="DIR",
                   help="output directory (default: ./report)")
    p.add_argument("--quick", action="store_true",
                   help="small optimisation and calibration budgets (a couple of minutes)")
    p.add_argument("--backend", default="fast", metavar="NAME", help="fast (default) or scipy")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="worker processes for a scipy-backend optimisation (default: 1 in "
                        "--quick, else all cores); the fast backend batches on threads")
    p.add_argument("--seed", type=int, default=1, metavar="S", help="optimiser seed")
    p.add_argument("--budget", type=positive_int, metavar="N",
                   help="evaluations per optimiser (default 60 quick, 1500 full)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.errors import ParameterError
    from flowdivider.report import ReproduceConfig, reproduce
    from flowdivider.simulation import BACKENDS

    if args.backend not in BACKENDS:
        raise ParameterError(f"--backend {args.backend!r} is not one of {', '.join(BACKENDS)}")
    cfg = ReproduceConfig(quick=args.quick, backend=args.backend, workers=args.workers,
                          seed=args.seed, budget=args.budget)
    res = reproduce(args.out, config=cfg)
    d = res.to_dict()
    lines = [f"report: {res.report}", "", "Table 4 (dP_fixed):"]
    for r in res.table4:
        lines.append(f"  {r['dp_fixed'] / 1e3:7.0f} kPa  paper %E_ss "
                     f"{r['paper']['ess_percent']:.3g}  simulated "
                     f"{r['simulated']['ess_percent']:.3g}")
    lines.append("Table 5 (dP_L):")
    for r in res.table5:
        lines.append(f"  {r['dp_l'] / 1e3:7.0f} kPa  paper %E_ss {r['paper']['ess_percent']:.3g}"
                     f"  simulated {r['simulated']['ess_percent']:.3g}")
    lines.append("trends reproduced: " + ", ".join(f"{k}={'yes' if v else 'NO'}"
                                                   for k, v in res.trends.items()))
    return d, "\n".join(lines)
