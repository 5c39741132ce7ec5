"""``flowdivider simulate``: run a scenario, write the time series, metrics and plot."""

from __future__ import annotations

import argparse
from pathlib import Path

from flowdivider.cli._common import (
    add_design_args,
    fraction,
    load_design,
    quantity,
    write_json,
)


def register(sub: argparse._SubParsersAction, parents: list) -> None:
    p = sub.add_parser("simulate", parents=parents,
                       help="run a scenario (standard, rig, ratio-step, sync)",
                       description="Simulate a design through a scenario and report the "
                                   "paper's error metrics (Eqs. 7-14).")
    p.add_argument("--scenario", default="standard", metavar="NAME",
                   help="standard (paper Sec. 4), rig (Sec. 5), ratio-step (Fig. 13), sync "
                        "(two cylinders in step)")
    add_design_args(p)
    p.add_argument("--phi-frac", type=fraction("phi_frac"), metavar="F",
                   help="spool angle phi/phi0 before the disturbance, in (0, 1) (or a "
                        "percentage: 35%%)")
    p.add_argument("--phi-frac-after", type=fraction("phi_frac_after"), metavar="F",
                   help="ratio-step: spool angle after the rotation, in (0, 1) (or 35%%)")
    p.add_argument("--qs", type=quantity("flow", positive=True), metavar="Q",
                   help="source flow [m^3/s, or with a unit: 60L/min]")
    p.add_argument("--dp-fixed", type=quantity("pressure", positive=True), metavar="PA",
                   help="rig: pressure drop across the fixed orifices [Pa, or 5bar, 0.5MPa]")
    p.add_argument("--dp-l", type=quantity("pressure", positive=True), metavar="PA",
                   help="rig: load pressure difference after branch 1 is bypassed [Pa, or "
                        "with a unit]")
    p.add_argument("--temperature", type=quantity("temperature"), metavar="C",
                   help="oil temperature of the run [degC, or 313K] (default 40, the rated "
                        "temperature; it scales viscosity, density and bulk modulus and "
                        "never re-sizes the design)")
    p.add_argument("--t-end", type=quantity("time", positive=True), metavar="S",
                   help="fixed record length [s, or 500ms]; without it a run ends when steady "
                        "(spool at rest, %%E_ss not drifting), at most 16x the scenario's "
                        "record")
    _add_sync_args(p)
    p.add_argument("--ideal", action="store_true",
                   help="switch off flow forces, friction, leakage and entrance losses")
    p.add_argument("--without", action="append", default=[], metavar="EFFECT",
                   help="switch one effect off: flow_forces, friction, leakage, damping, stops, "
                        "entrance_losses")
    p.add_argument("--backend", default="fast", metavar="NAME", help="fast (default) or scipy")
    p.add_argument("--out", metavar="DIR",
                   help="write timeseries.csv, metrics.json and response.png here (sync: "
                        "also sync.png)")
    p.set_defaults(func=run)


#: the sync scenario's options on the command line: (flag, CylinderCircuit field, help)
_SYNC_LENGTHS = (
    ("--bore1", "bore1", "sync: bore of cylinder 1 [m, or 50mm] (default 50 mm)"),
    ("--bore2", "bore2", "sync: bore of cylinder 2 [m, or 40mm] (default 50 mm)"),
    ("--rod", "rod", "sync: rod diameter of both cylinders [m, or 28mm]"),
    ("--stroke", "stroke", "sync: stroke of both cylinders [m, or 500mm] (default 0.5 m)"),
)


def _add_sync_args(p: argparse.ArgumentParser) -> None:
    for flag, _, text in _SYNC_LENGTHS:
        p.add_argument(flag, type=quantity("length", positive=True), metavar="L", help=text)
    p.add_argument("--match-areas", action="store_true",
                   help="sync: set the spool angle by the inverse of Eq. 6 so that the flows "
                        "divide as the piston areas (cylinders of unequal bore in step)")
    p.add_argument("--match-by", choices=("eq6", "static"), default=None,
                   help="sync, with --match-areas: eq6 (default) or static, the angle at "
                        "which the valve's own friction-free steady state divides so "
                        "(entrance losses and bypass included)")


