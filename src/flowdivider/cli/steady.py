"""``flowdivider steady``: the static steady state at an operating point, with friction's
dead band and the bridge flow regime.

::

    flowdivider steady [--design FILE] [--set NAME=VALUE ...] [--phi-frac F] [--qs Q]
                       [--load-pressure P] [--temperature C] [--json]

Solves :func:`flowdivider.deadband.steady_state`: the friction-free equilibrium (Eq. 8's
``ess_percent``) and the two equilibria with the friction force held at ``-+F`` (``F =
F_s + shaft_ends F_seal``), the edges of the band in which a stuck spool can rest.  JSON
keys (SI): ``ess_percent``, ``error_percent``, ``stick_band_percent`` (``[low, high]``, the
signed error ``[(Q_L1 - Q_L1d) - (Q_L2 - Q_L2d)]/Q_s`` in %, whose absolute value is
Eq. 8), ``stick_band_ess_percent``, ``stick_band_x``, ``stick_band_force``, ``QL1``,
``QL2``, ``PL1``, ``PL2``, ``Ps``, ``Pa1``, ``Pa2``, ``Pb1``, ``Pb2``, ``x``, ``bridge_regime``
(``reynolds``, ``head_fraction``, ``entrance_loss_fraction``, ``laminar``, ``warning``) and
``stick_band_edges`` (each edge's pressures, flows, areas and forces).  A bridge outside
the model's laminar regime adds a ``WARNING`` line to the text (with ``--json``: a
``warning:`` line on stderr).
"""

from __future__ import annotations

import argparse
import sys

from flowdivider.cli._common import (
    add_design_args,
    fraction,
    load_design,
    quantity,
)
from flowdivider.units import LPM, MPA, UM


def register(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "steady", parents=parents,
        help="static steady state at an operating point, with friction's dead band",
        description="Solve the valve's static steady state at an operating point: the "
                    "friction-free %%E_ss (Eq. 8), the stick band (the range of division "
                    "errors over which friction can hold the spool), flows, pressures, "
                    "spool position and the bridge grooves' flow regime.")
    add_design_args(p)
    p.add_argument("--phi-frac", type=fraction("phi_frac"), default=0.5, metavar="F",
                   help="spool angle phi/phi0, in (0, 1), or a percentage (default 0.5)")
    p.add_argument("--qs", type=quantity("flow", positive=True), default=None, metavar="Q",
                   help="source flow [m^3/s, or 60L/min] (default: the design's Qs_nom)")
    p.add_argument("--load-pressure", type=quantity("pressure", positive=True), default=None,
                   metavar="P",
                   help="pressure both load orifices are sized for [Pa, or 100bar] (default: the "
                        "design's PL_nom)")
    p.add_argument("--temperature", type=quantity("temperature"), default=40.0, metavar="C",
                   help="oil temperature [degC], in [-30, 120] (default 40); it never "
                        "re-sizes the design")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.deadband import steady_state

    design = load_design(args)
    res = steady_state(design, phi_frac=args.phi_frac, qs=args.qs,
                       temperature=args.temperature, PL=args.load_pressure)
    warning = res.bridge.warning
    if warning and getattr(args, "json", False):
        print(f"warning: {warning}", file=sys.stderr)
    return res.to_dict(), "\n".join(_lines(res))


def _lines(res) -> list[str]:
    """The operating point as text, in engineering units."""
    st, br = res.steady, res.bridge
    lo, hi = res.stick_band_percent
    elo, ehi = res.stick_band_ess_percent
    xlo, xhi = res.stick_band_x
    lines = [
        f"Static steady state at phi/phi0 = {st.phi_frac:g}, Q_s = {st.Qs / LPM:.4g} L/min, "
        f"oil {res.temperature:g} degC, load orifices sized for "
        f"{res.load_pressure / MPA:.4g} MPa",
        "",
        f"friction free:  %E_ss (Eq. 8) = {st.ess_percent:.4f} %  (signed error "
        f"{res.error_percent:+.4f} %), Q_L1/Q_L2 = {st.flow_ratio:.5f} (Eq. 6: "
        f"{st.ideal_ratio:.5f})",
        f"stick band:     signed error [{lo:+.4f}, {hi:+.4f}] % (Eq. 8 at the edges "
        f"{elo:.4f} / {ehi:.4f} %), x in [{xlo / UM:+.3f}, {xhi / UM:+.3f}] um, held "
        f"friction +-{res.band_force:.3g} N",
        "  (signed error = [(Q_L1 - Q_L1d) - (Q_L2 - Q_L2d)] / Q_s, the Eq. 10 integrand; a "
        "spool brought to rest anywhere in the band stays there)",
        "",
        f"flows:      Q_L1 = {st.QL1 / LPM:.5g} L/min   Q_L2 = {st.QL2 / LPM:.5g} L/min",
        f"pressures:  P_s = {st.Ps / MPA:.5g}   P_a1 = {st.Pa1 / MPA:.5g}   P_a2 = "
        f"{st.Pa2 / MPA:.5g}   P_L1 = {st.PL1 / MPA:.5g}   P_L2 = {st.PL2 / MPA:.5g}   "
        f"P_b1 = {st.Pb1 / MPA:.5g}   P_b2 = {st.Pb2 / MPA:.5g} MPa",
        f"spool:      x = {st.x / UM:+.4g} um; pressure loss {st.pressure_loss / MPA:.4g} MPa",
        "",
        f"bridges:    Re = {br.reynolds[0]:.4g} / {br.reynolds[1]:.4g} (laminar below "
        f"{br.re_limit:.0f}): {'laminar' if br.laminar else 'NOT LAMINAR'}; velocity head "
        f"{100 * br.head_fraction[0]:.3g} / {100 * br.head_fraction[1]:.3g} % and modelled "
        f"entrance loss {100 * br.entrance_loss_fraction[0]:.3g} / "
        f"{100 * br.entrance_loss_fraction[1]:.3g} % of the bridge drop",
    ]
    if br.warning:
        lines.append(f"WARNING: {br.warning}")
    return lines
