"""``flowdivider ratio``: the ideal steady-state flow ratio of the paper's Eq. 6.

Three forms (mutually exclusive):

* ``--phi-frac F [--cda-ratio K] [--qs Q]``: the ratio ``Q_L1/Q_L2`` at the spool
  angle ``phi = F phi0`` and the two load flows for a source flow ``Q``;
* ``--flow-ratio R [--cda-ratio K] [--qs Q]``: the inverse, the angle that gives ``R``;
* ``--table`` (the default when neither is given): the ratio at ``phi_frac``
  0.05, 0.10, ..., 0.95.

JSON (SI): ``phi_frac``, ``flow_ratio``, ``q1``, ``q2`` [m^3/s], ``cda_ratio``, ``qs``
[m^3/s]; the table form gives ``rows``, a list of such objects.  An infinite ratio
(``phi_frac = 0``: all the flow to branch 1) is ``null`` in JSON.
"""

from __future__ import annotations

import argparse
import math

from flowdivider.cli._common import finite_float, fraction, quantity, table
from flowdivider.steady import desired_flows, ideal_flow_ratio, ideal_phi_frac
from flowdivider.units import LPM
from flowdivider.validate import in_range, positive

#: the spool angles of the ratio table, phi/phi0 [-]
TABLE_PHI_FRACS = tuple(round(0.05 * i, 2) for i in range(1, 20))
#: default source flow [m^3/s]: the paper's standard test, 60 L/min (Sec. 4)
DEFAULT_QS = 1.0e-3


def register(sub: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "ratio", parents=parents,
        help="ideal flow ratio of Eq. 6 and its inverse",
        description="Ideal steady-state flow ratio Q_L1/Q_L2 of the variable-ratio divider "
                    "(paper Eq. 6): Q_L1/Q_L2 = K sqrt(phi0/phi - 1), K = Cd1 A_o1/(Cd2 A_o2). "
                    "Without --phi-frac or --flow-ratio it prints the ratio table.")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--phi-frac", metavar="F", type=fraction("phi_frac", low_open=False,
                                                             high_open=False),
                   help="spool angle over the groove's angular length, phi/phi0, in [0, 1]")
    g.add_argument("--flow-ratio", metavar="R", type=finite_float,
                   help="wanted Q_L1/Q_L2, > 0 (gives the spool angle)")
    g.add_argument("--table", action="store_true",
                   help="the ratio at phi/phi0 = 0.05 ... 0.95 (the default)")
    p.add_argument("--cda-ratio", metavar="K", type=finite_float, default=1.0,
                   help="Cd1 A_o1 / (Cd2 A_o2) of the fixed orifices, > 0 (default 1)")
    p.add_argument("--qs", metavar="Q", type=quantity("flow"), default=DEFAULT_QS,
                   help="source flow [m^3/s], > 0 (default 1e-3 = 60 L/min)")
    p.set_defaults(func=run)


def _row(phi_frac: float, cda_ratio: float, qs: float) -> dict:
    ratio = ideal_flow_ratio(phi_frac, cda_ratio)
    q1, q2 = desired_flows(qs, phi_frac, cda_ratio)
    return {"phi_frac": phi_frac, "flow_ratio": ratio, "q1": q1, "q2": q2}


def _fmt_ratio(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4g}"


def run(args: argparse.Namespace) -> tuple[dict, str]:
    k = positive("--cda-ratio", args.cda_ratio)
    qs = positive("--qs", args.qs, "m^3/s")
    head = {"cda_ratio": k, "qs": qs}

    if args.phi_frac is not None:
        f = in_range("--phi-frac", args.phi_frac, 0.0, 1.0)
        row = _row(f, k, qs)
        text = (f"phi/phi0 = {f:.4g}, Cd1 A_o1/(Cd2 A_o2) = {k:.4g}  (Eq. 6)\n"
                f"Q_L1/Q_L2 = {_fmt_ratio(row['flow_ratio'])}\n"
                f"Q_L1 = {row['q1']:.4g} m^3/s ({row['q1'] / LPM:.4g} L/min), "
                f"Q_L2 = {row['q2']:.4g} m^3/s ({row['q2'] / LPM:.4g} L/min) "
                f"for Q_s = {qs:.4g} m^3/s")
        return {**row, **head}, text

    if args.flow_ratio is not None:
        r = positive("--flow-ratio", args.flow_ratio)
        f = ideal_phi_frac(r, k)
        q1, q2 = desired_flows(qs, flow_ratio=r)
        text = (f"Q_L1/Q_L2 = {r:.4g}, Cd1 A_o1/(Cd2 A_o2) = {k:.4g}  (Eq. 6 inverted)\n"
                f"phi/phi0 = 1/(1 + (R/K)^2) = {f:.6g}\n"
                f"Q_L1 = {q1:.4g} m^3/s ({q1 / LPM:.4g} L/min), "
                f"Q_L2 = {q2:.4g} m^3/s ({q2 / LPM:.4g} L/min) for Q_s = {qs:.4g} m^3/s")
        return {"phi_frac": f, "flow_ratio": r, "q1": q1, "q2": q2, **head}, text

    rows = [_row(f, k, qs) for f in TABLE_PHI_FRACS]
    lines = [(f"{r['phi_frac']:.2f}", _fmt_ratio(r["flow_ratio"]),
              f"{100.0 * r['q1'] / qs:.1f} : {100.0 * r['q2'] / qs:.1f}",
              f"{r['q1'] / LPM:.2f}", f"{r['q2'] / LPM:.2f}") for r in rows]
    text = (f"Ideal flow ratio (paper Eq. 6), Cd1 A_o1/(Cd2 A_o2) = {k:.4g}, "
            f"Q_s = {qs:.4g} m^3/s ({qs / LPM:.4g} L/min)\n"
            + table(lines, ("phi/phi0", "Q_L1/Q_L2", "split %", "Q_L1 [L/min]",
                            "Q_L2 [L/min]")))
    return {"rows": rows, **head}, text
