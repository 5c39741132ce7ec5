"""``flowdivider metrics``: the paper's error metrics (Eqs. 7-14) from recorded CSV files.

One file: its metrics.  Several files: each one's metrics, their mean (the top-level
metric keys) and sample standard deviation, and the pointwise spread of the
superimposed responses (paper Figs. 11-12).
"""

from __future__ import annotations

import argparse

from flowdivider.analysis.metrics import METRIC_KEYS
from flowdivider.cli._common import (
    fraction,
    positive_float,
    positive_int,
    quantity,
    table,
)
from flowdivider.errors import ParameterError
from flowdivider.units import has_unit

_CLI_NAMES = {"step_time": "--step-time", "t_cum": "--t-cum", "band": "--band",
              "ss_window": "--ss-window", "qs": "--qs", "phi_frac": "--phi-frac",
              "flow_ratio": "--flow-ratio", "cda_ratio": "--cda-ratio"}


def _qs_type(text: str) -> tuple[float, bool]:
    """argparse ``type=`` of ``--qs``: (value, True) in m^3/s when it carries a unit,
    else (number, False), a number in the file's ``--unit``."""
    return quantity("flow", positive=True)(text), has_unit(text)


def register(sub, parents) -> None:
    p = sub.add_parser(
        "metrics", parents=parents,
        help="error metrics (Eqs. 7-14) of recorded step responses",
        description="The paper's step-test error metrics (Eqs. 7-14), settling time and, "
                    "for several files, their repeatability (Figs. 11-12).  CSV: header "
                    "row with columns t [s], QL1, QL2 and optional Qs (else QL1 + QL2).")
    p.add_argument("files", nargs="+", metavar="FILE.csv", help="recorded response(s)")
    p.add_argument("--step-time", type=quantity("time"), action="append", required=True,
                   metavar="T", help="time of the load step [s]; once for all files or "
                                     "once per file, in file order")
    p.add_argument("--t-cum", type=quantity("time", positive=True), default=0.2, metavar="S",
                   help="test time t_cum of Eqs. 10-13 [s] (default 0.2)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--phi-frac", type=fraction("phi_frac", low_open=False, high_open=False),
                   default=0.5, metavar="F",
                   help="spool angle phi/phi0 for the desired ratio, Eq. 6, in [0, 1] or "
                        "a percentage (35%%) (default 0.5)")
    g.add_argument("--flow-ratio", type=positive_float, metavar="R",
                   help="desired Q_L1/Q_L2 instead of --phi-frac")
    p.add_argument("--cda-ratio", type=positive_float, default=1.0, metavar="K",
                   help="Cd1 A_o1/(Cd2 A_o2) in Eq. 6 (default 1)")
    p.add_argument("--qs", type=_qs_type, metavar="Q",
                   help="constant source flow: a bare number in --unit, or with its own "
                        "unit (60L/min) (default: the file's Qs column, else QL1 + QL2)")
    p.add_argument("--unit", default="m3/s", metavar="U",
                   help="flow unit of the file and of --qs: m3/s, L/min, L/s, cm3/s, gpm "
                        "(default m3/s)")
    p.add_argument("--band", type=quantity("dimensionless"), default=0.005, metavar="B",
                   help="settling band as a fraction of Q_s, in (0, 1), or a percentage "
                        "(0.5%%) (default 0.005)")
    p.add_argument("--ss-window", type=quantity("time", positive=True), metavar="W",
                   help="steady-state window at the end of the record [s, or 50ms] (default: "
                        "10 %% of the post-step record, at most 0.05 s)")
    p.add_argument("--allow-unsteady", action="store_true",
                   help="report the metrics (steady=false) when a record does not settle "
                        "before its steady-state window, instead of failing")
    p.add_argument("--points", type=positive_int, default=1000, metavar="N",
                   help="grid points for the repeatability of several files (default 1000)")
    p.add_argument("--plot", metavar="OUT", help="write a figure (.png or .svg): Fig. 6 "
                                                 "for one file, Figs. 11-12 for several")
    p.set_defaults(func=run, path_kinds={"files": "input"})


def _cli_message(e: ParameterError, source: str) -> ParameterError:
    msg = str(e).replace("require_steady=False", "--allow-unsteady")
    for name, opt in _CLI_NAMES.items():
        if msg.startswith(f"{name} ="):
            msg = opt + msg[len(name):]
            break
    return ParameterError(msg if msg.startswith(f"{source}:") else f"{source}: {msg}")


def _fmt_row(key: str, v: float) -> tuple[str, str]:
    from flowdivider.units import LITRE

    if key in ("ecu", "ecuss", "ecudy"):
        return f"{v / LITRE:.5g} L", f"{v:.5g} m^3"
    if key.endswith("percent"):
        return f"{v:.4g} %", ""
    return f"{v:.5g} s", ""


_LABELS = {
    "ess_percent": "%E_ss (Eq. 8)",
    "ess_conventional_percent": "%E_ss of a conventional 50:50 divider (Eq. 7)",
    "ecu": "E_CU (Eq. 10)",
    "ecuss": "E_CUSS (Eq. 11)",
    "ecudy": "E_CUDY (Eq. 12)",
    "ecudy_percent": "%E_CUDY (Eq. 13)",
    "ecuss_percent": "%E_CUSS (Eq. 14)",
    "settling_time": "settling time",
    "t_cum": "t_cum",
}