def build_scenario(args: argparse.Namespace):
    """The scenario ``--scenario`` names, with the options that apply to it."""
    from flowdivider.errors import ParameterError
    from flowdivider.scenarios.named import get_scenario

    opts: dict = {}
    name = args.scenario
    if args.phi_frac is not None:
        opts["phi_frac"] = args.phi_frac
    if args.qs is not None:
        opts["Qs"] = args.qs
    if args.temperature is not None:
        opts["temperature"] = args.temperature
    if args.t_end is not None:
        opts["t_end"] = args.t_end  # fixes the record (Scenario.with_options)
    if name == "rig":
        if args.dp_fixed is not None:
            opts["dP_fixed"] = args.dp_fixed
        if args.dp_l is not None:
            opts["dP_L"] = args.dp_l
    elif args.dp_fixed is not None or args.dp_l is not None:
        raise ParameterError("--dp-fixed and --dp-l apply only to --scenario rig")
    if args.phi_frac_after is not None:
        if name != "ratio-step":
            raise ParameterError("--phi-frac-after applies only to --scenario ratio-step")
        opts["phi_frac_after"] = args.phi_frac_after
    # a command that shares this builder without the sync options (compare) has none
    sync = {field: getattr(args, flag[2:], None) for flag, field, _ in _SYNC_LENGTHS
            if getattr(args, flag[2:], None) is not None}
    if getattr(args, "match_areas", False):
        sync["match_areas"] = True
    if getattr(args, "match_by", None) is not None:
        if not sync.get("match_areas"):
            raise ParameterError("--match-by needs --match-areas")
        sync["match_by"] = args.match_by
    if sync and name != "sync":
        raise ParameterError("--bore1, --bore2, --rod, --stroke and --match-areas apply only "
                             "to --scenario sync")
    return get_scenario(name, **opts, **sync)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    from flowdivider.errors import ParameterError
    from flowdivider.model import Effects
    from flowdivider.simulation import BACKENDS, simulate

    if args.backend not in BACKENDS:
        raise ParameterError(f"--backend {args.backend!r} is not one of {', '.join(BACKENDS)}")
    design = load_design(args)
    scenario = build_scenario(args)
    effects = Effects.ideal() if args.ideal else Effects()
    if args.without:
        effects = effects.without(*args.without)
    res = simulate(design, scenario, backend=args.backend, effects=effects)
    result = res.summary()
    result["scenario_options"] = res.scenario.to_dict()  # with a matched phi_frac
    result["bridge_regime"] = _bridge_regime(res, design, effects)
    pressure = _pressure_warning(res)
    if pressure:
        result["pressure_warning"] = pressure
    comparison = None
    if scenario.cylinders is not None:
        from flowdivider.analysis.sync import compare_dividers

        comparison = compare_dividers(design, scenario, args.backend, effects=effects,
                                      variable=res)
        result["sync"] = comparison.to_dict()
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        names = ["timeseries.csv", "metrics.json", "response.png"]
        res.to_csv(out / "timeseries.csv")
        from flowdivider.plots.response import plot_response

        name = None  # the file's stem, with the overrides as typed
        if args.design:
            name = Path(args.design).stem + (f" with {', '.join(args.set)}" if args.set
                                             else "")
        plot_response(res, out / "response.png", design_name=name)
        if comparison is not None:
            from flowdivider.plots.sync_plots import plot_sync

            plot_sync(comparison, out / "sync.png")
            names.append("sync.png")
        result["files"] = {k: str(out / k) for k in names}
        write_json(out / "metrics.json", {k: v for k, v in result.items() if k != "files"})
    return result, _text(res, result)


def _pressure_warning(res) -> str:
    """A warning when the supply pressure leaves the range of any hydraulic circuit
    (above ``scenarios.scenario.PLAUSIBLE["pressure"]``, 100 MPa): the valve is then
    driven far beyond its size (a source flow many times its ``Qs_nom``), and the
    numbers describe no valve one could build.  Empty when it stays inside."""
    from flowdivider.model import S_PS, U_QS
    from flowdivider.scenarios.scenario import PLAUSIBLE
    from flowdivider.units import LPM

    top = PLAUSIBLE["pressure"][1]
    ps = float(res.Y[:, S_PS].max())
    if not ps > top:
        return ""
    d, qs = res.design, float(res.U[:, U_QS].max())
    why = (f": the scenario drives Qs = {qs / LPM:.4g} L/min through a valve sized for "
           f"Qs_nom = {d.Qs_nom / LPM:.4g} L/min" if qs > 2.0 * d.Qs_nom else "")
    return (f"the supply pressure reaches {ps / 1e6:.4g} MPa, beyond the {top / 1e6:g} MPa "
            f"of any hydraulic circuit{why}; these results describe no buildable valve")


def _bridge_regime(res, design, effects) -> dict:
    """The bridges' flow regime at the end of the record (docs/model.md 2.3)."""
    from dataclasses import asdict

    from flowdivider.deadband import bridge_regime

    prep = res.scenario.prepare(design, effects)
    return asdict(bridge_regime(prep.design, prep.p, res.Y[-1], res.U[-1], prep.sizing))


