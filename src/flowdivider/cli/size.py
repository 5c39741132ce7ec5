"""``flowdivider size``: the dimensions a design implies at its nominal operating point.

``flowdivider size [--design FILE] [--set NAME=VALUE ...] [--json]`` sizes the design
(default: the paper's Table 3) with :func:`flowdivider.sizing.size_design`: fixed-orifice,
notch and load-orifice areas, the centred opening, the spool end area, the bridge
conductance and its bypass flow, the clearance-leakage conductances.  The text form is
a table in SI and in workshop units; ``--json`` gives one key per derived quantity, SI
(the field names of :class:`flowdivider.sizing.Sizing`).
"""

from __future__ import annotations

import argparse

from flowdivider.cli._common import add_design_args, load_design, table
from flowdivider.sizing import SIZING_UNITS, size_design
from flowdivider.units import LPM, MM, MM2, MPA

#: what each derived quantity is, for the text table (same order as ``Sizing``)
DESCRIPTIONS = {
    "dP_o": "drop across each fixed orifice, PoPt dPt",
    "dP_v": "drop across each variable orifice, (1 - PoPt) dPt",
    "Ps_nom": "source pressure at the nominal point, PL_nom + dPt",
    "Q_branch": "nominal branch flow, Qs_nom / 2",
    "A_o": "fixed-orifice area (Eq. 1 inverted, net of bridge bypass)",
    "d_o": "fixed-orifice diameter",
    "A_v0": "variable-orifice area, spool centred",
    "A_vmax": "variable-orifice area, fully open",
    "R_n": "notch radius",
    "h0": "notch opening, spool centred",
    "F0_area": "area fraction of the notches, spool centred",
    "A_L": "load-orifice area for PL_nom",
    "A_L_step": "load-orifice area for PL_step (standard test)",
    "PL_step": "load pressure after the standard test's step",
    "A_e": "spool end area, pi r^2",
    "L_g": "bridge groove length, r phi0",
    "G_g": "bridge groove laminar conductance",
    "R_g": "bridge groove resistance, 1/G_g",
    "R_bridge": "bridge path resistance P_s -> P_a (groove, ends, pilot line)",
    "Q_bridge": "bridge bypass flow at dP_o",
    "bypass_fraction": "bridge bypass over branch flow",
    "B_visc": "viscous damping coefficient of the spool",
    "G_leak_pilot": "leakage conductance, pilot land (b -> a)",
    "G_leak_rim": "leakage conductance, metering rim (a -> L)",
    "G_leak_centre": "leakage conductance, centre land (L1 <-> L2)",
    "x_open": "spool travel from centre to full opening, R_n - h0",
}

#: SI unit -> (workshop unit, factor dividing the SI value)
_WORKSHOP = {
    "Pa": ("MPa", MPA),
    "m": ("mm", MM),
    "m^2": ("mm^2", MM2),
    "m^3/s": ("L/min", LPM),
}


def register(sub: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "size", parents=parents,
        help="orifice areas and dimensions a design implies at its operating point",
        description="Size a design at its nominal operating point (Qs_nom, phi = phi0/2, "
                    "both loads at PL_nom): fixed, variable and load orifice areas, notch "
                    "radius, centred opening, spool end area, bridge conductance and bypass.")
    add_design_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    design = load_design(args)
    sizing = size_design(design)
    result = sizing.to_dict()
    rows = []
    for name, value in result.items():
        unit = SIZING_UNITS.get(name, "-")
        alt = _WORKSHOP.get(unit)
        other = f"{value / alt[1]:.4g} {alt[0]}" if alt else ""
        if name == "bypass_fraction":
            other = f"{100.0 * value:.3g} %"
        rows.append((name, f"{value:.4g}", unit, other, DESCRIPTIONS.get(name, "")))
    src = f"design file {args.design}" if args.design else "paper Table 3 design"
    if args.set:
        src += " with " + ", ".join(args.set)
    text = (f"Sizing of the {src} at Q_s = {design.Qs_nom:g} m^3/s, phi = phi0/2, "
            f"loads {design.PL_nom / MPA:g} MPa\n"
            + table(rows, ("quantity", "value", "SI unit", "also", "meaning")))
    return result, text