def _steadiness(rec, met, qs, allow_unsteady: bool):
    """The steady check of a recording (:mod:`flowdivider.simulation.steadiness`: the
    drift of the pointwise Eq. 8 error, and the spool at rest when the file has a ``v``
    column, as ``simulate --out`` writes); refused unless ``--allow-unsteady``."""
    from flowdivider.simulation.steadiness import check_steadiness, eq8_error

    QS = rec.Qs if qs is None and rec.qs_measured else (rec.QL1 + rec.QL2 if qs is None
                                                         else qs)
    e8 = eq8_error(rec.QL1, rec.QL2, QS, met.q_l1d / met.qs_ss, met.q_l2d / met.qs_ss)
    st = check_steadiness(rec.t, e8, met.step_time, rec.v)
    if not st.steady and not allow_unsteady:
        raise ParameterError(
            f"{rec.source}: the response is not steady at the end of the record: "
            f"{st.reason}; give a longer record, or --allow-unsteady to report its "
            "metrics anyway (steady false)")
    return st


def run(args: argparse.Namespace):
    from flowdivider.analysis.measured import read_response_csv, repeatability
    from flowdivider.units import flow_factor

    factor = flow_factor(args.unit)
    files = list(args.files)
    steps = list(args.step_time)
    if len(steps) not in (1, len(files)):
        nf = f"{len(files)} file" + ("s" if len(files) != 1 else "")
        raise ParameterError(f"--step-time given {len(steps)} times for {nf}; "
                             "give it once, or once per file")
    if len(steps) == 1:
        steps = steps * len(files)
    kwargs = dict(t_cum=args.t_cum, phi_frac=args.phi_frac, flow_ratio=args.flow_ratio,
                  cda_ratio=args.cda_ratio, band=args.band, ss_window=args.ss_window,
                  require_steady=not args.allow_unsteady)
    if args.qs is not None:
        qs, si = args.qs
        kwargs["qs"] = qs if si else qs * factor
    recs = [read_response_csv(f, unit=args.unit) for f in files]
    mets, steadiness = [], []
    for rec, st in zip(recs, steps, strict=True):
        try:
            mets.append(rec.metrics(st, **kwargs))
        except ParameterError as e:
            raise _cli_message(e, rec.source) from None
        steadiness.append(_steadiness(rec, mets[-1], kwargs.get("qs"), args.allow_unsteady))
    runs = [{"file": rec.source, **m.to_dict(full=True), "steady": bool(m.steady and s.steady),
             "steadiness": s.to_dict()}
            for rec, m, s in zip(recs, mets, steadiness, strict=True)]
    lines = []
    if len(recs) == 1:
        m = mets[0]
        result = dict(runs[0], unit=args.unit)
        rows = [(_LABELS[k], *_fmt_row(k, getattr(m, k))) for k in METRIC_KEYS]
        lines.append(f"{recs[0].source}: step at {m.step_time:g} s, Q_s = {m.qs_ss:.5g} m^3/s, "
                     f"desired ratio Q_L1/Q_L2 = {m.flow_ratio:.4g}")
        lines.append(table(rows, ("metric", "value", "SI")))
        if not m.steady:
            lines.append("NOT STEADY: the error is still outside the band in the "
                         "steady-state window; the steady values are approximate")
        if not steadiness[0].steady:
            lines.append(f"NOT STEADY: {steadiness[0].reason}; the steady values are "
                         "approximate")
        rep = None
    else:
        # every file's metrics were checked above (errors name the file); this also
        # aligns the steps and gives the mean and spread of each metric
        rep = repeatability(recs, n=args.points, step_time=steps, **kwargs)
        result = {**rep.metrics_mean, "files": files, "unit": args.unit, "runs": runs,
                  "mean": rep.metrics_mean, "std": rep.metrics_std,
                  "repeatability": rep.summary()}
        rows = []
        for k in METRIC_KEYS:
            mean, _ = _fmt_row(k, rep.metrics_mean[k])
            std, _ = _fmt_row(k, rep.metrics_std[k])
            rows.append((_LABELS[k], mean, std))
        lines.append(f"{len(recs)} recordings: mean and sample standard deviation")
        lines.append(table(rows, ("metric", "mean", "std")))
        s = rep.summary()
        lines.append(f"largest pointwise std: QL1 {s['max_std_QL1']:.4g} m^3/s at "
                     f"t = {s['t_max_std_QL1']:.4g} s, QL2 {s['max_std_QL2']:.4g} m^3/s at "
                     f"t = {s['t_max_std_QL2']:.4g} s")
    if args.plot:
        from flowdivider.plots.metrics_plots import plot_error_shading, plot_repeatability

        if rep is None:
            out = plot_error_shading(recs[0].t, recs[0].QL1, recs[0].QL2, mets[0], args.plot)
        else:
            out = plot_repeatability(rep, args.plot)
        result["plot"] = str(out)
        lines.append(f"figure: {out}")
    return result, "\n".join(lines)

