"""``flowdivider stability``: linearisation at equilibrium, eigenvalues, Routh-Hurwitz.

::

    flowdivider stability [--design FILE] [--set NAME=VALUE ...] [--phi-frac F] [--qs Q]
                          [--temperature C] [--friction sliding|describing|stuck]
                          [--x-amp X] [--map] [--out DIR] [--json]

``--friction regularised`` is still accepted, as an alias of ``stuck`` (the model's own
Jacobian; the tanh friction law it once meant is gone from the model).  ``--temperature``
is the oil temperature of the run [degC] (default 40): it scales density, viscosity and
bulk modulus, never the design's sizing.

JSON keys: ``stable``, ``eigenvalues`` (``[re, im]`` pairs, 1/s),
``routh_hurwitz_stable``, ``agree``, ``temperature`` [degC], ``neutral_modes`` (1 for a
stuck spool: the stick band's zero eigenvalue, set apart) and the details of
:meth:`flowdivider.analysis.stability.StabilityResult.to_dict`; with ``--map`` also ``map``
(columns and rows of :class:`flowdivider.analysis.stability.StabilityMap`); ``figures`` lists
the pictures written.  An unstable design is a result, not a failure: exit status 0
with ``stable: false``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from flowdivider.cli._common import (
    add_design_args,
    check_output_dir,
    fraction,
    load_design,
    quantity,
    table,
)
from flowdivider.errors import ParameterError

#: the map's grid, relative to the operating point of the run
MAP_PHI = (0.2, 0.35, 0.5, 0.65, 0.8)
MAP_Q_REL = (0.5, 1.0, 1.5)
MAP_P_REL = (0.5, 1.0, 1.5)


def register(subparsers, parents) -> None:
    from flowdivider.analysis.stability import FRICTION_CHOICES

    p = subparsers.add_parser(
        "stability", parents=parents,
        help="linearise at equilibrium: eigenvalues, damping, Routh-Hurwitz",
        description="Linearise the valve model at its static equilibrium and report the "
                    "eigenvalues (damping ratios, time constants) and the Routh-Hurwitz "
                    "verdict on the characteristic polynomial (paper Sec. 4).")
    add_design_args(p)
    p.add_argument("--phi-frac", type=fraction("phi_frac"), default=0.5, metavar="F",
                   help="spool angle phi/phi0, in (0, 1), or a percentage (35%%) "
                        "(default 0.5)")
    p.add_argument("--qs", type=quantity("flow", positive=True), default=None, metavar="Q",
                   help="source flow [m^3/s] (default: the design's nominal flow)")
    p.add_argument("--temperature", type=quantity("temperature"), default=40.0, metavar="C",
                   help="oil temperature of the run [degC], in [-30, 120] (default 40; "
                        "the design stays sized at 40 degC)")
    p.add_argument("--friction", choices=FRICTION_CHOICES, default="sliding",
                   help="how the LuGre friction is linearised (default sliding: the spool "
                        "slides, bristle state dropped, Stribeck slope as damping; "
                        "describing: plus the Coulomb describing function at --x-amp; "
                        "stuck: the model's Jacobian at rest, presliding spring and "
                        "bristle state included; regularised: alias of stuck)")
    p.add_argument("--x-amp", type=quantity("length", positive=True), default=None,
                   metavar="X",
                   help="spool oscillation amplitude [m, or 20um] for --friction describing")
    p.add_argument("--map", action="store_true",
                   help="also a stability map over phi/phi0 in "
                        f"{', '.join(map(str, MAP_PHI))}, Q_s x "
                        f"{', '.join(map(str, MAP_Q_REL))} and load pressure x "
                        f"{', '.join(map(str, MAP_P_REL))} of nominal")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write the figures (eigenvalues.png, stability_map.png) here; "
                        "with --map and no --out: the current directory")
    p.set_defaults(func=run)


def _fmt(v: float | None, spec: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "inf"
    return format(v, spec)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.analysis.stability import stability

    if args.map and not args.out:  # --out itself is checked by cli.main, before this
        check_output_dir(".", "the current directory (--map without --out writes there)")
    design = load_design(args)
    if args.friction == "describing" and args.x_amp is None:
        raise ParameterError("--friction describing needs --x-amp X (amplitude [m], > 0)")
    res = stability(design, phi_frac=args.phi_frac, Qs=args.qs, friction=args.friction,
                    x_amp=args.x_amp, temperature=args.temperature)
    out = res.to_dict()
    lines = _result_lines(res)
    smap = None
    if args.map:
        smap = _stability_map(design, res.linearization.Qs, args)
        out["map"] = smap.to_dict()
        lines += _map_lines(smap)
    out_dir = Path(args.out) if args.out else (Path(".") if args.map else None)
    figures: list[str] = []
    if out_dir is not None:
        figures = _write_figures(out_dir, res, smap)
        lines += ["", "figures: " + ", ".join(figures)]
    out["figures"] = figures
    if not res.stable:
        # interface.md: an unstable design is a physical failure, exit status 1 with
        # one error line (the result is still printed, for scripts that want it)
        args.exit_status = 1
        args.exit_message = ("the design is unstable at this operating point: largest "
                             f"eigenvalue real part {max(z.real for z in res.eigenvalues):.4g} "
                             "1/s (Routh-Hurwitz: "
                             f"{'stable' if res.routh_hurwitz_stable else 'unstable'})")
    return out, "\n".join(lines)


def _result_lines(res) -> list[str]:
    """The operating point, the eigenvalue table and the two verdicts, as text."""
    from flowdivider.model import S_PL1, S_PL2, S_PS

    lin = res.linearization
    y0 = lin.y0
    temp = "" if lin.temperature is None else f", oil {lin.temperature:g} degC"
    fric = f"friction: {lin.friction}"
    if lin.friction_stiffness:
        fric += (f" (presliding spring {lin.friction_stiffness:.3g} N/m, damper "
                 f"{lin.friction_damping:.3g} N s/m)")
    elif lin.friction_damping:
        fric += f" (B_eq = {lin.friction_damping:.3g} N s/m)"
    lines = [
        f"Linearisation at phi/phi0 = {lin.phi_frac:g}, Q_s = {lin.Qs * 6e4:.4g} L/min, "
        f"P_L1 = {y0[S_PL1] / 1e6:.4g} MPa, P_L2 = {y0[S_PL2] / 1e6:.4g} MPa, "
        f"P_s = {y0[S_PS] / 1e6:.4g} MPa{temp}; {fric}",
        f"{len(lin.state_names)} valve states ({', '.join(lin.state_names)}); the load "
        "lags Pc1, Pc2 (eigenvalues -1/tau_load) are left out.",
    ]
    if lin.neutral_modes:
        lines.append("stuck spool: the slip x - z is conserved, one eigenvalue 0 (the rest "
                     "position anywhere in the stick band) is set apart; the verdicts are "
                     "on the other modes.")
    lines.append("")
    rows = []
    for i, z in enumerate(res.eigenvalues):
        rows.append((str(i + 1), f"{z.real:.5g}", f"{z.imag:.5g}",
                     f"{abs(z) / (2 * math.pi):.4g}", f"{res.damping_ratios[i]:.4f}",
                     _fmt(float(res.time_constants[i]))))
    lines.append(table(rows, ("#", "Re [1/s]", "Im [rad/s]", "f_n [Hz]", "zeta", "tau [s]")))
    rh = res.routh
    lines += [
        "",
        f"slowest time constant {_fmt(res.slowest_time_constant)} s, fastest "
        f"{_fmt(res.fastest_time_constant)} s, least damping ratio "
        f"{res.min_damping_ratio:.4g}",
        f"eigenvalues:    {'STABLE' if res.stable else 'UNSTABLE'} "
        f"(max Re = {res.spectral_abscissa:.4g} 1/s, margin tol {res.tol:.2g})",
        f"Routh-Hurwitz:  {'STABLE' if res.routh_hurwitz_stable else 'UNSTABLE'} "
        f"({rh.sign_changes} sign change(s) in the first column"
        + (", roots on the imaginary axis" if rh.marginal else "") + ")",
        f"verdicts agree: {'yes' if res.agree else 'NO'}",
    ]
    return lines


def _stability_map(design, qs0: float, args: argparse.Namespace):
    """The map over :data:`MAP_PHI` x :data:`MAP_Q_REL` x :data:`MAP_P_REL`."""
    from flowdivider.analysis.stability import stability_map

    pl0 = design.PL_nom
    return stability_map(design, MAP_PHI, [qs0 * k for k in MAP_Q_REL],
                         [pl0 * k for k in MAP_P_REL], friction=args.friction,
                         x_amp=args.x_amp, temperature=args.temperature)


def _map_lines(smap) -> list[str]:
    """The stability map as a text table with its agreement line."""
    mrows = []
    for r in smap.rows():
        mrows.append((f"{r['phi_frac']:g}", f"{r['Qs'] * 6e4:.4g}",
                      f"{r['load_pressure'] / 1e6:.4g}",
                      "-" if r["error"] else ("yes" if r["stable"] else "NO"),
                      "-" if r["error"] else ("yes" if r["routh_hurwitz_stable"] else "NO"),
                      _fmt(r["spectral_abscissa"]), _fmt(r["min_damping_ratio"], ".3g"),
                      (r["error"] or "")[:60]))
    lines = ["", "Stability map (load orifices set for the given pressure, ideal split):",
             table(mrows, ("phi/phi0", "Q_s [L/min]", "P_L [MPa]", "stable", "Routh",
                           "max Re [1/s]", "min zeta", "note")),
             f"eigenvalue and Routh-Hurwitz verdicts agree at every point: "
             f"{'yes' if smap.all_agree else 'NO'}"]
    if not all(smap.solved):
        lines.append("points marked '-' have no equilibrium (see note)")
    return lines


def _write_figures(out_dir: Path, res, smap) -> list[str]:
    """eigenvalues.png (of the map if there is one) and stability_map.png."""
    from flowdivider.plots.stability_plots import plot_eigenvalues, plot_stability_map

    figures = [str(plot_eigenvalues(smap if smap is not None else res,
                                    out_dir / "eigenvalues.png"))]
    if smap is not None:
        figures.append(str(plot_stability_map(smap, out_dir / "stability_map.png")))
    return figures