def _text(res, result: dict) -> str:
    from flowdivider.units import BAR, LPM

    lines = [f"scenario {res.scenario.name} ({res.backend} backend): {res.scenario.description}",
             ""]
    for label, d in (("initial", res.initial), ("final", res.final)):
        lines.append(f"{label:8s} QL1 {d['QL1'] / LPM:8.3f} L/min  QL2 {d['QL2'] / LPM:8.3f} "
                     f"L/min  PL1 {d['PL1'] / BAR:7.2f} bar  PL2 {d['PL2'] / BAR:7.2f} bar  "
                     f"Ps {d['Ps'] / BAR:7.2f} bar  x {d['x'] * 1e3:7.4f} mm")
    m = res.metrics
    if m:
        lines += ["", "metrics (paper Eqs. 7-14; time origin at the disturbance):",
                  f"  %E_ss (Eq. 8)              {m['ess_percent']:.4g} %"]
        lines += _eq7_lines(res, m)
        lines += [f"  E_CU   (Eq. 10)            {m['ecu'] * 1e3:.4g} L",
                  f"  E_CUSS (Eq. 11)            {m['ecuss'] * 1e3:.4g} L",
                  f"  E_CUDY (Eq. 12)            {m['ecudy'] * 1e3:.4g} L "
                  f"({m['ecudy_percent']:.4g} %, Eq. 13)",
                  f"  settling time              {m['settling_time']:.4g} s",
                  f"  pressure loss              {m['pressure_loss'] / 1e6:.4g} MPa"]
    if "sync" in result:
        lines += _sync_lines(result)
    lines.append(f"stable (no sustained oscillation): {'yes' if res.stable else 'NO'}")
    lines.append(_sync_record_line(res) if "sync" in result else _record_line(res))
    for warning in (result.get("pressure_warning"),
                    result.get("bridge_regime", {}).get("warning")):
        if warning:
            lines.append(f"WARNING: {warning}")
    if "files" in result:
        lines.append("wrote " + ", ".join(result["files"].values()))
    return "\n".join(lines)


def _sync_lines(result: dict) -> list[str]:
    """The cylinders' position error, the valve beside a conventional divider, the ideal
    valve and the perfect divider on the same loads (:mod:`flowdivider.analysis.sync`)."""
    from flowdivider.cli._common import table
    from flowdivider.units import MM

    labels = {"variable": "this valve", "conventional": "conventional divider (Fig. 1)",
              "ideal": "valve with Effects.ideal()", "analytic": "perfect divider (Eq. 6)"}

    def mm(v: float, sign: str = "") -> str:  # below 1 nm: a rounding of zero
        return f"{v / MM:{sign}.4g}" if abs(v) >= 1e-9 else "0"

    def end(r: dict) -> str:
        return f"{r['time_of_end']:.3g} s" + (" (a stop)" if r["at_stop"] else "")

    rows = [(labels[k], mm(r["sync_error_max"]), mm(r["sync_error_end"], "+"),
             f"{r['y1'] / MM:.1f}", f"{r['y2'] / MM:.1f}", end(r))
            for k, r in result["sync"].items()]
    return ["", "cylinders in step (e = y1 - y2; the same loads on each divider; the end "
            "of the stroke is the end of the record, or when a cylinder reached its "
            "stop):",
            table(rows, ("divider", "max |e| [mm]", "e at end [mm]", "y1 [mm]", "y2 [mm]",
                         "end of stroke"))]


def _sync_record_line(res) -> str:
    """The sync record: fixed, ending before the leading cylinder's stroke end."""
    rec = res.record
    return (f"record {rec['t_end']:.4g} s, fixed (95 % of the leading cylinder's ideal "
            f"stroke time unless --t-end; moving cylinders never settle)")


def _eq7_lines(res, m: dict) -> list[str]:
    """Eq. 7 is the *conventional* (50:50) divider's error: shown as such only when the
    desired ratio is 50:50, else labelled as what it is (``--json`` keeps the key)."""
    from flowdivider.steady import desired_flows

    sc = res.scenario
    target = sc.phi_frac_after if sc.phi_frac_after is not None else sc.phi_frac
    q1, q2 = desired_flows(1.0, target)
    if abs(q1 - q2) <= 1e-9:
        return [f"  %E_ss conventional (Eq. 7) {m['ess_conventional_percent']:.4g} %"]
    return [f"  (Eq. 7, the conventional 50:50 divider's error (QL1ss - QL2ss)/Qs = "
            f"{m['ess_conventional_percent']:.4g} %, measures the departure from 50:50, "
            f"not an error at this ratio)"]


def _record_line(res) -> str:
    """The record used and whether its end is steady; a ``NOT STEADY`` line if not."""
    rec, st = res.record, res.steadiness
    how = "fixed by --t-end" if rec.get("fixed") else f"ends when steady, limit {rec['limit']:g} s"
    if st.get("steady", True) and res.metrics.get("steady", True):
        return f"steady at the end of the record ({rec['t_end']:g} s, {how})"
    hint = ("a longer --t-end (or none, to extend until steady)" if rec.get("fixed") else
            "a longer --t-end than the limit reached")
    if not res.stable:
        hint = "a design that does not oscillate (a longer record will not settle it)"
    return (f"NOT STEADY at the end of the record ({rec['t_end']:g} s, {how}): "
            f"{st.get('reason') or 'see metrics'}; the steady-state metrics are not the "
            f"valve's; try {hint}")
