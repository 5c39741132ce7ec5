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
                       help="run a scenario (standard, rig, ratio-step)",
                       description="Simulate a design through a scenario and report the "
                                   "paper's error metrics (Eqs. 7-14).")
    p.add_argument("--scenario", default="standard", metavar="NAME",
                   help="standard (paper Sec. 4), rig (Sec. 5), ratio-step (Fig. 13)")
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
    p.add_argument("--ideal", action="store_true",
                   help="switch off flow forces, friction, leakage and entrance losses")
    p.add_argument("--without", action="append", default=[], metavar="EFFECT",
                   help="switch one effect off: flow_forces, friction, leakage, damping, stops, "
                        "entrance_losses")
    p.add_argument("--backend", default="fast", metavar="NAME", help="fast (default) or scipy")
    p.add_argument("--out", metavar="DIR",
                   help="write timeseries.csv, metrics.json and response.png here")
    p.set_defaults(func=run)


def build_scenario(args: argparse.Namespace):
    """The scenario ``--scenario`` names, with the options that apply to it."""
    from flowdivider.errors import ParameterError
    from flowdivider.scenarios.scenario import get_scenario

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
    return get_scenario(name, **opts)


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
    result["scenario_options"] = scenario.to_dict()
    result["bridge_regime"] = _bridge_regime(res, design, effects)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        res.to_csv(out / "timeseries.csv")
        write_json(out / "metrics.json", result)
        res.plot(out / "response.png")
        result["files"] = {k: str(out / k) for k in
                           ("timeseries.csv", "metrics.json", "response.png")}
    return result, _text(res, result)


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
    lines.append(f"stable (no sustained oscillation): {'yes' if res.stable else 'NO'}")
    lines.append(_record_line(res))
    warning = result.get("bridge_regime", {}).get("warning")
    if warning:
        lines.append(f"WARNING: {warning}")
    if "files" in result:
        lines.append("wrote " + ", ".join(result["files"].values()))
    return "\n".join(lines)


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
